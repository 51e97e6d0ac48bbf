"""Centre-of-mass path, distance travelled and net displacement."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm.analysis._inputs import (
    LengthUnit,
    body_xy,
    check_segment_lengths,
    length_scale,
    time_series,
    window,
)
from modworm.units import BODY_LENGTH_UM, BODY_LENGTH_UNITS

__all__ = ["center_of_mass", "distance_travelled", "net_displacement", "path_length"]


def _com(
    owner: str, x: np.ndarray, y: np.ndarray, mass_weighted: bool, segment_lengths: Any
) -> np.ndarray:
    if mass_weighted:
        w = check_segment_lengths(owner, segment_lengths, x.shape[1])
        w = w / w.sum()
    else:
        w = np.full(x.shape[1], 1.0 / x.shape[1])
    return np.stack([x @ w, y @ w], axis=-1)


def center_of_mass(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    *,
    mass_weighted: bool = False,
    segment_lengths: ArrayLike | None = None,
    unit: LengthUnit = "body_units",
    body_length_um: float = BODY_LENGTH_UM,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> np.ndarray | xr.DataArray:
    r"""Centre of mass of the body points over time.

    Parameters
    ----------
    x, y:
        Body points (time × points, body units, head first), or a result Dataset as
        ``x`` (variables ``x``, ``y``; then leave ``y`` out).
    mass_weighted:
        ``False`` (default): the plain mean of the points. ``True``: weights
        proportional to the segment masses :math:`m_k = \rho \pi a^2 h_k`, i.e. to the
        segment lengths :math:`h_k` (the radius is uniform in the base body).
    segment_lengths:
        :math:`h_k` (body units) for ``mass_weighted``; default the base body's
        (20 × 1, 4 × 0.1).
    unit:
        ``"body_units"`` (default), ``"body_lengths"`` (÷ ``body_length_units``) or
        ``"um"`` (× ``body_length_um / body_length_units``).

    Returns
    -------
    numpy.ndarray or xarray.DataArray
        Shape (T, 2): columns x and y of the centre of mass, in ``unit``
        (a DataArray with dims ``time``, ``component`` for a Dataset input).

    Notes
    -----
    .. math:: \mathbf{c}(t) = \sum_k w_k \mathbf{p}_k(t) \big/ \sum_k w_k
    """
    owner = "center_of_mass"
    xa, ya, _, ds = body_xy(owner, x, y, None, need_t=False)
    scale, label = length_scale(owner, unit, body_length_um, body_length_units)
    com = _com(owner, xa, ya, mass_weighted, segment_lengths) * scale
    return time_series(
        com, ds, "center_of_mass", label, "centre of mass",
        extra_dims=("component",), extra_coords={"component": ["x", "y"]},
    )  # fmt: skip


def path_length(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    mass_weighted: bool = False,
    unit: LengthUnit = "body_lengths",
    body_length_um: float = BODY_LENGTH_UM,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> float:
    r"""Distance travelled by the centre of mass: the length of its path.

    Parameters
    ----------
    x, y, t_s:
        Body points (time × points, body units) and frame times (s), or a result
        Dataset as ``x``. ``t_s`` is needed only for a window.
    t0_s, t1_s:
        Window [t0_s, t1_s] (s), ends included; default the whole run.
    mass_weighted:
        Use the mass-weighted centre of mass (see :func:`center_of_mass`).
    unit:
        ``"body_lengths"`` (default), ``"um"`` or ``"body_units"``.

    Returns
    -------
    float
        :math:`\sum_n |\mathbf{c}(t_{n+1}) - \mathbf{c}(t_n)|` over the window, in
        ``unit``. Includes the side-to-side wobble of the centre of mass, so it is at
        least :func:`net_displacement`.
    """
    owner = "path_length"
    com, _ = _windowed_com(owner, x, y, t_s, t0_s, t1_s, mass_weighted)
    scale, _ = length_scale(owner, unit, body_length_um, body_length_units)
    return float(np.hypot(*np.diff(com, axis=0).T).sum() * scale)


#: Another name for :func:`path_length`.
distance_travelled = path_length


def net_displacement(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    mass_weighted: bool = False,
    unit: LengthUnit = "body_lengths",
    body_length_um: float = BODY_LENGTH_UM,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> float:
    r"""Straight-line distance between the first and last centre of mass of a window.

    Parameters are those of :func:`path_length`.

    Returns
    -------
    float
        :math:`|\mathbf{c}(t_1) - \mathbf{c}(t_0)|` in ``unit`` (default body lengths).
    """
    owner = "net_displacement"
    com, _ = _windowed_com(owner, x, y, t_s, t0_s, t1_s, mass_weighted)
    scale, _ = length_scale(owner, unit, body_length_um, body_length_units)
    return float(np.hypot(*(com[-1] - com[0])) * scale)


def _windowed_com(owner, x, y, t_s, t0_s, t1_s, mass_weighted):
    need_t = t0_s is not None or t1_s is not None
    xa, ya, t, _ = body_xy(owner, x, y, t_s, need_t=need_t)
    com = _com(owner, xa, ya, mass_weighted, None)
    if t is not None:
        mask = window(owner, t, t0_s, t1_s)
        return com[mask], t[mask]
    return com, t
