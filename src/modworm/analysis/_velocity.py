"""Signed locomotion velocity along the head direction (docs/equations.md §9)."""

from __future__ import annotations

from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._inputs import LengthUnit, body_xy, length_scale, time_series, window
from modworm.analysis._path import _com
from modworm.units import BODY_LENGTH_UM, BODY_LENGTH_UNITS

__all__ = ["head_direction", "locomotion_direction", "mean_signed_speed", "signed_velocity"]

Direction = Literal["forward", "backward", "none"]


def _head_direction(owner: str, x: np.ndarray, y: np.ndarray, posterior_index: int) -> np.ndarray:
    n = x.shape[1]
    if not -n <= posterior_index < n or posterior_index % n == 0:
        raise ModwormError(
            f"`{owner}.posterior_index` must index a body point other than the head (0) among "
            f"the {n} points (-1 = tail); got {posterior_index!r}."
        )
    d = np.stack([x[:, 0] - x[:, posterior_index], y[:, 0] - y[:, posterior_index]], axis=-1)
    norm = np.hypot(d[:, 0], d[:, 1])
    if np.any(norm == 0):
        i = int(np.argmax(norm == 0))
        raise ModwormError(
            f"`{owner}`: the head and body point {posterior_index} coincide at frame {i}, so the "
            "head direction is undefined; choose another `posterior_index`."
        )
    return d / norm[:, None]


def head_direction(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    *,
    posterior_index: int = -1,
) -> np.ndarray | xr.DataArray:
    r"""Unit vector from a posterior body point towards the head, over time.

    Parameters
    ----------
    x, y:
        Body points (time × points, body units; point 0 is the head, docs/equations.md §5), or
        a result Dataset as ``x``.
    posterior_index:
        0-based index of the posterior point (default -1, the tail tip).

    Returns
    -------
    numpy.ndarray or xarray.DataArray
        Shape (T, 2), dimensionless:
        :math:`\hat{\mathbf{d}} = (\mathbf{p}_0 - \mathbf{p}_j)/|\mathbf{p}_0 - \mathbf{p}_j|`.
    """
    owner = "head_direction"
    xa, ya, _, ds = body_xy(owner, x, y, None, need_t=False)
    d = _head_direction(owner, xa, ya, posterior_index)
    return time_series(
        d, ds, "head_direction", "1", "unit vector towards the head",
        extra_dims=("component",), extra_coords={"component": ["x", "y"]},
    )  # fmt: skip


def _signed_velocity(owner, x, y, t_s, posterior_index, mass_weighted):
    xa, ya, t, ds = body_xy(owner, x, y, t_s, need_t=True)
    if xa.shape[0] < 2:
        raise ModwormError(f"`{owner}` needs at least two frames; got {xa.shape[0]}.")
    com = _com(owner, xa, ya, mass_weighted, None)
    v = np.gradient(com, t, axis=0)  # central differences inside, one-sided at the ends
    d = _head_direction(owner, xa, ya, posterior_index)
    return np.einsum("ti,ti->t", v, d), t, ds


def signed_velocity(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    posterior_index: int = -1,
    mass_weighted: bool = False,
    unit: LengthUnit = "body_lengths",
    body_length_um: float = BODY_LENGTH_UM,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> np.ndarray | xr.DataArray:
    r"""Velocity of the centre of mass along the head direction; forward is positive.

    Parameters
    ----------
    x, y, t_s:
        Body points (time × points, body units, head first) and frame times (s), or a
        result Dataset as ``x``.
    posterior_index:
        Posterior point of the head direction (see :func:`head_direction`; default the
        tail tip).
    mass_weighted:
        Use the mass-weighted centre of mass (see :func:`center_of_mass`).
    unit:
        Length unit of the speed: ``"body_lengths"`` (default: body lengths/s), ``"um"``
        (µm/s, with ``body_length_um`` per ``body_length_units``) or ``"body_units"``.

    Returns
    -------
    numpy.ndarray or xarray.DataArray
        Shape (T,), ``unit``/s.

    Notes
    -----
    docs/equations.md §9:

    .. math::

        v(t) = \dot{\mathbf{c}}(t) \cdot \hat{\mathbf{d}}(t), \qquad
        \dot{\mathbf{c}}(t_n) \approx
        \frac{\mathbf{c}(t_{n+1}) - \mathbf{c}(t_{n-1})}{t_{n+1} - t_{n-1}}

    with :math:`\mathbf{c}` the centre of mass and :math:`\hat{\mathbf{d}}` the unit
    vector towards the head (central differences; one-sided at the first and last
    frame). Moving head-first gives :math:`v > 0`.
    """
    owner = "signed_velocity"
    v, _, ds = _signed_velocity(owner, x, y, t_s, posterior_index, mass_weighted)
    scale, label = length_scale(owner, unit, body_length_um, body_length_units)
    return time_series(v * scale, ds, "signed_velocity", f"{label}/s", "signed speed")


def mean_signed_speed(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    posterior_index: int = -1,
    mass_weighted: bool = False,
    unit: LengthUnit = "body_lengths",
    body_length_um: float = BODY_LENGTH_UM,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> float:
    r"""Mean of :func:`signed_velocity` over the frames with ``t0_s <= t <= t1_s``.

    Parameters are those of :func:`signed_velocity`, plus the window ends (s; default
    the whole run).

    Returns
    -------
    float
        :math:`\bar v` in ``unit``/s (default body lengths/s); > 0 forward.
    """
    owner = "mean_signed_speed"
    v, t, _ = _signed_velocity(owner, x, y, t_s, posterior_index, mass_weighted)
    scale, _ = length_scale(owner, unit, body_length_um, body_length_units)
    return float(v[window(owner, t, t0_s, t1_s)].mean() * scale)


def locomotion_direction(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    threshold_body_lengths_per_s: float = 0.02,
    posterior_index: int = -1,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> Direction:
    """Direction of locomotion over a window from :func:`mean_signed_speed`.

    Parameters
    ----------
    x, y, t_s, t0_s, t1_s, posterior_index:
        As in :func:`mean_signed_speed`.
    threshold_body_lengths_per_s:
        Mean speeds with :math:`|\\bar v|` below this (body lengths/s, default 0.02)
        count as ``"none"``.

    Returns
    -------
    {"forward", "backward", "none"}
    """
    owner = "locomotion_direction"
    thr = float(threshold_body_lengths_per_s)
    if not np.isfinite(thr) or thr < 0:
        raise ModwormError(f"`{owner}.threshold_body_lengths_per_s` must be >= 0; got {thr!r}.")
    v = mean_signed_speed(
        x, y, t_s, t0_s=t0_s, t1_s=t1_s, posterior_index=posterior_index,
        unit="body_lengths", body_length_units=body_length_units,
    )  # fmt: skip
    if v > thr:
        return "forward"
    if v < -thr:
        return "backward"
    return "none"
