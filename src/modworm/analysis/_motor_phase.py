"""Phases of a motor-neuron wave along the body: class members, soma positions and the
phase fit of :func:`modworm.analysis.motor_wave` (docs/analysis.md, "Period and
direction"; paper Fig. 3B/F)."""

from __future__ import annotations

import re

import numpy as np

from modworm._errors import ModwormError
from modworm.data import catalogue


def _class_members(names, cls):
    pat = re.compile(rf"^{re.escape(cls)}(\d+)$")
    return [i for i, n in enumerate(names) if pat.match(n)]


def _positions(owner, names, positions_um):
    if positions_um is None:
        cat = catalogue()
        positions_um = dict(zip(cat.names, cat.position_um, strict=True))
    pos = np.array([float(positions_um.get(n, np.nan)) for n in names])
    if np.any(~np.isfinite(pos)):
        missing = [n for n, p in zip(names, pos, strict=True) if not np.isfinite(p)]
        raise ModwormError(
            f"`{owner}`: no soma position for {missing[:5]}; give `positions_um` "
            "(name → µm along the body, head negative)."
        )
    return pos


def _fit_phase(phase, pos_mm, wts, cls_idx, n_cls):
    """Weighted least squares phase = offset[class] + slope · position; (slope, R²)."""
    sw = np.sqrt(wts)
    a = np.zeros((phase.size, n_cls + 1))
    a[np.arange(phase.size), cls_idx] = 1.0
    a[:, -1] = pos_mm
    coef, *_ = np.linalg.lstsq(a * sw[:, None], phase * sw, rcond=None)
    res = phase - a @ coef
    means = np.array([np.average(phase[cls_idx == c], weights=wts[cls_idx == c]) for c in
                      range(n_cls)])  # fmt: skip
    ss_tot = float((wts * (phase - means[cls_idx]) ** 2).sum())
    ss_res = float((wts * res**2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 0.0
    return float(coef[-1]), r2


def _motor_columns(owner, cls, names, positions_um):
    """Columns of the classes' members, their classes and soma positions, head first."""
    cols, cls_of = [], []
    for c in cls:
        members = _class_members(names, c)
        if not members:
            raise ModwormError(
                f"`{owner}`: the run has no neurons of class {c!r} (names like {c}01)."
            )
        cols += members
        cls_of += [c] * len(members)
    pos = _positions(owner, [names[i] for i in cols], positions_um)
    order = np.lexsort((np.array(cols), pos))  # head first; ties by the run's order
    return [cols[i] for i in order], [cls_of[i] for i in order], pos[order]


def _class_phases(c, amp, cls, cls_of, min_amplitude_fraction):
    """Unwrapped phases within each class of the neurons loud enough to fit, and which."""
    phase = np.full(len(cls_of), np.nan)
    used = np.zeros(len(cls_of), dtype=bool)
    cls_arr = np.array(cls_of)
    for k in cls:
        members = np.flatnonzero(cls_arr == k)
        big = members[amp[members] >= min_amplitude_fraction * amp[members].max()]
        if big.size and amp[big].max() > 0:
            phase[big] = np.unwrap(np.angle(c[big]))
            used[big] = True
    return phase, used
