"""Eigenworm decomposition of body postures (MODEL.md §9, SM §XII)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._inputs import angles, check_segment_lengths, time_series, window

__all__ = [
    "N_BODY_ANGLES",
    "body_angles",
    "eigenworm_basis_pca",
    "eigenworm_coefficients",
    "eigenworm_error",
    "eigenworm_projections",
    "load_eigenworm_basis",
]

#: Number of body angles of the eigenworm bases (Stephens et al. 2008; Brown et al. 2013).
N_BODY_ANGLES = 48

Along = Literal["index", "arc_length"]


def _interpolation_matrix(n_in: int, n_out: int, x_in: np.ndarray, x_out: np.ndarray) -> np.ndarray:
    """(n_out, n_in) matrix of linear interpolation from x_in to x_out."""
    m = np.zeros((n_out, n_in))
    j = np.clip(np.searchsorted(x_in, x_out, side="right") - 1, 0, n_in - 2)
    w = (x_out - x_in[j]) / (x_in[j + 1] - x_in[j])
    m[np.arange(n_out), j] = 1.0 - w
    m[np.arange(n_out), j + 1] = w
    return m


def body_angles(
    phi: ArrayLike | xr.Dataset,
    *,
    n_angles: int = N_BODY_ANGLES,
    along: Along = "index",
    segment_lengths: ArrayLike | None = None,
    subtract_mean: bool = True,
) -> np.ndarray:
    r"""Segment angles resampled to ``n_angles`` along the body, frame mean removed.

    Parameters
    ----------
    phi:
        Segment angles (time × segments, rad, head first), or a result Dataset.
    n_angles:
        Number of angles (default 48, the eigenworm convention).
    along:
        ``"index"`` (default): interpolate linearly in the segment index, from the
        first to the last segment (``np.interp(linspace(0, n−1, 48), arange(n), φ)``).
        ``"arc_length"``: interpolate in the arc length of the segment centres,
        using ``segment_lengths`` (the base body's short tail segments then take fewer
        samples).
    subtract_mean:
        Subtract each frame's mean angle (default), which removes the orientation.

    Returns
    -------
    numpy.ndarray
        Shape (T, n_angles), rad: :math:`\theta_j(t) - \frac{1}{48}\sum_i\theta_i(t)`.
    """
    owner = "body_angles"
    p, _, _ = angles(owner, phi, None, need_t=False)
    n = p.shape[1]
    if along == "index":
        x_in = np.arange(n, dtype=float)
    elif along == "arc_length":
        h = check_segment_lengths(owner, segment_lengths, n)
        x_in = np.cumsum(h) - h / 2
    else:
        raise ModwormError(f"`{owner}.along` must be 'index' or 'arc_length'; got {along!r}.")
    if n_angles < 2:
        raise ModwormError(f"`{owner}.n_angles` must be >= 2; got {n_angles!r}.")
    p = np.unwrap(p, axis=1)  # continuous along the body
    m = _interpolation_matrix(n, n_angles, x_in, np.linspace(x_in[0], x_in[-1], n_angles))
    theta = p @ m.T
    if subtract_mean:
        theta = theta - theta.mean(axis=1, keepdims=True)
    return theta


def load_eigenworm_basis(path: str | os.PathLike, *, n_modes: int | None = None) -> np.ndarray:
    """Read an eigenworm basis: a ``.npy`` array of shape (48, K), one mode per column.

    Parameters
    ----------
    path:
        A ``.npy`` file (read with ``allow_pickle=False``; never executes code).
    n_modes:
        Keep the first ``n_modes`` columns (default all).

    Returns
    -------
    numpy.ndarray
        Shape (48, K), float64, dimensionless.
    """
    p = Path(path)
    what = "eigenworm basis file"
    if not p.is_file():
        raise ModwormError(f"{what} {str(p)!r} does not exist or is not a file; check the path.")
    try:
        b = np.load(p, allow_pickle=False)
    except ValueError as e:
        if "pickle" in str(e).lower():
            raise ModwormError(
                f"{what} {str(p)!r} holds Python objects (pickles), which modworm never loads; "
                "save the basis as a float array with numpy.save."
            ) from None
        raise ModwormError(f"{what} {str(p)!r} could not be read as .npy: {e}") from None
    except OSError as e:
        raise ModwormError(f"{what} {str(p)!r} is not a readable .npy file ({e}).") from None
    if isinstance(b, np.lib.npyio.NpzFile):
        b.close()
        raise ModwormError(
            f"{what} {str(p)!r} is a .npz archive; give a single (48, K) array saved with "
            "numpy.save."
        )
    return check_basis(b, what=f"{what} {str(p)!r}", n_modes=n_modes)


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


def eigenworm_basis_pca(
    phi: ArrayLike | xr.Dataset,
    *,
    n_modes: int = 7,
    along: Along = "index",
    segment_lengths: ArrayLike | None = None,
) -> np.ndarray:
    r"""An eigenworm basis computed by PCA of postures.

    Parameters
    ----------
    phi:
        Segment angles of many frames (time × segments, rad), or a result Dataset.
        Arrays of 48 columns are used as they are (index interpolation is then exact).
    n_modes:
        Number of modes K (default 7).
    along:
        See :func:`body_angles`.

    Returns
    -------
    numpy.ndarray
        Shape (48, K), orthonormal columns: the eigenvectors of the covariance of the
        mean-removed body angles :math:`\theta(t)` with the K largest eigenvalues, in
        decreasing order; each column's sign makes its largest entry positive.
    """
    theta = body_angles(phi, along=along, segment_lengths=segment_lengths)
    if theta.shape[0] < 2:
        raise ModwormError("`eigenworm_basis_pca` needs at least two frames.")
    if not 1 <= n_modes <= N_BODY_ANGLES:
        raise ModwormError(
            f"`eigenworm_basis_pca.n_modes` must be between 1 and 48; got {n_modes!r}."
        )
    cov = np.cov(theta, rowvar=False)
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1][:n_modes]
    b = evecs[:, order]
    idx = np.argmax(np.abs(b), axis=0)
    return b * np.sign(b[idx, np.arange(n_modes)])


def eigenworm_projections(
    phi: ArrayLike | xr.Dataset,
    basis: ArrayLike,
    *,
    along: Along = "index",
    segment_lengths: ArrayLike | None = None,
) -> np.ndarray | xr.DataArray:
    r"""Projections :math:`a_k(t) = \sum_j B_{jk}\,\theta_j(t)` of each posture on the modes.

    Parameters
    ----------
    phi:
        Segment angles (time × segments, rad), or a result Dataset.
    basis:
        (48, K) eigenworm basis (:func:`load_eigenworm_basis` or
        :func:`eigenworm_basis_pca`).
    along:
        See :func:`body_angles`.

    Returns
    -------
    numpy.ndarray or xarray.DataArray
        Shape (T, K), rad (dims ``time``, ``mode`` for a Dataset).
    """
    b = check_basis(basis)
    theta = body_angles(phi, along=along, segment_lengths=segment_lengths)
    a = theta @ b
    ds = phi if isinstance(phi, xr.Dataset) else None
    return time_series(
        a, ds, "eigenworm_projection", "rad", "projection on the eigenworm modes",
        extra_dims=("mode",), extra_coords={"mode": np.arange(1, b.shape[1] + 1)},
    )  # fmt: skip


def eigenworm_coefficients(
    phi: ArrayLike | xr.Dataset,
    basis: ArrayLike,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    along: Along = "index",
    segment_lengths: ArrayLike | None = None,
) -> np.ndarray:
    r"""Share of each eigenworm mode in the postures of a run (the 7 numbers of Eq. 34).

    Parameters
    ----------
    phi, t_s:
        Segment angles (time × segments, rad) and frame times (s, needed only for a
        window), or a result Dataset.
    basis:
        (48, K) eigenworm basis.
    t0_s, t1_s:
        Window (s, ends included); default the whole run.
    along:
        See :func:`body_angles`.

    Returns
    -------
    numpy.ndarray
        Shape (K,), dimensionless, summing to 1:

        .. math:: e_k = \frac{\lVert a_k(\cdot) \rVert_2}{\sum_j \lVert a_j(\cdot)\rVert_2},

        with :math:`a_k(t)` the projections (:func:`eigenworm_projections`) over the
        frames of the window.
    """
    owner = "eigenworm_coefficients"
    need_t = t0_s is not None or t1_s is not None
    p, t, _ = angles(owner, phi, t_s, need_t=need_t)
    a = np.asarray(eigenworm_projections(p, basis, along=along, segment_lengths=segment_lengths))
    if t is not None:
        a = a[window(owner, t, t0_s, t1_s)]
    norms = np.linalg.norm(a, axis=0)
    total = norms.sum()
    if total == 0:
        raise ModwormError(f"`{owner}`: the body is straight in every frame; no mode content.")
    return norms / total


def eigenworm_error(a: ArrayLike, b: ArrayLike) -> float:
    r"""Eigenworm error between two coefficient vectors (Eq. 34).

    Parameters
    ----------
    a, b:
        Coefficients of :func:`eigenworm_coefficients` (same length K), e.g. a model
        run and a reference.

    Returns
    -------
    float
        :math:`\frac{1}{K}\sum_k |a_k - b_k|` (dimensionless).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ModwormError(
            f"`eigenworm_error` needs two 1-D coefficient vectors of the same length; got "
            f"shapes {a.shape} and {b.shape}."
        )
    return float(np.mean(np.abs(a - b)))
