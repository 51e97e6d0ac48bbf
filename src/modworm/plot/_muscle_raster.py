"""Muscle-force raster: dorsal and ventral body-wall muscles (head → tail) over time."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.plot._common import (
    SEQUENTIAL_CMAP,
    default_title,
    new_figure,
    require,
    save_figure,
    show_image,
    start_figure,
    windowed_times,
)

__all__ = ["muscle_raster"]


def muscle_raster(
    ds: xr.Dataset,
    out_path: str | os.PathLike[str],
    *,
    t_min_s: float | None = None,
    t_max_s: float | None = None,
    force_max: float | None = None,
    title: str | None = None,
    figsize: tuple[float, float] = (10.0, 5.0),
    dpi: float = 150,
) -> Path:
    """Draw the dorsal and ventral muscle forces (24 each, head at the top) against time.

    Two panels share the time axis and one colour scale starting at 0: dorsal muscles
    on top, ventral below. Alternating dorsal/ventral activity travelling along the
    body is the motor pattern that bends the rod.

    Parameters
    ----------
    ds:
        Result of a closed-loop run with ``muscle_force`` (time × muscle). Dorsal and
        ventral muscles are told apart by the ``side`` coordinate along ``muscle``
        (``"dorsal"``/``"ventral"``); without it, by labels starting with ``D``/``V``;
        without labels, the first half is dorsal and the second ventral.
    out_path:
        File to write (``.png``, ``.pdf`` or ``.svg``), written atomically.
    t_min_s, t_max_s:
        Time window shown (s, inclusive); ``None`` for the start/end of the run.
    force_max:
        Top of the colour scale (units of ``muscle_force``); ``None`` uses the largest
        force in the window.
    title:
        Figure title; by default "muscle force" and the run's ``title``/``preset``.
    figsize, dpi:
        Figure size in inches and resolution; a PNG is ``figsize × dpi`` pixels.

    Returns
    -------
    pathlib.Path
        ``out_path``.

    Raises
    ------
    modworm.ModwormError
        If ``muscle_force`` is missing or dorsal/ventral cannot be told apart.
    """
    caller = "modworm.plot.muscle_raster"
    ds, path, fmt = start_figure(ds, out_path, figsize, dpi, caller)
    if force_max is not None and not (np.isfinite(force_max) and force_max > 0):
        raise ModwormError(f"{caller}: force_max must be a number > 0; got {force_max!r}.")
    (force,) = require(
        ds,
        ("muscle_force",),
        ("time", "muscle"),
        caller,
        "Pass the Dataset of a closed-loop run (it holds the muscle forces).",
    )
    _, it, tw = windowed_times(ds, t_min_s, t_max_s, caller)
    dorsal, ventral = _sides(ds, force.shape[1], caller)
    fw = force[it]
    if force_max is None:
        finite = fw[np.isfinite(fw)]
        vmax = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    else:
        vmax = float(force_max)
    unit = ds["muscle_force"].attrs.get("units", "")

    fig, _ = new_figure(figsize, dpi)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, cols, side in ((axes[0], dorsal, "dorsal"), (axes[1], ventral, "ventral")):
        data = fw[:, cols].T
        im = show_image(ax, data, tw, SEQUENTIAL_CMAP, 0.0, vmax)
        n = len(cols)
        ticks = sorted({0, n // 2, n - 1})
        ax.set_yticks(ticks, [f"{k + 1}" for k in ticks])
        ax.set_ylabel(f"{side}\n(head → tail)")
    axes[1].set_xlabel("time (s)")
    cbar = fig.colorbar(im, ax=list(axes), pad=0.01)
    cbar.set_label(f"muscle force ({unit})" if unit else "muscle force")
    fig.suptitle(default_title(ds, "muscle force", title))
    return save_figure(fig, path, fmt, dpi)


def _sides(ds: xr.Dataset, n: int, caller: str) -> tuple[list[int], list[int]]:
    """Column indices of the dorsal and ventral muscles, each ordered head → tail."""
    if "side" in ds.coords and ds["side"].dims == ("muscle",):
        side = [str(s).lower() for s in ds["side"].values]
    elif "muscle" in ds.coords:
        side = [
            {"D": "dorsal", "V": "ventral"}.get(str(m)[:1].upper(), "?")
            for m in ds["muscle"].values
        ]
    elif n % 2 == 0:
        side = ["dorsal"] * (n // 2) + ["ventral"] * (n // 2)
    else:
        side = ["?"] * n
    dorsal = [i for i, s in enumerate(side) if s == "dorsal"]
    ventral = [i for i, s in enumerate(side) if s == "ventral"]
    if not dorsal or not ventral or len(dorsal) + len(ventral) != n:
        raise ModwormError(
            f"{caller}: cannot tell dorsal from ventral muscles; give 'muscle_force' a "
            "'side' coordinate along 'muscle' with values 'dorsal'/'ventral' (or muscle "
            "labels starting with D/V, e.g. D01..D24, V01..V24)."
        )
    return dorsal, ventral
