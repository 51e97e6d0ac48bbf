"""Numeric arrays from user files: ``.npy``, ``.mat`` (MATLAB), ``.csv``/``.txt``, ``.json``.

Used for eigenworm bases (48 × K) and reference coefficient vectors (K). Nothing here
executes code from a file: ``.npy`` is read with ``allow_pickle=False``, ``.mat``
with SciPy (MATLAB v4–v7.2) or h5py (v7.3, an HDF5 file), text with NumPy.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError

__all__ = ["read_array", "ARRAY_SUFFIXES"]

ARRAY_SUFFIXES = (".npy", ".mat", ".csv", ".txt", ".json")


def read_array(path: str | os.PathLike, *, what: str, variable: str | None = None) -> np.ndarray:
    """The numeric array stored in ``path`` (float64), chosen by the file's suffix.

    Parameters
    ----------
    path:
        ``.npy``; ``.mat`` (the variable ``variable``, or the only numeric array in
        the file); ``.csv`` (comma-separated, one header line allowed) or ``.txt``
        (whitespace-separated); ``.json`` (a list, a list of lists, or an object whose
        ``variable`` key — default the only key holding a list — does).
    what:
        What the file is, for the messages (e.g. ``"eigenworm basis file"``).
    variable:
        Name of the array in a ``.mat`` or ``.json`` file.
    """
    p = Path(path)
    label = f"{what} {str(p)!r}"
    if not p.is_file():
        raise ModwormError(f"{label} does not exist or is not a file; check the path.")
    suffix = p.suffix.lower()
    if suffix == ".npy":
        a = _read_npy(p, label)
    elif suffix == ".mat":
        a = _read_mat(p, label, variable)
    elif suffix in (".csv", ".txt"):
        a = _read_text(p, label, "," if suffix == ".csv" else None)
    elif suffix == ".json":
        a = _read_json(p, label, variable)
    else:
        raise ModwormError(
            f"{label}: unknown file type {suffix!r}; give one of {', '.join(ARRAY_SUFFIXES)}."
        )
    if a.dtype.kind not in "iuf":
        raise ModwormError(f"{label} must hold numbers; got dtype {a.dtype}.")
    return a.astype(np.float64)


def _read_npy(p: Path, label: str) -> np.ndarray:
    from modworm.io import load_npy

    # a text file, a .npz archive or a result .nc is named as such, not as "pickles"
    return load_npy(p, label=label)


def _pick(label: str, arrays: dict[str, np.ndarray], variable: str | None) -> np.ndarray:
    if variable is not None:
        if variable not in arrays:
            raise ModwormError(f"{label} has no variable {variable!r}; it has {sorted(arrays)}.")
        return arrays[variable]
    numeric = {k: v for k, v in arrays.items() if v.dtype.kind in "iuf" and v.size > 1}
    if len(numeric) != 1:
        raise ModwormError(
            f"{label} holds {len(numeric)} numeric arrays ({sorted(numeric)}); name the one "
            "to use (Python: variable=NAME; CLI: FILE:NAME)."
        )
    return next(iter(numeric.values()))


def _read_mat(p: Path, label: str, variable: str | None) -> np.ndarray:
    import scipy.io

    try:
        raw = scipy.io.loadmat(p)
        arrays = {k: np.asarray(v) for k, v in raw.items() if not k.startswith("__")}
    except NotImplementedError:  # MATLAB v7.3: an HDF5 file, arrays stored transposed
        import h5py

        arrays = {}
        with h5py.File(p, "r") as h:
            for k, v in h.items():
                if isinstance(v, h5py.Dataset) and not k.startswith("#"):
                    arrays[k] = np.asarray(v[()]).T
    except (ValueError, OSError, TypeError) as e:
        raise ModwormError(f"{label} is not a readable MATLAB .mat file ({e}).") from None
    arrays = {k: np.squeeze(v) if v.ndim > 2 else v for k, v in arrays.items()}
    return _pick(label, arrays, variable)


def _read_text(p: Path, label: str, delimiter: str | None) -> np.ndarray:
    last = None
    for skip in (0, 1):  # one header line is allowed
        try:
            return np.loadtxt(p, delimiter=delimiter, skiprows=skip, ndmin=1, dtype=np.float64)
        except ValueError as e:
            last = e
    raise ModwormError(f"{label} is not a table of numbers ({last}).")


def _read_json(p: Path, label: str, variable: str | None) -> np.ndarray:
    try:
        doc = json.loads(p.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise ModwormError(f"{label} is not valid JSON ({e}).") from None
    if isinstance(doc, dict):
        lists = {k: v for k, v in doc.items() if isinstance(v, list)}
        if variable is not None:
            if variable not in lists:
                raise ModwormError(f"{label} has no list {variable!r}; it has {sorted(lists)}.")
            doc = lists[variable]
        elif len(lists) == 1:
            doc = next(iter(lists.values()))
        else:
            raise ModwormError(
                f"{label} holds {len(lists)} lists ({sorted(lists)}); name the one to use."
            )
    try:
        return np.asarray(doc, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModwormError(f"{label} must hold a list of numbers (or of rows).") from None
