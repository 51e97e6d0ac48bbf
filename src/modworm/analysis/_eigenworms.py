"""Eigenworm decomposition of body postures (docs/equations.md §9, SM §XII)."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._eigenworm_files import (
    N_BODY_ANGLES,
    check_basis,
    load_coefficients,
    load_eigenworm_basis,
)
from modworm.analysis._inputs import (
    _var,
    angles,
    check_segment_lengths,
    dataset_time,
    time_series,
    window,
)

__all__ = [
    "N_BODY_ANGLES",
    "Eigenworms",
    "body_angles",
    "eigenworm_basis_pca",
    "eigenworm_coefficients",
    "eigenworm_error",
    "eigenworm_projections",
    "eigenworms",
    "load_coefficients",
    "load_eigenworm_basis",
    "midline_angles",
    "travelling_wave_coefficients",
]


Along = Literal["index", "arc_length", "midline"]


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
        ``"midline"``: tangent angles of the Dataset's smoothed 192-point midline
        (``midline_x``, ``midline_y``), see :func:`midline_angles`; needs a Dataset.
    subtract_mean:
        Subtract each frame's mean angle (default), which removes the orientation.

    Returns
    -------
    numpy.ndarray
        Shape (T, n_angles), rad: :math:`\theta_j(t) - \frac{1}{48}\sum_i\theta_i(t)`.
    """
    owner = "body_angles"
    if along == "midline":
        if not isinstance(phi, xr.Dataset):
            raise ModwormError(
                f"`{owner}`: along='midline' needs a result Dataset with midline_x, midline_y "
                "(or call midline_angles with the arrays)."
            )
        mx = _var(owner, phi, "midline_x", ("time", "midline_point"))
        my = _var(owner, phi, "midline_y", ("time", "midline_point"))
        return midline_angles(mx, my, n_angles=n_angles, subtract_mean=subtract_mean)
    p, _, _ = angles(owner, phi, None, need_t=False)
    n = p.shape[1]
    if along == "index":
        x_in = np.arange(n, dtype=float)
    elif along == "arc_length":
        h = check_segment_lengths(owner, segment_lengths, n)
        x_in = np.cumsum(h) - h / 2
    else:
        raise ModwormError(
            f"`{owner}.along` must be 'index', 'arc_length' or 'midline'; got {along!r}."
        )
    if n_angles < 2:
        raise ModwormError(f"`{owner}.n_angles` must be >= 2; got {n_angles!r}.")
    p = np.unwrap(p, axis=1)  # continuous along the body
    m = _interpolation_matrix(n, n_angles, x_in, np.linspace(x_in[0], x_in[-1], n_angles))
    theta = p @ m.T
    if subtract_mean:
        theta = theta - theta.mean(axis=1, keepdims=True)
    return theta


def midline_angles(
    midline_x: ArrayLike,
    midline_y: ArrayLike,
    *,
    n_angles: int = N_BODY_ANGLES,
    subtract_mean: bool = True,
) -> np.ndarray:
    r"""Tangent angles of a midline at ``n_angles`` equal pieces of its arc length.

    This is how the experimental eigenworm pipelines measure postures (a skeleton
    resampled to 49 equally spaced points, 48 angles between them; Stephens et al.
    2008, Brown et al. 2013).

    Parameters
    ----------
    midline_x, midline_y:
        Midline points (time × points, head first, any length unit), e.g. the 192-point
        ``midline_x``/``midline_y`` of a closed-loop result.
    n_angles:
        Number of angles (default 48).
    subtract_mean:
        Subtract each frame's mean angle (default).

    Returns
    -------
    numpy.ndarray
        Shape (T, n_angles), rad: the direction of the chord between the arc-length
        points :math:`s_j = jL/48` and :math:`s_{j+1}` of each frame (L its length),
        unwrapped along the body.
    """
    owner = "midline_angles"
    mx = np.asarray(midline_x, dtype=np.float64)
    my = np.asarray(midline_y, dtype=np.float64)
    if mx.ndim != 2 or mx.shape != my.shape or mx.shape[1] < 2:
        raise ModwormError(
            f"`{owner}`: midline_x and midline_y must both have shape (T, n_points), "
            f"n_points >= 2; got {mx.shape} and {my.shape}."
        )
    if not (np.all(np.isfinite(mx)) and np.all(np.isfinite(my))):
        raise ModwormError(f"`{owner}`: the midline has non-finite values.")
    if n_angles < 2:
        raise ModwormError(f"`{owner}.n_angles` must be >= 2; got {n_angles!r}.")
    ds = np.hypot(np.diff(mx, axis=1), np.diff(my, axis=1))
    s = np.concatenate([np.zeros((mx.shape[0], 1)), np.cumsum(ds, axis=1)], axis=1)
    out = np.empty((mx.shape[0], n_angles))
    for i in range(mx.shape[0]):
        if s[i, -1] <= 0:
            raise ModwormError(f"`{owner}`: the midline has zero length at frame {i}.")
        keep = np.r_[True, ds[i] > 0]  # repeated points would stall np.interp
        q = np.linspace(0.0, s[i, -1], n_angles + 1)
        xq = np.interp(q, s[i, keep], mx[i, keep])
        yq = np.interp(q, s[i, keep], my[i, keep])
        out[i] = np.unwrap(np.arctan2(np.diff(yq), np.diff(xq)))
    if subtract_mean:
        out = out - out.mean(axis=1, keepdims=True)
    return out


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
    if isinstance(phi, xr.Dataset):
        if t_s is not None:
            raise ModwormError(f"`{owner}`: give either a Dataset or the arrays, not both.")
        src, t = phi, (dataset_time(owner, phi) if need_t else None)
    else:
        src, t, _ = angles(owner, phi, t_s, need_t=need_t)
    a = np.asarray(eigenworm_projections(src, basis, along=along, segment_lengths=segment_lengths))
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


