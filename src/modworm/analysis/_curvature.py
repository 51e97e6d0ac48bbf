"""Curvature kymograph: joint angles along the body over time."""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm.analysis._inputs import angles, check_segment_lengths, time_series

__all__ = ["curvature_kymograph", "joint_angles"]


def joint_angles(phi: np.ndarray) -> np.ndarray:
    r"""Bend at each joint, :math:`\varphi_{k+1} - \varphi_k` wrapped into [-π, π) (rad)."""
    d = np.diff(phi, axis=-1)
    return (d + np.pi) % (2.0 * np.pi) - np.pi


def curvature_kymograph(
    phi: ArrayLike | xr.Dataset,
    *,
    per_length: bool = False,
    segment_lengths: ArrayLike | None = None,
) -> np.ndarray | xr.DataArray:
    r"""Curvature along the body over time, head to tail.

    Parameters
    ----------
    phi:
        Segment angles (time × segments, rad, head first; docs/equations.md §5), or a result
        Dataset with variable ``phi``.
    per_length:
        ``False`` (default): the joint angle in rad. ``True``: divide by the distance
        between the two segments' centres, :math:`(h_k + h_{k+1})/2`, giving a
        curvature in rad per body unit.
    segment_lengths:
        :math:`h_k` (body units) for ``per_length``; default the base body's.

    Returns
    -------
    numpy.ndarray or xarray.DataArray
        Shape (T, n_segments − 1); column k is joint k (between segments k and k+1,
        head first). For a Dataset, dims ``time``, ``joint`` (joint numbers 1..23).

    Notes
    -----
    .. math::

        \kappa_k(t) = \frac{\varphi_{k+1}(t) - \varphi_k(t)}{(h_k + h_{k+1})/2}
        \quad\text{(or the numerator alone)}

    Differences are wrapped into [-π, π), so angles given modulo 2π work too.
    """
    owner = "curvature_kymograph"
    p, _, ds = angles(owner, phi, None, need_t=False)
    kappa = joint_angles(p)
    units = "rad"
    if per_length:
        h = check_segment_lengths(owner, segment_lengths, p.shape[1])
        kappa = kappa / (0.5 * (h[:-1] + h[1:]))
        units = "rad / body unit"
    return time_series(
        kappa, ds, "curvature", units, "curvature along the body (head to tail)",
        extra_dims=("joint",), extra_coords={"joint": np.arange(1, kappa.shape[1] + 1)},
    )  # fmt: skip
