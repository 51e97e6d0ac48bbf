"""``constraints.txt``, the lock of exact versions for bit-for-bit reruns (README, Tests).

Every direct dependency of modworm (pyproject's ``[project] dependencies`` and the ``test``
extra) is pinned there once, with ``==``, to a version inside pyproject's range; the plain
install stays unpinned. With ``MODWORM_CHECK_LOCK=1`` (set by ``.ci/run`` in the venv it
installs with ``-c constraints.txt``) the installed versions must equal every pin.
"""

from __future__ import annotations

import os
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

# packaging is a dependency of pytest (and of the test extra through it): always there
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / "constraints.txt"


def _pins() -> dict[str, tuple[str, Version]]:
    """``{canonical name: (name as written, version)}``; refuses anything but ``name==X``
    and a name pinned twice."""
    pins: dict[str, tuple[str, Version]] = {}
    for n, raw in enumerate(CONSTRAINTS.read_text(encoding="utf-8").splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        req = Requirement(line)
        spec = list(req.specifier)
        assert len(spec) == 1 and spec[0].operator == "==", (
            f"constraints.txt:{n}: {raw!r} is not an exact pin (name==version)"
        )
        assert not req.extras and req.url is None and req.marker is None, (
            f"constraints.txt:{n}: {raw!r}: a pin has no extras, URL or marker"
        )
        key = canonicalize_name(req.name)
        assert key not in pins, f"constraints.txt:{n}: {req.name} is pinned twice"
        pins[key] = (req.name, Version(spec[0].version))
    return pins


def _direct_requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    reqs += [Requirement(r) for r in project["optional-dependencies"]["test"]]
    return [r for r in reqs if r.marker is None or r.marker.evaluate({"extra": "test"})]


def test_constraints_are_exact_pins_without_duplicates():
    pins = _pins()
    assert len(pins) >= 20  # the whole environment, not only the direct dependencies
    assert "modworm" not in pins  # the package itself is not pinned (an editable install)


@pytest.mark.parametrize("req", _direct_requirements(), ids=str)
def test_every_direct_dependency_is_pinned_inside_its_range(req):
    pins = _pins()
    key = canonicalize_name(req.name)
    assert key in pins, f"{req.name} (pyproject: {req}) is not pinned in constraints.txt"
    _, version = pins[key]
    assert req.specifier.contains(version, prereleases=True), (
        f"constraints.txt pins {req.name}=={version}, outside pyproject's {req}"
    )
    # dask[distributed]: what the extra adds (read from the installed package) is pinned too
    for extra in sorted(req.extras):
        for line in metadata.requires(req.name) or ():
            sub = Requirement(line)
            if sub.marker is not None and sub.marker.evaluate({"extra": extra}):
                assert canonicalize_name(sub.name) in pins, (
                    f"{req} needs {sub.name} ({line}), which is not pinned in constraints.txt"
                )


@pytest.mark.skipif(
    os.environ.get("MODWORM_CHECK_LOCK") != "1",
    reason="only in the venv installed with -c constraints.txt (.ci/run sets MODWORM_CHECK_LOCK=1)",
)
def test_installed_versions_are_the_pins():
    wrong = []
    for name, version in _pins().values():
        try:
            got = Version(metadata.version(name))
        except metadata.PackageNotFoundError:
            wrong.append(f"{name}: pinned {version}, not installed")
            continue
        if got != version:
            wrong.append(f"{name}: pinned {version}, installed {got}")
    assert not wrong, "; ".join(wrong)
