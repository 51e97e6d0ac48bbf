"""Heading of the body over time and the turning angle of a window."""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm.analysis._inputs import body_xy, time_series, window
from modworm.analysis._velocity import _head_direction

__all__ = ["heading", "turning_angle"]


def heading(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    *,
    posterior_index: int = -1,
) -> np.ndarray | xr.DataArray:
    r"""Angle of the head direction over time, unwrapped (rad).

    Parameters
    ----------
    x, y:
        Body points (time × points, body units, head first), or a result Dataset as ``x``.
    posterior_index:
        Posterior point of the head direction (default -1, the tail tip).

    Returns
    -------
    numpy.ndarray or xarray.DataArray
        Shape (T,), rad: :math:`\theta(t) = \operatorname{atan2}(\hat d_y, \hat d_x)`
        made continuous in time (jumps of more than π between frames are unwrapped),
        counter-clockwise positive.
    """
    owner = "heading"
    xa, ya, _, ds = body_xy(owner, x, y, None, need_t=False)
    d = _head_direction(owner, xa, ya, posterior_index)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return time_series(theta, ds, "heading", "rad", "heading (angle of the head direction)")


def turning_angle(
    x: ArrayLike | xr.Dataset,
    y: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    posterior_index: int = -1,
) -> float:
    r"""Net change of :func:`heading` over the window [t0_s, t1_s] (rad).

    Parameters
    ----------
    x, y, t_s:
        Body points and frame times (s), or a result Dataset as ``x``; ``t_s`` is
        needed only with a window.
    t0_s, t1_s:
        Window ends (s, included); default the whole run.
    posterior_index:
        As in :func:`heading`.

    Returns
    -------
    float
        :math:`\theta(t_1) - \theta(t_0)` (rad), counter-clockwise positive; one full
        counter-clockwise loop gives :math:`2\pi`.
    """
    owner = "turning_angle"
    need_t = t0_s is not None or t1_s is not None
    xa, ya, t, _ = body_xy(owner, x, y, t_s, need_t=need_t)
    d = _head_direction(owner, xa, ya, posterior_index)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    if t is not None:
        theta = theta[window(owner, t, t0_s, t1_s)]
    return float(theta[-1] - theta[0])
