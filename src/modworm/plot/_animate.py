"""Animation of the crawling body: MP4 (H.264) or GIF.

Speed comes from one figure whose artists are created once: each frame only updates
their data (``set_data``, ``set_text``, limits), restores a pre-rendered background of
the static parts and draws the changing artists into the Agg buffer
(``buffer_rgba``), which is streamed to the encoder. Memory stays bounded for MP4
(frames are piped to ffmpeg one by one).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.io import atomic_path
from modworm.plot._common import (
    check_dataset,
    new_figure,
    run_name,
    times_s,
)
from modworm.plot._trajectory import body_points
from modworm.plot._video_writers import _ffmpeg_available, _write_gif, _write_mp4
from modworm.units import BODY_LENGTH_UNITS

__all__ = ["animate", "frame_count"]

logger = logging.getLogger(__name__)

#: Body diameter in body units (twice the segment radius a = 0.325, docs/equations.md §5).
BODY_DIAMETER_UNITS = 0.65
#: Currents below this magnitude (pA) count as "stimulus off" in the caption.
_STIM_OFF_PA = 0.5

ProgressCallback = Callable[[int, int], object]


def frame_count(duration_s: float, fps: float, speed: float) -> int:
    """Number of frames of an animation: ``floor(duration_s · fps / speed + 0.5) + 1``.

    Frame j shows simulated time ``t0 + j · speed / fps``, so the first frame is the
    first sample and the last is within half a frame interval of the last sample.

    Parameters
    ----------
    duration_s:
        Simulated duration ``t[-1] − t[0]`` (s).
    fps:
        Frames per second of the video.
    speed:
        Simulated seconds per second of video.
    """
    return int(math.floor(duration_s * fps / speed + 0.5)) + 1


def animate(
    ds: xr.Dataset,
    out_path: str | os.PathLike[str],
    *,
    fps: float = 25.0,
    speed: float = 1.0,
    dpi: float = 100,
    size_px: tuple[int, int] = (720, 540),
    follow: bool = True,
    view_body_lengths: float = 1.6,
    title: str | None = None,
    progress: ProgressCallback | None = None,
) -> Path:
    """Render the crawling body as a video.

    Each frame draws the body midline as a thick line (the model's body diameter)
    with the head marked, the centre-of-mass trail so far, the time stamp
    (``t = 3.40 s``) and, when the run was stimulated, the stimulated neurons and
    their present current, plus a strip chart of the stimulus currents with a moving
    cursor. Lengths are in body lengths relative to the starting centre of mass.

    Parameters
    ----------
    ds:
        Result of a closed-loop run: ``midline_x``, ``midline_y`` (time ×
        midline_point) or, if absent, ``x``, ``y`` (time × segment), body units,
        head first. Optional ``stimulus`` (time × stimulated_neuron, pA); without it
        the non-zero columns of ``I_ext`` (time × neuron, pA) are shown.
    out_path:
        ``.mp4`` (H.264, yuv420p, through the ffmpeg binary shipped with
        imageio-ffmpeg) or ``.gif``. When ffmpeg is unavailable an ``.mp4`` request
        writes a GIF next to it (same name, suffix ``.gif``) and logs a warning;
        the returned path tells which file was written. Written atomically.
    fps:
        Frames per second of the video (> 0). A GIF stores frame durations in
        10 ms steps, so rates that do not divide 100 play slightly off.
    speed:
        Simulated seconds per second of video (> 0); 2.0 plays twice as fast.
    dpi:
        Resolution used to lay out text and lines (larger: bigger text in the same
        frame).
    size_px:
        Frame (width, height) in pixels; both even (needed by H.264). Every frame
        has exactly this size.
    follow:
        ``True``: the view, ``view_body_lengths`` wide, follows the centre of mass.
        ``False``: a fixed view covering the whole path.
    view_body_lengths:
        Width of the following view (body lengths).
    title:
        Title above the animation; by default the run's ``title``/``preset``.
    progress:
        Called as ``progress(done, total)`` after each frame is written.

    Returns
    -------
    pathlib.Path
        The file written: ``out_path``, or its ``.gif`` sibling after a fallback.

    Raises
    ------
    modworm.ModwormError
        If the body coordinates are missing, the suffix is not ``.mp4``/``.gif``, or
        an option is out of range.

    Notes
    -----
    Number of frames: ``floor((t[-1] − t[0]) · fps / speed + 0.5) + 1`` (see
    :func:`frame_count`); frame j shows time ``t0 + j · speed / fps`` (the last is
    clipped to ``t[-1]``), the body linearly interpolated between samples. A GIF
    merges consecutive frames that are pixel-identical (Pillow's encoder), which
    can only happen when nothing moves and the time stamp does not change.
    """
    caller = "modworm.plot.animate"
    ds = check_dataset(ds, caller)
    path = Path(out_path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ModwormError(
            f"{caller} writes .mp4 or .gif files (chosen by the suffix); got {str(path)!r}."
        )
    _check_options(fps, speed, dpi, size_px, view_body_lengths, caller)

    com, lx, ly = body_points(ds, caller)
    t = times_s(ds, caller)
    n_frames = frame_count(float(t[-1] - t[0]), fps, speed)
    tf = np.minimum(t[0] + np.arange(n_frames) * (speed / fps), t[-1])

    fmt = "gif" if suffix == ".gif" else "mp4"
    if fmt == "mp4" and not _ffmpeg_available():
        path = path.with_suffix(".gif")
        fmt = "gif"
        logger.warning(
            "%s: ffmpeg is not available (imageio-ffmpeg found no binary); writing a GIF "
            "instead: %s",
            caller,
            path,
        )

    scene = _Scene(
        ds,
        t,
        tf,
        com,
        lx,
        ly,
        size_px=size_px,
        dpi=dpi,
        follow=follow,
        view_bl=view_body_lengths,
        title=run_name(ds) if title is None else str(title),
    )
    frames = scene.frames(progress)
    with atomic_path(path) as tmp:
        if fmt == "mp4":
            _write_mp4(tmp, frames, fps, size_px)
        else:
            _write_gif(tmp, frames, fps)
    return path


def _check_options(fps, speed, dpi, size_px, view_bl, caller: str) -> None:
    for name, v in (("fps", fps), ("speed", speed), ("dpi", dpi), ("view_body_lengths", view_bl)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ModwormError(f"{caller}: {name} must be a number > 0; got {v!r}.")
    ok = (
        isinstance(size_px, (tuple, list))
        and len(size_px) == 2
        and all(isinstance(v, (int, np.integer)) and v >= 16 and v % 2 == 0 for v in size_px)
    )
    if not ok:
        raise ModwormError(
            f"{caller}: size_px must be (width, height) in pixels, even integers >= 16 "
            f"(H.264 needs even sizes); got {size_px!r}."
        )


class _Scene:
    """One figure with all its artists, created once; ``frames()`` updates and renders.

    Rendering blits: the static parts (title, stimulus strip chart, and with a fixed
    view the whole body axes) are drawn once into a background that each frame
    restores before drawing only what changes. With ``follow`` the body axes move
    and are redrawn every frame (their ticks and grid move with the view).
    """

    def __init__(self, ds, t, tf, com, lx, ly, *, size_px, dpi, follow, view_bl, title):
        from matplotlib.ticker import MaxNLocator, MultipleLocator

        self.t = t
        self.tf = tf
        self.follow = follow
        self.size_px = (int(size_px[0]), int(size_px[1]))
        scale = BODY_LENGTH_UNITS
        com = com / scale
        origin = com[np.flatnonzero(np.all(np.isfinite(com), axis=1))[0]]
        self.com = com - origin
        self.lx = lx / scale - origin[0]
        self.ly = ly / scale - origin[1]
        # frame sampling: linear interpolation between the two neighbouring samples
        if t.size > 1:
            i1 = np.clip(np.searchsorted(t, tf, side="left"), 1, t.size - 1)
            i0 = i1 - 1
            self.w = np.clip((tf - t[i0]) / (t[i1] - t[i0]), 0.0, 1.0)
        else:
            i0 = i1 = np.zeros(tf.size, dtype=int)
            self.w = np.zeros(tf.size)
        self.i0, self.i1 = i0, i1
        self.n_grid_before = np.searchsorted(t, tf, side="right")
        self.stim = _stimulus(ds)

        w_px, h_px = self.size_px
        fig, canvas = new_figure((w_px / dpi, h_px / dpi), dpi, layout=None)
        self.fig, self.canvas = fig, canvas
        fig.set_facecolor("white")
        has_stim = self.stim is not None
        bottom = 0.36 if has_stim else 0.10
        top = 0.90
        ax = fig.add_axes((0.11, bottom, 0.85, top - bottom))
        self.ax = ax
        box_w = 0.85 * w_px
        box_h = (top - bottom) * h_px
        self.aspect = box_h / box_w  # data height per data width for an equal scale
        if follow:
            self.half_w = 0.5 * view_bl
        else:
            self._fixed_limits()
        self.half_h = self.half_w * self.aspect
        px_per_bl = box_w / (2 * self.half_w)
        lw_pt = max(2.0, BODY_DIAMETER_UNITS / scale * px_per_bl * 72.0 / dpi)

        ax.grid(True, color="0.85", lw=0.6)
        ax.set_axisbelow(True)
        if follow:
            # the view moves: a grid fixed to the ground shows the motion; tick labels
            # would change every frame (and cost most of the drawing time), so the grid
            # spacing and a scale bar say the size instead
            step = _nice_step(self.half_w / 3)
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_major_locator(MultipleLocator(step))
            ax.tick_params(labelbottom=False, labelleft=False, length=0)
            ax.text(
                0.99,
                -0.015,
                f"grid {step:g} body lengths, view follows the centre of mass",
                transform=ax.transAxes,
                ha="right",
                va="top",
                fontsize=8,
                color="0.3",
            )
            self._scale_bar(step)
        else:
            ax.set_xlabel("x (body lengths)", labelpad=2)
            ax.set_ylabel("y (body lengths)")
            ax.xaxis.set_major_locator(MaxNLocator(6, steps=[1, 2, 2.5, 5, 10]))
            ax.yaxis.set_major_locator(MaxNLocator(6, steps=[1, 2, 2.5, 5, 10]))
        (self.trail,) = ax.plot([], [], color="tab:blue", lw=1.2, alpha=0.7)
        (self.body,) = ax.plot(
            [], [], color="#b07c4f", lw=lw_pt, solid_capstyle="round", solid_joinstyle="round"
        )
        (self.head,) = ax.plot([], [], "o", color="#5a3a1e", ms=max(3.0, 0.9 * lw_pt))
        (self.com_dot,) = ax.plot([], [], "+", color="tab:blue", ms=8, mew=1.5)
        box = dict(fc="white", ec="0.7", alpha=0.85, pad=3)
        self.clock = ax.text(
            0.02,
            0.96,
            "",
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=12,
            family="monospace",
            bbox=box,
        )
        self.dynamic = [self.trail, self.body, self.head, self.com_dot, self.clock]
        if title:
            fig.text(0.5, 0.985, title, ha="center", va="top", fontsize=11)
        # figure-level key: part of the static background
        fig.legend(
            handles=[self.trail, self.com_dot],
            labels=["centre-of-mass path", "centre of mass"],
            loc="upper right",
            bbox_to_anchor=(0.96, 0.955),
            ncol=2,
            fontsize=8,
            frameon=False,
            borderaxespad=0.0,
        )
        self.stim_text = None
        self.cursor = None
        self.stim_ax = None
        if has_stim:
            self._stim_panel(bottom)
            self.dynamic.append(self.stim_text)

    def _scale_bar(self, length_bl: float) -> None:
        """A bar of ``length_bl`` body lengths in the lower left, in axes coordinates."""
        frac = length_bl / (2 * self.half_w)
        self.ax.plot(
            [0.03, 0.03 + frac],
            [0.05, 0.05],
            transform=self.ax.transAxes,
            color="black",
            lw=2.5,
            solid_capstyle="butt",
        )
        self.ax.text(
            0.03 + frac / 2,
            0.065,
            f"{length_bl:g} body length" + ("" if length_bl == 1 else "s"),
            transform=self.ax.transAxes,
            ha="center",
            va="bottom",
            fontsize=8,
        )

    def _fixed_limits(self) -> None:
        xs = np.concatenate([self.lx.ravel(), self.com[:, 0]])
        ys = np.concatenate([self.ly.ravel(), self.com[:, 1]])
        xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
        cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
        half_w = 0.5 * (xs.max() - xs.min()) * 1.08 + 0.05
        half_h = 0.5 * (ys.max() - ys.min()) * 1.08 + 0.05
        self.half_w = max(half_w, half_h / self.aspect)
        self.ax.set_xlim(cx - self.half_w, cx + self.half_w)
        self.ax.set_ylim(cy - self.half_w * self.aspect, cy + self.half_w * self.aspect)

    def _stim_panel(self, bottom: float) -> None:
        names, current = self.stim
        ax = self.fig.add_axes((0.11, 0.08, 0.85, bottom - 0.17))
        self.stim_ax = ax
        # one trace per distinct current time course, labelled with its neurons
        traces: dict[bytes, list[int]] = {}
        for j in range(current.shape[1]):
            traces.setdefault(np.round(current[:, j], 3).tobytes(), []).append(j)
        for cols in traces.values():
            label = ", ".join(names[c] for c in cols[:4]) + (" …" if len(cols) > 4 else "")
            ax.plot(self.t, current[:, cols[0]], lw=1.2, label=label)
        self.cursor = ax.axvline(self.t[0], color="crimson", lw=1.2)
        if self.t.size > 1:
            ax.set_xlim(self.t[0], self.t[-1])
        ax.set_ylabel("stimulus\n(pA)", fontsize=8)
        ax.set_xlabel("time (s)", fontsize=8, labelpad=1)
        ax.tick_params(labelsize=7)
        if len(traces) <= 4:
            ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
        self.stim_text = self.ax.text(
            0.98,
            0.96,
            "",
            transform=self.ax.transAxes,
            ha="right",
            va="top",
            fontsize=9,
            bbox=dict(fc="white", ec="0.7", alpha=0.85, pad=3),
        )
        self.stim_at = _interp_rows(current, self.i0, self.i1, self.w)

    def _stim_caption(self, j: int) -> str:
        names, _ = self.stim
        now = self.stim_at[j]
        on = np.abs(now) >= _STIM_OFF_PA
        if not np.any(on):
            return "stimulus off"
        by_value: dict[float, list[str]] = {}
        for k in np.flatnonzero(on):
            by_value.setdefault(float(np.round(now[k])), []).append(names[k])
        parts = []
        for value, ns in by_value.items():
            who = ", ".join(ns[:3]) + (f" +{len(ns) - 3}" if len(ns) > 3 else "")
            parts.append(f"{who}: {value:.0f} pA")
        return "stimulus  " + "\n".join(parts)

    def _background(self):
        """Draw the static parts once and keep them; returns (renderer, background)."""
        moving = [self.ax] if self.follow else self.dynamic
        moving = moving + ([self.cursor] if self.cursor is not None else [])
        for a in moving:
            a.set_visible(False)
        self.canvas.draw()
        background = self.canvas.copy_from_bbox(self.fig.bbox)
        for a in moving:
            a.set_visible(True)
        return self.canvas.get_renderer(), background

    def frames(self, progress: ProgressCallback | None) -> Iterator[np.ndarray]:
        """Yield the RGB frames (height × width × 3, uint8), one per frame time."""
        n = self.tf.size
        w_px, h_px = self.size_px
        bx = _interp_rows(self.lx, self.i0, self.i1, self.w)
        by = _interp_rows(self.ly, self.i0, self.i1, self.w)
        cf = _interp_rows(self.com, self.i0, self.i1, self.w)
        digits = 2 if n < 2 or np.min(np.diff(self.tf)) >= 0.01 else 3
        renderer, background = self._background()
        for j in range(n):
            self.body.set_data(bx[j], by[j])
            self.head.set_data(bx[j, :1], by[j, :1])
            k = self.n_grid_before[j]
            self.trail.set_data(
                np.append(self.com[:k, 0], cf[j, 0]), np.append(self.com[:k, 1], cf[j, 1])
            )
            self.com_dot.set_data(cf[j, :1], cf[j, 1:])
            self.clock.set_text(f"t = {self.tf[j]:.{digits}f} s")
            if self.stim_text is not None:
                self.stim_text.set_text(self._stim_caption(j))
                self.cursor.set_xdata([self.tf[j], self.tf[j]])
            self.canvas.restore_region(background)
            if self.follow:
                if np.all(np.isfinite(cf[j])):
                    self.ax.set_xlim(cf[j, 0] - self.half_w, cf[j, 0] + self.half_w)
                    self.ax.set_ylim(cf[j, 1] - self.half_h, cf[j, 1] + self.half_h)
                self.ax.draw(renderer)
            else:
                for a in self.dynamic:
                    self.ax.draw_artist(a)
            if self.cursor is not None:
                self.stim_ax.draw_artist(self.cursor)
            rgba = np.asarray(self.canvas.buffer_rgba())
            yield _fit(rgba[:, :, :3], h_px, w_px)
            if progress is not None:
                progress(j + 1, n)


def _nice_step(x: float) -> float:
    """The largest of 1, 2, 2.5, 5 × 10^k not above ``x`` (x > 0)."""
    exp = math.floor(math.log10(x))
    for m in (5.0, 2.5, 2.0, 1.0):
        if m * 10.0**exp <= x:
            return m * 10.0**exp
    return 10.0**exp


def _interp_rows(a: np.ndarray, i0: np.ndarray, i1: np.ndarray, w: np.ndarray) -> np.ndarray:
    return a[i0] * (1 - w)[:, None] + a[i1] * w[:, None]


def _fit(rgb: np.ndarray, h: int, w: int) -> np.ndarray:
    """A contiguous copy of ``rgb`` cropped or padded (white) to exactly h × w."""
    if rgb.shape[0] == h and rgb.shape[1] == w:
        return np.ascontiguousarray(rgb)
    out = np.full((h, w, 3), 255, dtype=np.uint8)
    hh, ww = min(h, rgb.shape[0]), min(w, rgb.shape[1])
    out[:hh, :ww] = rgb[:hh, :ww]
    return out


def _stimulus(ds: xr.Dataset) -> tuple[list[str], np.ndarray] | None:
    """(names, time × neuron currents in pA) of the stimulus, or ``None`` if unstimulated."""
    if "stimulus" in ds.data_vars:
        da = ds["stimulus"]
        other = [d for d in da.dims if d != "time"]
        if "time" not in da.dims or len(other) != 1:
            return None
        da = da.transpose("time", other[0])
        names = (
            [str(n) for n in da[other[0]].values]
            if other[0] in da.coords
            else [f"#{i}" for i in range(da.shape[1])]
        )
        current = np.asarray(da.values, dtype=float)
    elif "I_ext" in ds.data_vars and set(ds["I_ext"].dims) == {"time", "neuron"}:
        da = ds["I_ext"].transpose("time", "neuron")
        current = np.asarray(da.values, dtype=float)
        cols = np.flatnonzero(np.nanmax(np.abs(current), axis=0) >= _STIM_OFF_PA)
        names = [str(n) for n in np.asarray(ds["neuron"].values)[cols]]
        current = current[:, cols]
    else:
        return None
    if current.shape[1] == 0:
        return None
    return names, np.nan_to_num(current)
