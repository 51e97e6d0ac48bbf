"""Shared helpers of the plotting functions: input checks, figures, atomic saving.

Everything here uses the object-oriented Matplotlib API with the Agg canvas
(``matplotlib.figure.Figure`` + ``FigureCanvasAgg``); pyplot's global state is never
touched, so plotting works headless and in threads, and importing has no side effects.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from modworm._errors import ModwormError
from modworm.io import atomic_path
from modworm.units import BODY_LENGTH_UM, BODY_LENGTH_UNITS

__all__: list[str] = []  # private module

#: Output formats of the still pictures, chosen by the file suffix.
FIGURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}

#: Colour maps: signed quantities (ΔV, curvature) and non-negative ones (forces).
DIVERGING_CMAP = "RdBu_r"
SEQUENTIAL_CMAP = "magma"

#: Length scales of the supported ``units`` options, in body units per unit.
LENGTH_UNITS = {
    "body_lengths": ("body lengths", BODY_LENGTH_UNITS),
    "mm": ("mm", BODY_LENGTH_UNITS / (BODY_LENGTH_UM / 1000.0)),
}


def check_dataset(ds: object, caller: str) -> xr.Dataset:
    """Refuse anything that is not an ``xarray.Dataset``."""
    if not isinstance(ds, xr.Dataset):
        raise ModwormError(
            f"{caller} needs the xarray.Dataset of a modworm run; got {type(ds).__name__}. "
            "Load a saved result with xarray.open_dataset(path)."
        )
    return ds


def require(
    ds: xr.Dataset, names: Sequence[str], dims: Sequence[str], caller: str, hint: str
) -> list[np.ndarray]:
    """Return the named variables as float arrays ordered ``dims``, or explain what is missing.

    Parameters
    ----------
    ds:
        The result Dataset.
    names:
        Variables that must all be present.
    dims:
        The dimensions each variable must have (any order); the arrays come back in
        this order.
    caller:
        Name of the public function, for the message.
    hint:
        Which kind of run provides these variables, for the message.
    """
    missing = [n for n in names if n not in ds.data_vars]
    if missing:
        raise ModwormError(
            f"{caller} needs the variable(s) {list(names)} ({' × '.join(dims)}) in the result "
            f"Dataset; {missing} {'is' if len(missing) == 1 else 'are'} missing (it has "
            f"{sorted(map(str, ds.data_vars))}). {hint}"
        )
    out = []
    for n in names:
        da = ds[n]
        if set(da.dims) != set(dims):
            raise ModwormError(
                f"{caller}: variable {n!r} must have the dimensions {tuple(dims)}; "
                f"got {da.dims}. {hint}"
            )
        out.append(np.asarray(da.transpose(*dims).values, dtype=float))
    return out


def times_s(ds: xr.Dataset, caller: str) -> np.ndarray:
    """The ``time`` coordinate in seconds, checked to be finite and increasing."""
    if "time" not in ds.coords:
        raise ModwormError(
            f"{caller} needs a 'time' coordinate (s) on the result Dataset; "
            f"it has the coordinates {sorted(map(str, ds.coords))}."
        )
    t = np.asarray(ds["time"].values, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ModwormError(f"{caller}: 'time' must be a non-empty 1-D coordinate; got {t.shape}.")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ModwormError(
            f"{caller}: 'time' must be finite and strictly increasing (s); "
            f"got values from {t[0]!r} to {t[-1]!r} that are not."
        )
    return t


def time_window(
    t: np.ndarray, t_min_s: float | None, t_max_s: float | None, caller: str
) -> np.ndarray:
    """Indices of the samples with ``t_min_s <= t <= t_max_s`` (``None``: no bound)."""
    lo = -math.inf if t_min_s is None else float(t_min_s)
    hi = math.inf if t_max_s is None else float(t_max_s)
    if math.isnan(lo) or math.isnan(hi) or lo >= hi:
        raise ModwormError(
            f"{caller}: the time window must satisfy t_min_s < t_max_s; "
            f"got t_min_s={t_min_s!r}, t_max_s={t_max_s!r}."
        )
    idx = np.flatnonzero((t >= lo) & (t <= hi))
    if idx.size == 0:
        raise ModwormError(
            f"{caller}: no samples between t_min_s={t_min_s!r} and t_max_s={t_max_s!r}; "
            f"the run covers {t[0]:.3g}–{t[-1]:.3g} s."
        )
    return idx


def pixel_extent(t: np.ndarray, n_rows: int) -> tuple[float, float, float, float]:
    """``imshow`` extent that centres sample i on t[i] and row r on y = r (top row 0)."""
    half = 0.5 * float(np.median(np.diff(t))) if t.size > 1 else 0.005
    return (float(t[0]) - half, float(t[-1]) + half, n_rows - 0.5, -0.5)


def robust_limit(
    values: np.ndarray,
    t: np.ndarray,
    *,
    from_s: float,
    percentile: float = 99.0,
    symmetric: bool = True,
) -> float:
    """Colour limit from the ``percentile`` of |values| (or values) over ``t >= from_s``.

    ``values`` is time × anything. Samples before ``from_s`` (the initial transient) are
    left out unless nothing would remain. Falls back to 1.0 when the data are all zero
    or non-finite.
    """
    keep = t >= from_s
    v = values[keep] if np.any(keep) else values
    v = np.abs(v) if symmetric else v
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 1.0
    lim = float(np.percentile(v, percentile))
    if not np.isfinite(lim) or lim <= 0:
        lim = float(np.max(np.abs(v)))
    return lim if np.isfinite(lim) and lim > 0 else 1.0


def check_figure_args(figsize: tuple[float, float], dpi: float, caller: str) -> None:
    """Validate a ``figsize`` (inches) and ``dpi`` pair."""
    ok = (
        isinstance(figsize, (tuple, list))
        and len(figsize) == 2
        and all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in figsize)
    )
    if not ok:
        raise ModwormError(
            f"{caller}: figsize must be (width, height) in inches, both > 0; got {figsize!r}."
        )
    if not (isinstance(dpi, (int, float)) and math.isfinite(dpi) and dpi > 0):
        raise ModwormError(f"{caller}: dpi must be a number > 0; got {dpi!r}.")


def figure_path(out_path: str | os.PathLike[str], caller: str) -> tuple[Path, str]:
    """The output path and its Matplotlib format, chosen by the suffix."""
    path = Path(out_path)
    fmt = FIGURE_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ModwormError(
            f"{caller} writes {', '.join(FIGURE_FORMATS)} files (chosen by the suffix); "
            f"got {str(path)!r}. Use e.g. {str(path.with_suffix('.png'))!r}."
        )
    return path, fmt


def new_figure(figsize: tuple[float, float], dpi: float, *, layout: str | None = "constrained"):
    """A figure with its own Agg canvas (no pyplot), and that canvas."""
    fig = Figure(figsize=tuple(float(v) for v in figsize), dpi=dpi, layout=layout)
    canvas = FigureCanvasAgg(fig)
    return fig, canvas


def save_figure(fig: Figure, path: Path, fmt: str, dpi: float) -> Path:
    """Write ``fig`` atomically: a crash leaves no (truncated) file under ``path``."""
    with atomic_path(path) as tmp:
        # the temporary file has a .part suffix: pass the format explicitly
        fig.savefig(tmp, format=fmt, dpi=dpi)
    return path


def run_name(ds: xr.Dataset) -> str:
    """The run's ``title`` attribute, else its ``preset``, else ``""``."""
    return str(ds.attrs.get("title") or ds.attrs.get("preset") or "")


