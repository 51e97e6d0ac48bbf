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

__all__ = ["atomic_path", "load_npy", "load_npz", "save_npz_atomic"]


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
    head = _head(p)
    kind = _file_kind(head)
    if kind != "zip":
        raise ModwormError(
            f"{what} {str(p)!r} is not a NumPy .npz file: it is {_describe(kind, head)}. "
            f"Expected a .npz archive (a zip of arrays{_holding(required)}, written with "
            "numpy.savez(path, name=array, ...)); check the path."
        )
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


def load_npy(
    path: str | os.PathLike, *, what: str = "file", label: str | None = None
) -> np.ndarray:
    """Load a ``.npy`` array without ever unpickling; a file of another kind (text, a
    ``.npz`` archive, a result ``.nc``) is refused, naming what it is.

    ``label`` (default ``"{what} '{path}'"``) starts the error messages.
    """
    p = Path(path)
    label = label or f"{what} {str(p)!r}"
    if not p.is_file():
        raise ModwormError(f"{label} does not exist or is not a file; check the path.")
    head = _head(p)
    kind = _file_kind(head)
    if kind != "npy":
        fix = (
            "give a single array (numpy.save), e.g. one of the archive's arrays"
            if kind == "zip"
            else "check the path"
        )
        raise ModwormError(
            f"{label} is not a NumPy .npy file: it is {_describe(kind, head)}. "
            f"Expected a single array written with numpy.save(path, array); {fix}."
        )
    try:
        return np.asarray(np.load(p, allow_pickle=False))
    except ValueError as e:
        if "pickle" in str(e).lower():
            raise ModwormError(
                f"{label} holds Python objects (pickles), which modworm never loads "
                "because they can execute code; save the array as numbers with numpy.save."
            ) from None
        raise ModwormError(f"{label} could not be read as .npy: {e}") from None
    except (OSError, EOFError) as e:
        raise ModwormError(f"{label} is not a readable .npy file ({e}).") from None


#: How the file types that users give by mistake start.
_MAGIC = (
    (b"PK\x03\x04", "zip"),
    (b"PK\x05\x06", "zip"),  # an empty zip archive
    (b"\x93NUMPY", "npy"),
    (b"\x89HDF\r\n\x1a\n", "hdf5"),
    (b"CDF\x01", "netcdf3"),
    (b"CDF\x02", "netcdf3"),
    (b"\x89PNG", "png"),
    (b"%PDF", "pdf"),
    (b"\x1f\x8b", "gzip"),
)


def _head(p: Path, n: int = 64) -> bytes:
    try:
        with open(p, "rb") as f:
            return f.read(n)
    except OSError as e:
        raise ModwormError(f"{str(p)!r} could not be opened ({e}); check the path.") from None


def _file_kind(head: bytes) -> str:
    """``"zip"``, ``"npy"``, … from a file's first bytes; ``"pickle"``, ``"text"``,
    ``"empty"`` or ``"binary"`` otherwise."""
    if not head:
        return "empty"
    for magic, kind in _MAGIC:
        if head.startswith(magic):
            return kind
    if head[:1] == b"\x80" and head[1:2] in (b"\x02", b"\x03", b"\x04", b"\x05"):
        return "pickle"
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        if e.start < len(head) - 3:  # not just a character cut off by the 64-byte window
            return "binary"
    return "text"


def _describe(kind: str, head: bytes) -> str:
    """What a file of ``kind`` is, for messages (``a text file starting with 'hello'``)."""
    if kind == "text":
        first = head.decode("utf-8", errors="replace").splitlines()[0] if head.strip() else ""
        first = first[:40] + ("…" if len(first) > 40 else "")
        return f"a text file starting with {first!r}"
    return {
        "empty": "an empty file (0 bytes)",
        "zip": "a zip archive",
        "npy": "a single NumPy array (.npy, written by numpy.save)",
        "hdf5": "an HDF5 file (e.g. a NetCDF-4 result .nc)",
        "netcdf3": "a NetCDF file (e.g. a result .nc)",
        "png": "a PNG image",
        "pdf": "a PDF document",
        "gzip": "a gzip-compressed file",
        "pickle": "a Python pickle (which modworm never loads: it can execute code)",
    }.get(kind, f"binary data starting with bytes {head[:8]!r}")


def _holding(required: tuple[str, ...]) -> str:
    return f" holding {', '.join(required)}" if required else ""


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
