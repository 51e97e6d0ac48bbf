"""A run resolves its spec once (``resolve`` on a spec it returned is free), and
resolving is idempotent, so building from the resolved spec gives what resolving again
would."""

from __future__ import annotations

import pytest

from modworm.experiments import SCENARIOS, RunSpec, build, run, scenario


@pytest.fixture
def resolutions(monkeypatch):
    """The number of real resolutions (``resolve`` of a spec it did not return)."""
    calls = []
    resolve = RunSpec.resolve

    def counted(self):
        if not self.__dict__.get("_is_resolved", False):
            calls.append(self)
        return resolve(self)

    monkeypatch.setattr(RunSpec, "resolve", counted)
    return calls


def test_a_run_resolves_its_spec_once(resolutions):
    spec = scenario("gentle-posterior").with_overrides(
        {"duration_s": 0.05, "model.feedback.enabled": False}
    )
    ds = run(spec, write=False)
    assert len(resolutions) == 1
    assert ds.attrs["spec"] == spec.resolve().to_toml()


def test_build_resolves_once(resolutions):
    build(RunSpec.from_dict({"model": {"variations": ["lgc55"]}, "duration_s": 1.0}))
    assert len(resolutions) == 1


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_resolve_is_idempotent(name):
    r = scenario(name).resolve()
    assert r.resolve() is r
    again = RunSpec.from_dict(r.to_dict()).resolve()  # a fresh copy, resolved for real
    assert again == r and again.to_toml() == r.to_toml()


def test_every_protocol_is_built_in_build_py():
    """The spec's stimulus protocols are data; ``build.py`` makes each one."""
    from modworm.experiments import PROTOCOLS
    from modworm.experiments.build import STIMULUS_PROTOCOLS

    assert set(STIMULUS_PROTOCOLS) == set(PROTOCOLS)
    assert not any(hasattr(cls, "build") for cls in PROTOCOLS.values())


def test_build_knows_no_spec_class():
    """``build.py`` reads a spec's fields and imports no spec module, so the spec's
    sections can call it (their value checks, ``RunSpec.build``) without a circle."""
    import ast
    from pathlib import Path

    import modworm.experiments._validate as validate

    path = Path(validate.__file__).with_name("build.py")
    imported = {
        node.module
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.ImportFrom) and node.module
    }
    spec_modules = {m for m in imported if m.startswith("modworm.experiments.")}
    assert spec_modules == {"modworm.experiments._validate"}