def travelling_wave_coefficients(
    basis: ArrayLike,
    *,
    wavelength_bl: float = 0.65,
) -> np.ndarray:
    r"""Normalised eigenworm coefficients of an ideal travelling sine wave (SM §XII).

    A constructed reference for the eigenworm error (Eq. 34) where no experimental
    coefficients are at hand: body angles
    :math:`\theta_j(t) = \cos(2\pi s_j/\lambda - \omega t)` at the 48 points
    :math:`s_j = j/47` of the body (head 0, tail 1; :func:`body_angles` with
    ``along="index"`` samples the same way), each frame's mean removed, projected on
    the modes; the 2-norm of each mode's projection over whole periods, normalised to
    sum 1 (as :func:`eigenworm_coefficients` does). Over whole periods the 2-norm of
    mode k is proportional to :math:`|\sum_j B_{jk} (e^{i 2\pi s_j/\lambda} - m)|`
    (m the mean over j), so the result is exact, and independent of the amplitude, the
    period and the direction of travel (forward and backward waves give the same).

    Parameters
    ----------
    basis:
        (48, K) eigenworm modes.
    wavelength_bl:
        Wavelength λ of the body wave in body lengths (default 0.65: crawling on agar,
        where λ/L is about 0.6–0.7; in water it is about 1.5).

    Returns
    -------
    numpy.ndarray
        (K,) coefficients summing to 1.
    """
    b = check_basis(basis, what="travelling_wave_coefficients basis")
    lam = float(wavelength_bl)
    if not (np.isfinite(lam) and lam > 0):
        raise ModwormError(
            f"travelling_wave_coefficients: wavelength_bl must be a positive number of body "
            f"lengths (e.g. 0.65); got {wavelength_bl!r}."
        )
    s = np.linspace(0.0, 1.0, b.shape[0])
    z = np.exp(2j * np.pi * s / lam)
    z = z - z.mean()
    c = np.abs(z @ b)
    return c / c.sum()


@dataclasses.dataclass(frozen=True)
class Eigenworms:
    """Result of :func:`eigenworms`.

    Attributes
    ----------
    basis:
        (48, K) modes used.
    basis_source:
        Where they came from: the file name, ``"array"`` or ``"pca"`` (of this run).
    coefficients:
        (K,) normalised coefficients of the window, summing to 1
        (:func:`eigenworm_coefficients`).
    variance_explained:
        (K,) share of the window's posture variance (Σ_j var θ_j) on each mode.
    time_s, projections:
        The window's frame times (s) and projections a_k(t) (time × K, rad).
    reference:
        (K,) reference coefficients, if given.
    error:
        Normalised coefficient error against :attr:`reference` (Eq. 34), if given.
    along:
        How the 48 body angles were obtained (:func:`body_angles`).
    """

    basis: np.ndarray
    basis_source: str
    coefficients: np.ndarray
    variance_explained: np.ndarray
    time_s: np.ndarray
    projections: np.ndarray
    reference: np.ndarray | None
    error: float | None
    along: str

    def summary(self) -> dict:
        """JSON-ready numbers (without the time series)."""
        return {
            "basis_source": self.basis_source,
            "n_modes": int(self.basis.shape[1]),
            "along": self.along,
            "t0_s": float(self.time_s[0]),
            "t1_s": float(self.time_s[-1]),
            "coefficients": [float(c) for c in self.coefficients],
            "variance_explained": [float(v) for v in self.variance_explained],
            "reference_coefficients": None
            if self.reference is None
            else [float(c) for c in self.reference],
            "error": self.error,
        }