def default_title(ds: xr.Dataset, what: str, title: str | None) -> str:
    """``title`` if given, else ``what`` followed by the run's ``title``/``preset`` attribute."""
    if title is not None:
        return str(title)
    run = run_name(ds)
    return f"{what} — {run}" if run else what


def length_scale(units: str, caller: str) -> tuple[str, float]:
    """Axis label and body units per displayed unit for ``units``."""
    if units not in LENGTH_UNITS:
        raise ModwormError(f"{caller}: units must be one of {sorted(LENGTH_UNITS)}; got {units!r}.")
    return LENGTH_UNITS[units]


def start_figure(
    ds: object,
    out_path: str | os.PathLike[str],
    figsize: tuple[float, float],
    dpi: float,
    caller: str,
) -> tuple[xr.Dataset, Path, str]:
    """The checks every still-picture function starts with: Dataset, output path, size.

    Returns the checked Dataset, the output path and its Matplotlib format.
    """
    ds = check_dataset(ds, caller)
    path, fmt = figure_path(out_path, caller)
    check_figure_args(figsize, dpi, caller)
    return ds, path, fmt


def windowed_times(
    ds: xr.Dataset, t_min_s: float | None, t_max_s: float | None, caller: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, it, tw)``: the checked times (s), the window's indices and its times."""
    t = times_s(ds, caller)
    it = time_window(t, t_min_s, t_max_s, caller)
    return t, it, t[it]


def show_image(ax, data: np.ndarray, tw: np.ndarray, cmap: str, vmin: float, vmax: float):
    """``imshow`` of a rows × time array (NaN masked), sample i centred on ``tw[i]``."""
    return ax.imshow(
        np.ma.masked_invalid(data),
        aspect="auto",
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        extent=pixel_extent(tw, data.shape[0]),
        interpolation="nearest",
    )
