"""Checking output paths before a run, so that nothing computed is lost at the end.

:func:`check_output_path` refuses, before anything is simulated, a path whose folder is
missing or is a file, a folder that cannot be written (``/proc``, read-only), a path
that is a folder, or an existing file that cannot be replaced: each with the path and
the reason. A probe file is created and removed in the folder, since permission bits
alone do not tell (root, read-only mounts, pseudo file systems).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from modworm._errors import ModwormError

__all__ = ["check_output_path", "check_output_paths"]


def check_output_path(path: str | os.PathLike, *, what: str, suffixes: Sequence[str] = ()) -> Path:
    """``path`` if a file can be written there, else a :class:`ModwormError` saying why.

    ``what`` names the path in the message (``"--out 'x.nc'"``, ``"spec key
    `output.file`"``); ``suffixes``: the accepted endings (not checked when empty).
    """
    p = Path(path)
    if suffixes and p.suffix.lower() not in tuple(s.lower() for s in suffixes):
        raise ModwormError(f"{what}: {str(p)!r} must end in {' or '.join(suffixes)}.")
    if p.is_dir():
        raise ModwormError(
            f"{what}: {str(p)!r} is a folder; give a file name in it, e.g. "
            f"{str(p / ('result' + (suffixes[0] if suffixes else '.nc')))!r}."
        )
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.exists():
        above = folder
        while not above.exists() and above != above.parent:
            above = above.parent
        if above.exists() and not above.is_dir():
            raise ModwormError(
                f"{what}: {str(p)!r} cannot be written: {str(above)!r} is a file, not a "
                "folder; choose another path."
            )
        raise ModwormError(
            f"{what}: the folder {str(folder)!r} does not exist; create it first "
            f"(mkdir -p {folder}) or choose another path."
        )
    if not folder.is_dir():
        raise ModwormError(
            f"{what}: {str(p)!r} cannot be written: {str(folder)!r} is a file, not a "
            "folder; choose another path."
        )
    try:
        fd, probe = tempfile.mkstemp(prefix=".modworm-probe-", dir=folder)
    except OSError as e:
        raise ModwormError(
            f"{what}: cannot write in the folder {str(folder)!r} "
            f"({e.strerror or type(e).__name__}); choose a folder you can write to."
        ) from None
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:
        pass
    if p.exists() and not os.access(p, os.W_OK):
        raise ModwormError(
            f"{what}: {str(p)!r} exists and cannot be replaced (no write permission); "
            "choose another path or change its permissions."
        )
    return p


def check_output_paths(paths: Sequence[tuple[str, str | None]]) -> None:
    """Check ``(what, path)`` pairs (``None`` paths skipped), and that no two are the same
    file."""
    seen: dict[Path, str] = {}
    for what, path in paths:
        if path is None:
            continue
        p = check_output_path(path, what=what)
        key = p.resolve()
        if key in seen:
            raise ModwormError(
                f"{what} and {seen[key]} are the same file {str(path)!r}; give each its own."
            )
        seen[key] = what