def eigenworms(
    phi: ArrayLike | xr.Dataset,
    t_s: ArrayLike | None = None,
    *,
    basis: ArrayLike | str | os.PathLike | None = None,
    n_modes: int = 7,
    reference: ArrayLike | str | os.PathLike | None = None,
    discard_s: float = 1.0,
    t1_s: float | None = None,
    along: Along = "index",
    segment_lengths: ArrayLike | None = None,
    basis_variable: str | None = None,
    reference_variable: str | None = None,
) -> Eigenworms:
    """Eigenworm coefficients of a run and, given reference ones, their error (SM §XII).

    Parameters
    ----------
    phi, t_s:
        Segment angles (time × segments, rad) and frame times (s), or a result Dataset.
    basis:
        A (48, K) array, a basis file (:func:`load_eigenworm_basis`), or ``None`` for
        a PCA basis of this run's postures (:func:`eigenworm_basis_pca`, over the
        window).
    n_modes:
        Modes used (default 7, the paper's); a file's first ``n_modes`` columns.
    reference:
        Reference coefficients (K numbers, or a file for :func:`load_coefficients`);
        the error of Eq. 34 is then computed.
    discard_s:
        Transient dropped from the start (s), default 1.
    t1_s:
        End of the window (s); default the end of the run.
    along:
        How the 48 body angles are obtained (:func:`body_angles`): ``"index"``
        (default, the paper's interpolation of the 24 segment angles in the segment
        index), ``"arc_length"`` or ``"midline"``.
    basis_variable, reference_variable:
        Name of the array in a ``.mat``/``.json`` basis or reference file holding
        several.

    Returns
    -------
    Eigenworms
    """
    owner = "eigenworms"
    if isinstance(phi, xr.Dataset):
        if t_s is not None:
            raise ModwormError(f"`{owner}`: give either a Dataset or the arrays, not both.")
        t = dataset_time(owner, phi)
        src = phi
    else:
        src, t, _ = angles(owner, phi, t_s, need_t=True)
    theta = body_angles(src, along=along, segment_lengths=segment_lengths)
    if t.shape[0] != theta.shape[0]:
        raise ModwormError(f"`{owner}`: {t.shape[0]} frame times for {theta.shape[0]} frames.")
    if not np.isfinite(discard_s) or discard_s < 0:
        raise ModwormError(f"`{owner}.discard_s` must be >= 0 (s); got {discard_s!r}.")
    m = window(owner, t, t[0] + float(discard_s), t1_s)
    theta, tw = theta[m], t[m]
    if basis is None:
        b = eigenworm_basis_pca(theta, n_modes=n_modes)
        source = "pca"
    elif isinstance(basis, (str, os.PathLike)):
        b = load_eigenworm_basis(basis, variable=basis_variable)
        b = b[:, : min(n_modes, b.shape[1])]
        source = Path(basis).name
    else:
        b = check_basis(basis, n_modes=min(n_modes, np.shape(basis)[-1]))
        source = "array"
    a = theta @ b
    norms = np.linalg.norm(a, axis=0)
    if norms.sum() == 0:
        raise ModwormError(f"`{owner}`: the body is straight in every frame; no mode content.")
    coef = norms / norms.sum()
    total_var = float(theta.var(axis=0).sum())
    var_exp = a.var(axis=0) / total_var if total_var > 0 else np.zeros(b.shape[1])
    ref = err = None
    if reference is not None:
        ref = (
            load_coefficients(reference, variable=reference_variable)
            if isinstance(reference, (str, os.PathLike))
            else np.asarray(reference, dtype=np.float64)
        )
        if ref.shape != coef.shape:
            raise ModwormError(
                f"`{owner}`: {ref.size} reference coefficients for {coef.size} modes; give "
                f"as many as the basis has modes (n_modes={b.shape[1]})."
            )
        err = eigenworm_error(coef, ref)
    return Eigenworms(
        basis=b,
        basis_source=source,
        coefficients=coef,
        variance_explained=var_exp,
        time_s=tw,
        projections=a,
        reference=ref,
        error=err,
        along=str(along),
    )
