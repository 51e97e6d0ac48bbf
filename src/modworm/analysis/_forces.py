"""Balance of the ventral and dorsal muscle forces (Fig. 6B2).

The paper contrasts two postures of an RIV turn: during *neck straightening* the
dorsal and ventral forces on the neck balance and cancel, during the *ventral turn*
a strong net ventral force acts. This module measures that balance from the
``muscle_force`` of a closed-loop run (time × 48: dorsal 1..24, then ventral 1..24,
head first; docs/equations.md §4).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._inputs import check_time, dataset_time, window

__all__ = ["ForceBalance", "force_balance", "split_dorsal_ventral"]

#: Muscle segments per side of the base body.
N_MUSCLE_SEGMENTS = 24


@dataclasses.dataclass(frozen=True)
class ForceBalance:
    """Result of :func:`force_balance`.

    Attributes
    ----------
    segments:
        The muscle segments analysed (1-based, head first).
    time_s:
        Frame times of the window (s).
    dorsal, ventral:
        Forces of those segments (time × segment, body force units, ≥ 0).
    net:
        ``ventral − dorsal`` per frame and segment: > 0 a net ventral force.
    dorsal_total, ventral_total:
        Sum over the segments per frame.
    mean_dorsal, mean_ventral:
        Time means of the totals over the window.
    mean_net:
        ``mean_ventral − mean_dorsal``.
    balance_index:
        ``(mean_ventral − mean_dorsal) / (mean_ventral + mean_dorsal)`` in [−1, 1]:
        0 balanced, +1 only ventral, −1 only dorsal (NaN if both are 0).
    mean_abs_net_fraction:
        Mean over frames and segments of ``|ventral − dorsal|`` divided by the mean of
        ``ventral + dorsal``: 0 when the two sides cancel at every segment at every
        moment, 1 when only one side pulls at a time (the alternation of crawling).
    net_by_segment:
        Time mean of :attr:`net` per segment.
    """

    segments: tuple[int, ...]
    time_s: np.ndarray
    dorsal: np.ndarray
    ventral: np.ndarray
    net: np.ndarray
    dorsal_total: np.ndarray
    ventral_total: np.ndarray
    mean_dorsal: float
    mean_ventral: float
    mean_net: float
    balance_index: float
    mean_abs_net_fraction: float
    net_by_segment: np.ndarray

    def summary(self) -> dict:
        """JSON-ready numbers (without the time series)."""

        def f(v):
            return None if not np.isfinite(v) else float(v)

        return {
            "segments": list(self.segments),
            "t0_s": float(self.time_s[0]),
            "t1_s": float(self.time_s[-1]),
            "mean_dorsal": f(self.mean_dorsal),
            "mean_ventral": f(self.mean_ventral),
            "mean_net_ventral_minus_dorsal": f(self.mean_net),
            "balance_index": f(self.balance_index),
            "mean_abs_net_fraction": f(self.mean_abs_net_fraction),
            "net_by_segment": [f(v) for v in self.net_by_segment],
        }


def split_dorsal_ventral(ds: xr.Dataset, owner: str = "split_dorsal_ventral"):
    """(dorsal, ventral, t): the (time × 24) forces of each side from a result Dataset.

    The side of each muscle comes from a ``side`` coordinate (``"dorsal"`` /
    ``"ventral"``), else from labels starting with ``D``/``V``, else the first half is
    dorsal (the engine's layout).
    """
    if "muscle_force" not in ds.data_vars:
        raise ModwormError(
            f"`{owner}` needs the `muscle_force` variable (time × muscle) of a closed-loop "
            f"run; the Dataset has {sorted(map(str, ds.data_vars))}."
        )
    da = ds["muscle_force"]
    if set(da.dims) != {"time", "muscle"}:
        raise ModwormError(f"`{owner}`: `muscle_force` must have dims (time, muscle).")
    f = np.asarray(da.transpose("time", "muscle").values, dtype=np.float64)
    n = f.shape[1]
    if "side" in ds.coords and ds["side"].dims == ("muscle",):
        side = np.array([str(s) for s in ds["side"].values])
    elif "muscle" in ds.coords and all(str(m)[:1] in "DV" for m in ds["muscle"].values):
        side = np.array(["dorsal" if str(m)[0] == "D" else "ventral" for m in ds["muscle"].values])
    else:
        side = np.array(["dorsal"] * (n // 2) + ["ventral"] * (n - n // 2))
    d, v = f[:, side == "dorsal"], f[:, side == "ventral"]
    if d.shape[1] != v.shape[1] or d.shape[1] == 0:
        raise ModwormError(
            f"`{owner}`: `muscle_force` must hold as many dorsal as ventral muscles; got "
            f"{d.shape[1]} and {v.shape[1]}."
        )
    return d, v, dataset_time(owner, ds)


def force_balance(
    muscle_force: ArrayLike | xr.Dataset,
    t_s: ArrayLike | None = None,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    segments: Sequence[int] | None = None,
) -> ForceBalance:
    """Ventral against dorsal muscle force over a window and a stretch of the body.

    Parameters
    ----------
    muscle_force, t_s:
        Forces (time × 48: dorsal 1..24 then ventral 1..24, head first; body force
        units) and frame times (s), or a result Dataset with ``muscle_force``.
    t0_s, t1_s:
        Window (s, ends included); default the whole run.
    segments:
        1-based muscle segments to include (e.g. ``range(1, 7)`` for the neck);
        default all 24.

    Returns
    -------
    ForceBalance
    """
    owner = "force_balance"
    if isinstance(muscle_force, xr.Dataset):
        if t_s is not None:
            raise ModwormError(f"`{owner}`: give either a Dataset or the arrays, not both.")
        d, v, t = split_dorsal_ventral(muscle_force, owner)
    else:
        f = np.asarray(muscle_force, dtype=np.float64)
        if f.ndim != 2 or f.shape[1] % 2:
            raise ModwormError(
                f"`{owner}`: muscle_force must have shape (T, 48) (dorsal 24, ventral 24); got "
                f"{f.shape}."
            )
        if t_s is None:
            raise ModwormError(f"`{owner}` needs the frame times `t_s` (s).")
        half = f.shape[1] // 2
        d, v, t = f[:, :half], f[:, half:], t_s
    t = check_time(owner, t, d.shape[0])
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(v))):
        raise ModwormError(f"`{owner}`: muscle_force has non-finite values.")
    n = d.shape[1]
    if segments is None:
        seg = list(range(1, n + 1))
    else:
        seg = sorted({int(s) for s in segments})
        if not seg or seg[0] < 1 or seg[-1] > n:
            raise ModwormError(
                f"`{owner}.segments` must be 1-based segment numbers in 1..{n}; got {segments!r}."
            )
    cols = np.array(seg) - 1
    m = window(owner, t, t0_s, t1_s)
    dw, vw = d[m][:, cols], v[m][:, cols]
    net = vw - dw
    dt_, vt_ = dw.sum(axis=1), vw.sum(axis=1)
    md, mv = float(dt_.mean()), float(vt_.mean())
    tot = md + mv
    mean_sum = float((dw + vw).mean())
    return ForceBalance(
        segments=tuple(seg),
        time_s=t[m],
        dorsal=dw,
        ventral=vw,
        net=net,
        dorsal_total=dt_,
        ventral_total=vt_,
        mean_dorsal=md,
        mean_ventral=mv,
        mean_net=mv - md,
        balance_index=(mv - md) / tot if tot > 0 else float("nan"),
        mean_abs_net_fraction=float(np.abs(net).mean() / mean_sum) if mean_sum > 0 else np.nan,
        net_by_segment=net.mean(axis=0),
    )
