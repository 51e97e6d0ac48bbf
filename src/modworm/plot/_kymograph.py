"""Curvature kymograph: joint angles φ_{k+1} − φ_k along the body (head → tail) over time."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.plot._common import (
    DIVERGING_CMAP,
    default_title,
    new_figure,
    require,
    robust_limit,
    save_figure,
    show_image,
    start_figure,
    windowed_times,
)

__all__ = ["kymograph", "joint_curvature"]


def joint_curvature(phi: np.ndarray) -> np.ndarray:
    """Bending angle at each joint, ``φ_{k+1} − φ_k`` wrapped to (−π, π] (rad).

    Parameters
    ----------
    phi:
        Segment angles (time × segment, rad), head first.

    Returns
    -------
    numpy.ndarray
        time × (segment − 1) joint angles; positive bends towards increasing φ.
    """
    d = np.diff(np.asarray(phi, dtype=float), axis=-1)
    return np.angle(np.exp(1j * d))


def kymograph(
    ds: xr.Dataset,
    out_path: str | os.PathLike[str],
    *,
    t_min_s: float | None = None,
    t_max_s: float | None = None,
    smooth_s: float = 0.05,
    clip_rad: float | None = None,
    transient_s: float = 1.0,
    title: str | None = None,
    figsize: tuple[float, float] = (10.0, 4.0),
    dpi: float = 150,
) -> Path:
    """Draw the body curvature along the body (head at the top) against time.

    The curvature at joint k is the bending angle ``φ_{k+1} − φ_k`` (rad) between
    neighbouring segments (23 joints for 24 segments), shown with a diverging colour
    map centred on 0; travelling waves appear as diagonal stripes (head → tail for
    forward crawling).

    Parameters
    ----------
    ds:
        Result of a closed-loop run with ``phi`` (time × segment, rad, head first).
    out_path:
        File to write (``.png``, ``.pdf`` or ``.svg``), written atomically.
    t_min_s, t_max_s:
        Time window shown (s, inclusive); ``None`` for the start/end of the run.
    smooth_s:
        Standard deviation (s) of a Gaussian smoothing in time applied before
        plotting; 0 shows the raw angles. The undamped rod (δ = 0) carries a
        10–13 Hz elastic jitter that hides the travelling wave; the default 0.05 s
        (the σ = 5 samples of the midline, docs/equations.md §5) removes it.
    clip_rad:
        Colour limit (rad); ``None`` takes the 99th percentile of |curvature| after
        the first ``transient_s`` seconds.
    transient_s:
        Initial transient (s) left out of the automatic colour limit.
    title:
        Figure title; by default "curvature" and the run's ``title``/``preset``.
    figsize, dpi:
        Figure size in inches and resolution; a PNG is ``figsize × dpi`` pixels.

    Returns
    -------
    pathlib.Path
        ``out_path``.

    Raises
    ------
    modworm.ModwormError
        If ``phi`` is missing or an option is out of range.
    """
    caller = "modworm.plot.kymograph"
    ds, path, fmt = start_figure(ds, out_path, figsize, dpi, caller)
    if not (np.isfinite(smooth_s) and smooth_s >= 0):
        raise ModwormError(f"{caller}: smooth_s must be >= 0 (s); got {smooth_s!r}.")
    if clip_rad is not None and not (np.isfinite(clip_rad) and clip_rad > 0):
        raise ModwormError(f"{caller}: clip_rad must be a number > 0 (rad); got {clip_rad!r}.")
    (phi,) = require(
        ds,
        ("phi",),
        ("time", "segment"),
        caller,
        "Pass the Dataset of a closed-loop run (it holds the segment angles phi).",
    )
    if phi.shape[1] < 2:
        raise ModwormError(f"{caller}: need at least 2 segments; got {phi.shape[1]}.")
    t, it, tw = windowed_times(ds, t_min_s, t_max_s, caller)
    kappa = joint_curvature(phi)
    if smooth_s > 0 and t.size > 1:
        from scipy.ndimage import gaussian_filter1d

        sigma = smooth_s / float(np.median(np.diff(t)))
        kappa = gaussian_filter1d(kappa, sigma, axis=0, mode="nearest")
    kw = kappa[it].T  # joints × time, head first
    lim = (
        float(clip_rad)
        if clip_rad is not None
        else robust_limit(kw.T, tw, from_s=t[0] + transient_s)
    )

    fig, _ = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    n_j = kw.shape[0]
    im = show_image(ax, kw, tw, DIVERGING_CMAP, -lim, lim)
    cbar = fig.colorbar(im, ax=ax, extend="both", pad=0.01)
    cbar.set_label(r"curvature $\varphi_{k+1} - \varphi_k$ (rad)")
    ticks = sorted({0, n_j // 4, n_j // 2, (3 * n_j) // 4, n_j - 1})
    ax.set_yticks(ticks, [f"{k + 1}" for k in ticks])
    ax.set_ylabel("joint (head → tail)")
    ax.set_xlabel("time (s)")
    what = "curvature" + (f" (smoothed, σ = {smooth_s:g} s)" if smooth_s > 0 else "")
    ax.set_title(default_title(ds, what, title))
    return save_figure(fig, path, fmt, dpi)
