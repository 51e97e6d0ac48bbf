"""Reading eigenworm bases and reference coefficients from files, and checking a basis
(docs/analysis.md, "Eigenworms"; paper SM §XII)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._files import read_array

__all__ = ["N_BODY_ANGLES", "check_basis", "load_coefficients", "load_eigenworm_basis"]

#: Number of body angles of the eigenworm bases (Stephens et al. 2008; Brown et al. 2013).
N_BODY_ANGLES = 48


def load_eigenworm_basis(
    path: str | os.PathLike, *, n_modes: int | None = None, variable: str | None = None
) -> np.ndarray:
    """Read an eigenworm basis of shape (48, K), one mode per column.

    Parameters
    ----------
    path:
        ``.npy`` (read with ``allow_pickle=False``; never executes code), ``.mat``
        (MATLAB, any version; the variable ``variable`` or the file's only numeric
        array), ``.csv`` (comma-separated, one header line allowed), ``.txt``
        (whitespace-separated) or ``.json`` (a list of 48 rows).
    n_modes:
        Keep the first ``n_modes`` columns (default all).
    variable:
        Name of the array in a ``.mat``/``.json`` file holding several.

    Returns
    -------
    numpy.ndarray
        Shape (48, K), float64, dimensionless. A file stored as K × 48 is refused
        with a hint to transpose it (a 48 × 48 file is taken as it is).
    """
    what = f"eigenworm basis file {str(Path(path))!r}"
    b = read_array(path, what="eigenworm basis file", variable=variable)
    return check_basis(b, what=what, n_modes=n_modes)


def load_coefficients(path: str | os.PathLike, *, variable: str | None = None) -> np.ndarray:
    """Read a vector of reference eigenworm coefficients (K numbers).

    Parameters
    ----------
    path:
        ``.npy``, ``.mat``, ``.csv``/``.txt`` (one row or one column) or ``.json`` (a
        list, or an object with one list, e.g. ``{"coefficients": [...]}``).
    variable:
        Name of the array in a ``.mat``/``.json`` file holding several.

    Returns
    -------
    numpy.ndarray
        Shape (K,), float64. Normalised coefficients sum to 1; the file's numbers are
        returned as they are (:func:`eigenworm_error` compares them with
        :func:`eigenworm_coefficients`).
    """
    a = read_array(path, what="eigenworm coefficient file", variable=variable)
    a = np.squeeze(a)
    if a.ndim != 1 or a.size < 1:
        raise ModwormError(
            f"eigenworm coefficient file {str(Path(path))!r} must hold one vector of K numbers; "
            f"got shape {a.shape}."
        )
    if not np.all(np.isfinite(a)):
        raise ModwormError(
            f"eigenworm coefficient file {str(Path(path))!r} has non-finite values (NaN/inf)."
        )
    return a


def check_basis(basis: ArrayLike, *, what: str = "eigenworm basis", n_modes: int | None = None):
    """``basis`` as a (48, K) float array, or a ModwormError that says how to fix it."""
    b = np.asarray(basis)
    if b.dtype.kind not in "iuf":
        raise ModwormError(f"{what} must be numeric; got dtype {b.dtype}.")
    b = b.astype(np.float64)
    if b.ndim != 2 or b.shape[0] != N_BODY_ANGLES:
        hint = (
            " It looks transposed: use basis.T."
            if b.ndim == 2 and b.shape[1] == N_BODY_ANGLES
            else ""
        )
        raise ModwormError(
            f"{what} must have shape ({N_BODY_ANGLES}, K) (48 body angles × K modes); got "
            f"shape {b.shape}.{hint}"
        )
    if not np.all(np.isfinite(b)):
        raise ModwormError(f"{what} has non-finite values (NaN/inf).")
    if n_modes is not None:
        if not 1 <= n_modes <= b.shape[1]:
            raise ModwormError(f"n_modes must be between 1 and {b.shape[1]}; got {n_modes!r}.")
        b = b[:, :n_modes]
    return b
