"""Input handling shared by the analyses: arrays or a result Dataset (private).

A closed-loop result Dataset (docs/equations.md §5, produced by the engine) has dims ``time``
(s), ``segment`` (24, head first), ``midline_point`` (192), ``muscle`` (48) and
``neuron``; variables ``x``, ``y``, ``phi`` (time × segment, body units), ``V``,
``Vth`` (time × neuron, mV), ….
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import xarray as xr

from modworm._errors import ModwormError

__all__: list[str] = []

LengthUnit = Literal["body_lengths", "um", "body_units"]

#: Segment lengths of the base body (docs/equations.md §5): 20 of 1, then 4 of 0.1.
DEFAULT_SEGMENT_LENGTHS = np.array([1.0] * 20 + [0.1] * 4)

_UNIT_LABEL = {"body_lengths": "body lengths", "um": "µm", "body_units": "body units"}


def length_scale(
    owner: str, unit: str, body_length_um: float, body_length_units: float
) -> tuple[float, str]:
    """Factor from body units to ``unit`` and the unit's label."""
    if unit not in _UNIT_LABEL:
        raise ModwormError(
            f"`{owner}`: unit {unit!r} is not known; expected one of {list(_UNIT_LABEL)}."
        )
    for name, v in (("body_length_um", body_length_um), ("body_length_units", body_length_units)):
        if not np.isfinite(v) or v <= 0:
            raise ModwormError(f"`{owner}.{name}` must be > 0; got {v!r}.")
    if unit == "body_units":
        return 1.0, _UNIT_LABEL[unit]
    if unit == "body_lengths":
        return 1.0 / body_length_units, _UNIT_LABEL[unit]
    return body_length_um / body_length_units, _UNIT_LABEL[unit]


def _var(owner: str, ds: xr.Dataset, name: str, dims: tuple[str, ...]) -> np.ndarray:
    if name not in ds.variables:
        raise ModwormError(
            f"`{owner}`: the Dataset has no variable {name!r}; it has "
            f"{sorted(str(v) for v in ds.data_vars)}. Pass arrays instead, or a closed-loop "
            "result Dataset (docs/equations.md §5)."
        )
    da = ds[name]
    if set(da.dims) != set(dims):
        raise ModwormError(
            f"`{owner}`: Dataset variable {name!r} has dims {da.dims}; expected {dims}."
        )
    return np.asarray(da.transpose(*dims).values, dtype=np.float64)


def dataset_time(owner: str, ds: xr.Dataset) -> np.ndarray:
    if "time" not in ds.coords and "time" not in ds.variables:
        raise ModwormError(f"`{owner}`: the Dataset has no `time` coordinate (s).")
    return np.asarray(ds["time"].values, dtype=np.float64)


def _finite(owner: str, name: str, a: np.ndarray) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ModwormError(
            f"`{owner}`: `{name}` has {int(bad.sum())} non-finite value(s) (NaN/inf), first at "
            f"index {idx}; analyse the finite part of the run (e.g. up to the blow-up time)."
        )


def check_time(owner: str, t: Any, n_frames: int) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.shape[0] != n_frames:
        raise ModwormError(
            f"`{owner}`: `t_s` must be a 1-D array of the {n_frames} frame times (s); got "
            f"shape {t.shape}."
        )
    _finite(owner, "t_s", t)
    if n_frames > 1 and np.any(np.diff(t) <= 0):
        raise ModwormError(f"`{owner}`: `t_s` must be strictly increasing.")
    return t


def body_xy(
    owner: str, x: Any, y: Any, t_s: Any, *, need_t: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, xr.Dataset | None]:
    """(x, y, t, ds): body points (time × point) from arrays or a result Dataset."""
    if isinstance(x, xr.Dataset):
        ds = x
        if y is not None or t_s is not None:
            raise ModwormError(
                f"`{owner}`: give either a Dataset or the arrays (x, y, t_s), not both."
            )
        xa = _var(owner, ds, "x", ("time", "segment"))
        ya = _var(owner, ds, "y", ("time", "segment"))
        t = dataset_time(owner, ds)
    else:
        ds = None
        if y is None:
            raise ModwormError(
                f"`{owner}`: give the body points as x and y arrays (time × points, body "
                "units), or a result Dataset with variables `x`, `y`."
            )
        xa = np.asarray(x, dtype=np.float64)
        ya = np.asarray(y, dtype=np.float64)
        if xa.ndim != 2 or xa.shape != ya.shape or xa.shape[1] < 2:
            raise ModwormError(
                f"`{owner}`: x and y must both have shape (T, n_points) with n_points >= 2 "
                f"(time × body points, head first); got {xa.shape} and {ya.shape}."
            )
        t = t_s
    _finite(owner, "x", xa)
    _finite(owner, "y", ya)
    if t is None:
        if need_t:
            raise ModwormError(f"`{owner}` needs the frame times `t_s` (s).")
    else:
        t = check_time(owner, t, xa.shape[0])
    return xa, ya, t, ds


