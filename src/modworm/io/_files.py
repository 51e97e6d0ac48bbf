"""Safe reading of user ``.npz`` files and atomic writing of outputs.

* User files never execute code: NumPy archives are opened with ``allow_pickle=False``
  and an archive that needs pickles is refused with a message.
* Outputs are written to a temporary file in the destination folder and renamed into
  place (``os.replace``), so a crash never leaves a truncated file under the final name.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError

__all__ = ["atomic_path", "load_npz", "save_npz_atomic"]


def load_npz(
    path: str | os.PathLike, *, what: str = "file", required: tuple[str, ...] = ()
) -> dict:
    """Load a ``.npz`` archive into a dict of arrays without ever unpickling.

    Parameters
    ----------
    path:
        The file to read.
    what:
        A description used in error messages (e.g. ``"connectome file"``).
    required:
        Array names that must be present.
    """
    p = Path(path)
    if not p.exists():
        raise ModwormError(f"{what} {str(p)!r} does not exist; check the path.")
    if p.is_dir():
        raise ModwormError(f"{what} {str(p)!r} is a directory; give a .npz file.")
    try:
        with np.load(p, allow_pickle=False) as z:
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ModwormError(
                    f"{what} {str(p)!r} is a single .npy array, expected a .npz archive with "
                    f"arrays {list(required)}; save it with numpy.savez."
                )
            out = {k: z[k] for k in z.files}
    except ModwormError:
        raise
    except ValueError as e:
        if "pickle" in str(e).lower():
            raise ModwormError(
                f"{what} {str(p)!r} contains Python objects (pickles), which modworm never "
                "loads because they can execute code; store names as a string array "
                "(numpy.array(names, dtype=str)) and numbers as numeric arrays."
            ) from None
        raise ModwormError(f"{what} {str(p)!r} could not be read as .npz: {e}") from None
    except (OSError, zipfile.BadZipFile, EOFError) as e:
        raise ModwormError(
            f"{what} {str(p)!r} is not a readable .npz archive ({e}); "
            "write it with numpy.savez(path, name=array, ...)."
        ) from None
    missing = [k for k in required if k not in out]
    if missing:
        raise ModwormError(
            f"{what} {str(p)!r} lacks the array(s) {missing}; it has {sorted(out)}. "
            f"A {what} must hold {list(required)}."
        )
    return out


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    If the body raises, the temporary file is removed and ``path`` is untouched.
    """
    final = Path(path)
    folder = final.parent if str(final.parent) else Path(".")
    if not folder.exists():
        raise ModwormError(f"output folder {str(folder)!r} does not exist; create it first.")
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".part", dir=folder)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield tmp_path
        if tmp_path.exists():
            os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; outputs get normal modes
        os.replace(tmp_path, final)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def save_npz_atomic(path: str | os.PathLike, **arrays: np.ndarray) -> Path:
    """Write arrays to ``path`` (``.npz``) atomically; returns the final path."""
    final = Path(path)
    with atomic_path(final) as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return final
