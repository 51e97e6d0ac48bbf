"""Velocity bars of a survey, normalised to the control (Fig. 5A style).

The one picture of :mod:`modworm.surveys` (the survey table it draws is
:func:`~modworm.surveys.results.summarize`'s); drawn with the helpers of
:mod:`modworm.plot`, loaded when a figure is drawn (Matplotlib is heavy to import).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError
from modworm.surveys.results import summarize

__all__ = ["velocity_bars"]

_COLOURS = {"control": "black", "targeted": "tab:green", "random-pair": "0.55",
            "noise": "tab:blue", "grid": "tab:purple", "line-search": "tab:orange"}  # fmt: skip


def velocity_bars(
    summary,
    out_path: str | os.PathLike[str],
    *,
    title: str | None = None,
    figsize: tuple[float, float] | None = None,
    dpi: float = 150,
) -> Path:
    """Draw one bar per variant of a survey: its velocity normalised to the control.

    Up is forward, down backward (the paper's Fig. 5A). The control is black, targeted
    ablations green; each group (random pairs, noise trials) is one bar at its mean
    with ± sd and its variants as dots.

    Parameters
    ----------
    summary:
        The ``pandas.DataFrame`` of :func:`modworm.surveys.results.summarize`, or a
        store folder.
    out_path:
        ``.png``, ``.pdf`` or ``.svg``, written atomically.
    title, figsize, dpi:
        As for the other pictures (default width grows with the number of bars).

    Returns
    -------
    pathlib.Path
        ``out_path``.
    """
    # Matplotlib (through modworm.plot) only when a figure is drawn: heavy to import
    from modworm.plot._common import check_figure_args, figure_path, new_figure, save_figure

    caller = "modworm.surveys.velocity_bars"
    if isinstance(summary, (str, os.PathLike)):
        summary = summarize(summary)
    if not hasattr(summary, "columns") or "normalised_velocity" not in summary.columns:
        raise ModwormError(
            f"{caller} needs the table of modworm.surveys.results.summarize (or a store "
            f"folder); got {type(summary).__name__}."
        )
    path, fmt = figure_path(out_path, caller)
    df = summary[summary["status"] == "ok"]
    bars = []  # (label, value, sd, colour, dots)
    done_groups = set()
    for r in df.itertuples(index=False):
        if r.group:
            if r.group in done_groups:
                continue
            done_groups.add(r.group)
            vals = df.loc[df["group"] == r.group, "normalised_velocity"].to_numpy(float)
            sd = float(np.std(vals, ddof=1)) if vals.size > 1 else 0.0
            bars.append((f"{r.group} (n={vals.size})", float(np.mean(vals)), sd,
                         _COLOURS.get(r.kind, "0.4"), vals))  # fmt: skip
        else:
            bars.append((r.variant, float(r.normalised_velocity), 0.0,
                         _COLOURS.get(r.kind, "0.4"), None))  # fmt: skip
    if not bars:
        raise ModwormError(f"{caller}: the survey has no finished run with status ok to draw.")
    if figsize is None:
        figsize = (max(4.0, 0.55 * len(bars) + 1.5), 4.0)
    check_figure_args(figsize, dpi, caller)
    fig, _ = new_figure(figsize, dpi)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(bars))
    for i, (_, val, sd, colour, dots) in enumerate(bars):
        if not math.isfinite(val):
            continue
        ax.bar(i, val, color=colour, width=0.7, yerr=sd if sd else None, capsize=3)
        if dots is not None:
            jitter = np.linspace(-0.2, 0.2, dots.size) if dots.size > 1 else np.zeros(1)
            ax.plot(i + jitter, dots, "o", ms=2.5, color="k", alpha=0.6)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(x, [b[0] for b in bars], rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("velocity / |control velocity|  (up: forward)")
    ax.set_title(title if title is not None else "velocity normalised to the control")
    return save_figure(fig, path, fmt, dpi)