def angles(
    owner: str, phi: Any, t_s: Any, *, need_t: bool
) -> tuple[np.ndarray, np.ndarray | None, xr.Dataset | None]:
    """(phi, t, ds): segment angles (time × segment, rad) from an array or a Dataset."""
    if isinstance(phi, xr.Dataset):
        ds = phi
        if t_s is not None:
            raise ModwormError(f"`{owner}`: give either a Dataset or the arrays, not both.")
        p = _var(owner, ds, "phi", ("time", "segment"))
        t = dataset_time(owner, ds)
    else:
        ds = None
        p = np.asarray(phi, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] < 2:
            raise ModwormError(
                f"`{owner}`: `phi` must have shape (T, n_segments) (time × segment angles, "
                f"rad, head first); got {p.shape}."
            )
        t = t_s
    _finite(owner, "phi", p)
    if t is None:
        if need_t:
            raise ModwormError(f"`{owner}` needs the frame times `t_s` (s).")
    else:
        t = check_time(owner, t, p.shape[0])
    return p, t, ds


def window(owner: str, t: np.ndarray, t0_s: float | None, t1_s: float | None) -> np.ndarray:
    """Boolean mask of frames with t0_s <= t <= t1_s (None = open end); at least 2 frames."""
    lo = -np.inf if t0_s is None else float(t0_s)
    hi = np.inf if t1_s is None else float(t1_s)
    if lo > hi:
        raise ModwormError(f"`{owner}`: the window start t0_s={lo} is after t1_s={hi}.")
    # a little slack so that 2.0 includes a frame stored as 1.9999999999
    eps = 1e-9 * max(1.0, float(np.abs(t).max()) if t.size else 1.0)
    mask = (t >= lo - eps) & (t <= hi + eps)
    if mask.sum() < 2:
        raise ModwormError(
            f"`{owner}`: the window [{t0_s}, {t1_s}] s holds {int(mask.sum())} frame(s); the run "
            f"covers [{t[0]}, {t[-1]}] s. Choose a window with at least two frames."
        )
    return mask


def time_series(
    values: np.ndarray,
    ds: xr.Dataset | None,
    name: str,
    units: str,
    long_name: str,
    *,
    extra_dims: tuple[str, ...] = (),
    extra_coords: dict[str, Any] | None = None,
) -> np.ndarray | xr.DataArray:
    """``values`` (time first) as NumPy, or as a DataArray on the Dataset's time axis."""
    if ds is None:
        return values
    coords: dict[str, Any] = {"time": ds["time"].values}
    coords.update(extra_coords or {})
    return xr.DataArray(
        values,
        dims=("time", *extra_dims),
        coords=coords,
        name=name,
        attrs={"units": units, "long_name": long_name},
    )


def check_segment_lengths(owner: str, segment_lengths: Any, n: int) -> np.ndarray:
    if segment_lengths is None:
        if n != DEFAULT_SEGMENT_LENGTHS.size:
            raise ModwormError(
                f"`{owner}`: the body has {n} segments; the default segment lengths are for 24. "
                "Give `segment_lengths` (body units)."
            )
        return DEFAULT_SEGMENT_LENGTHS
    h = np.asarray(segment_lengths, dtype=np.float64)
    if h.shape != (n,) or not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise ModwormError(
            f"`{owner}.segment_lengths` must be {n} positive lengths (body units); got "
            f"shape {h.shape}."
        )
    return h


def delta_v(
    owner: str, V: Any, Vth: Any, t_s: Any, neuron_names: Any = None
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...] | None, list[str] | None]:
    """(ΔV, t, names, groups): ΔV = V − Vth (time × neuron, mV) from arrays or a Dataset.

    With a Dataset (variables ``V``, ``Vth`` with dims ``time``, ``neuron``) the names
    come from the ``neuron`` coordinate (unless ``neuron_names`` is given) and the
    groups from a ``group`` coordinate, if present. With arrays ``Vth=None`` means
    ``V`` is already ΔV.
    """
    groups = None
    if isinstance(V, xr.Dataset):
        ds = V
        if Vth is not None or t_s is not None:
            raise ModwormError(f"`{owner}`: give either a Dataset or the arrays, not both.")
        for name in ("V", "Vth"):
            if name not in ds.variables or set(ds[name].dims) != {"time", "neuron"}:
                raise ModwormError(
                    f"`{owner}`: the Dataset needs variable {name!r} with dims (time, neuron)."
                )
        v = np.asarray(ds["V"].transpose("time", "neuron").values, dtype=np.float64)
        vth = np.asarray(ds["Vth"].transpose("time", "neuron").values, dtype=np.float64)
        t = dataset_time(owner, ds)
        if neuron_names is None and "neuron" in ds.coords:
            neuron_names = [str(n) for n in ds["neuron"].values]
        if "group" in ds.coords and ds["group"].dims == ("neuron",):
            groups = [str(g) for g in ds["group"].values]
    else:
        v = np.asarray(V, dtype=np.float64)
        vth = np.zeros_like(v) if Vth is None else np.asarray(Vth, dtype=np.float64)
        if v.ndim != 2 or vth.shape != v.shape:
            raise ModwormError(
                f"`{owner}`: V and Vth must both have shape (T, n_neurons) (time × neurons, mV);"
                f" got {v.shape} and {vth.shape}."
            )
        if t_s is None:
            raise ModwormError(f"`{owner}` needs the frame times `t_s` (s).")
        t = t_s
    t = check_time(owner, t, v.shape[0])
    dv = v - vth
    if not np.all(np.isfinite(dv)):
        raise ModwormError(f"`{owner}`: ΔV has non-finite values; analyse the finite part.")
    names = None if neuron_names is None else tuple(str(s) for s in neuron_names)
    if names is not None and len(names) != v.shape[1]:
        raise ModwormError(
            f"`{owner}.neuron_names` has {len(names)} names for {v.shape[1]} neurons."
        )
    return dv, t, names, groups
