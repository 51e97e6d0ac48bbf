"""Centre-of-mass path of the crawling body with a few postures drawn along it."""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr
from matplotlib.collections import LineCollection

from modworm._errors import ModwormError
from modworm.plot._common import (
    default_title,
    length_scale,
    new_figure,
    require,
    save_figure,
    start_figure,
    windowed_times,
)

__all__ = ["trajectory", "body_points", "centre_of_mass"]


def centre_of_mass(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean of the body points at each time (unweighted, as the reference does).

    Parameters
    ----------
    x, y:
        Body points (time × point), body units.

    Returns
    -------
    tuple of numpy.ndarray
        ``(x_com, y_com)``, each of length time.
    """
    with warnings.catch_warnings():  # all-NaN rows (a blown-up run) give NaN, quietly
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(x, axis=1), np.nanmean(y, axis=1)


def body_points(ds: xr.Dataset, caller: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre of mass (time × 2) and the drawn body line (``midline_*`` or ``x``/``y``).

    The centre of mass is the mean of the 24 segment points ``x``/``y`` when present,
    else of the midline points. Returns ``(com, line_x, line_y)`` in body units.
    """
    hint = (
        "Pass the Dataset of a closed-loop run (body points x, y: time × segment, "
        "or midline_x, midline_y: time × midline_point)."
    )
    has_seg = "x" in ds.data_vars and "y" in ds.data_vars
    has_mid = "midline_x" in ds.data_vars and "midline_y" in ds.data_vars
    if has_mid:
        lx, ly = require(ds, ("midline_x", "midline_y"), ("time", "midline_point"), caller, hint)
    if has_seg or not has_mid:  # without either, this raises and lists what is there
        sx, sy = require(ds, ("x", "y"), ("time", "segment"), caller, hint)
        cx, cy = centre_of_mass(sx, sy)
        if not has_mid:
            lx, ly = sx, sy
    else:
        cx, cy = centre_of_mass(lx, ly)
    com = np.stack([cx, cy], axis=1)
    if not np.any(np.all(np.isfinite(com), axis=1)):
        raise ModwormError(f"{caller}: the body coordinates are all non-finite (NaN/inf).")
    return com, lx, ly


def trajectory(
    ds: xr.Dataset,
    out_path: str | os.PathLike[str],
    *,
    t_min_s: float | None = None,
    t_max_s: float | None = None,
    units: Literal["body_lengths", "mm"] = "body_lengths",
    n_postures: int = 5,
    title: str | None = None,
    figsize: tuple[float, float] = (7.0, 6.0),
    dpi: float = 150,
) -> Path:
    """Draw the centre-of-mass path, coloured by time, with body postures along it.

    Positions are relative to the centre of mass at the start of the window. The
    start is marked by a circle, the end by a square; ``n_postures`` midlines (head
    dotted) are drawn at evenly spaced times. Both axes use the same scale.

    Parameters
    ----------
    ds:
        Result of a closed-loop run with ``x``, ``y`` (time × segment, body units,
        head first); ``midline_x``, ``midline_y`` (time × midline_point) are drawn as
        postures when present.
    out_path:
        File to write (``.png``, ``.pdf`` or ``.svg``), written atomically.
    t_min_s, t_max_s:
        Time window (s, inclusive); ``None`` for the start/end of the run.
    units:
        ``"body_lengths"`` (one body length = 20.4 body units) or ``"mm"`` (body
        length ``modworm.units.BODY_LENGTH_UM``, 1 mm).
    n_postures:
        Number of body postures drawn (0 for none).
    title:
        Figure title; by default "trajectory" and the run's ``title``/``preset``.
    figsize, dpi:
        Figure size in inches and resolution; a PNG is ``figsize × dpi`` pixels.

    Returns
    -------
    pathlib.Path
        ``out_path``.

    Raises
    ------
    modworm.ModwormError
        If the body coordinates are missing or an option is out of range.
    """
    caller = "modworm.plot.trajectory"
    ds, path, fmt = start_figure(ds, out_path, figsize, dpi, caller)
    label, per_unit = length_scale(units, caller)
    if not (isinstance(n_postures, (int, np.integer)) and n_postures >= 0):
        raise ModwormError(f"{caller}: n_postures must be an integer >= 0; got {n_postures!r}.")
    com, lx, ly = body_points(ds, caller)
    _, it, tw = windowed_times(ds, t_min_s, t_max_s, caller)
    ok = np.all(np.isfinite(com[it]), axis=1)
    if not np.any(ok):
        raise ModwormError(f"{caller}: the body coordinates are non-finite in the whole window.")
    origin = com[it][ok][0]
    c = (com[it] - origin) / per_unit
    px = (lx[it] - origin[0]) / per_unit
    py = (ly[it] - origin[1]) / per_unit

    fig, _ = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    for k, j in enumerate(np.linspace(0, len(it) - 1, n_postures).round().astype(int)):
        alpha = 0.35 + 0.65 * (k + 1) / max(n_postures, 1)
        ax.plot(px[j], py[j], color="0.35", lw=2.5, alpha=alpha, solid_capstyle="round", zorder=1)
        ax.plot(px[j, 0], py[j, 0], "o", color="0.15", ms=3.5, alpha=alpha, zorder=1)
        # time label beyond the head, away from the body
        k_in = max(1, px.shape[1] // 10)
        d = np.array([px[j, 0] - px[j, k_in], py[j, 0] - py[j, k_in]])
        d = d / np.hypot(*d) if np.all(np.isfinite(d)) and np.hypot(*d) > 0 else np.ones(2)
        ax.annotate(
            f"{tw[j]:.1f} s",
            (px[j, 0], py[j, 0]),
            xytext=(9 * d[0], 9 * d[1]),
            textcoords="offset points",
            ha="left" if d[0] > 0.3 else ("right" if d[0] < -0.3 else "center"),
            va="bottom" if d[1] > 0.3 else ("top" if d[1] < -0.3 else "center"),
            fontsize=7,
            color="0.25",
        )
    seg = np.stack([c[:-1], c[1:]], axis=1)
    lc = LineCollection(seg, cmap="viridis", lw=2.0, zorder=2)
    lc.set_array(0.5 * (tw[:-1] + tw[1:]) if tw.size > 1 else tw)
    ax.add_collection(lc)
    first, last = np.flatnonzero(ok)[[0, -1]]
    ax.plot(
        *c[first],
        "o",
        ms=9,
        mfc="white",
        mec="tab:green",
        mew=2.5,
        zorder=3,
        label=f"start ({tw[first]:.1f} s)",
    )
    ax.plot(
        *c[last],
        "s",
        ms=9,
        mfc="white",
        mec="tab:red",
        mew=2.5,
        zorder=3,
        label=f"end ({tw[last]:.1f} s)",
    )
    if tw.size > 1:
        fig.colorbar(lc, ax=ax, pad=0.01).set_label("time (s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.grid(True, color="0.9", lw=0.6, zorder=0)
    ax.set_xlabel(f"x ({label})")
    ax.set_ylabel(f"y ({label})")
    dist = float(np.hypot(*(c[last] - c[first])))
    ax.legend(loc="best", fontsize=8, title=f"net {dist:.2f} {label}", title_fontsize=8)
    ax.set_title(default_title(ds, "centre-of-mass trajectory", title))
    return save_figure(fig, path, fmt, dpi)
