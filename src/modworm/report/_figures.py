"""The report's figures and animations, made by :mod:`modworm.plot` from cached runs.

Each item is a :class:`Figure`: a caption (what it shows), the names of the cached
runs/surveys it was drawn from (their exact specs are in the report), and the file's
bytes (PNG or MP4), embedded as base64.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["ANIMATIONS", "FIGURES", "Figure", "make_figures"]


@dataclass(frozen=True)
class Figure:
    id: str
    title: str
    caption: str
    runs: tuple[str, ...]
    mime: str
    data: bytes


def _run(d: Path, name: str):
    from modworm.engine import load_dataset

    return load_dataset(d / "runs" / f"{name}.nc")


def _store(d: Path, name: str) -> Path:
    return d / "surveys" / name


# (id, title, caption, runs, draw(dir, runs, out) -> path)
FIGURES: list[tuple[str, str, str, tuple[str, ...], Callable[..., Any]]] = []


def _one_run(plot_name: str, **options):
    """Draws ``modworm.plot.<plot_name>`` of the figure's one cached run."""

    def draw(d, runs, out):
        from modworm import plot

        return getattr(plot, plot_name)(_run(d, runs[0]), out, **options)

    return draw


# (id, title, caption, run, plot function, its options): one cached run each
_ONE_RUN = [
    ("raster", "Neural raster, gentle posterior touch",
     "ΔV = V − Vth of the neurons (grouped sensory / inter / motor) against time in the "
     "closed-loop gentle posterior touch run (Fig. 3 style).", "gentle-posterior",
     "raster", {}),
    ("pca", "Neural SVD: PC trajectory, constant forward stimulus",
     "Energy per mode, PC1–3 over time and the (PC1, PC2, PC3) trajectory of ΔV, nervous "
     "system alone under the constant forward stimulus, 2–15 s (SM §V; claims "
     "neural.svd-*).", "forward-neural", "pca", {"discard_s": 2.0}),
    ("pca-backward", "Neural SVD: PC trajectory, constant backward stimulus",
     "As above for the constant backward stimulus.", "backward-neural", "pca",
     {"discard_s": 2.0}),
    ("kymograph-agar", "Curvature kymograph, gentle posterior touch on agar",
     "Joint curvature head → tail against time: the touch starts a head-to-tail wave that "
     "feedback sustains (claims feedback.sustains, environment.*).", "gentle-posterior",
     "kymograph", {}),
    ("kymograph-water", "Curvature kymograph, gentle posterior touch in water",
     "The same run in water (viscosity 0.001, density 1.4): claim "
     "environment.water-c-agar-sine.", "gentle-posterior-water", "kymograph", {}),
    ("kymograph-no-feedback", "Curvature kymograph, gentle posterior touch without feedback",
     "Without proprioceptive feedback the touch-started wave dies out (claim "
     "feedback.sustains).", "gentle-posterior-no-feedback", "kymograph", {}),
    ("trajectory-avoidance", "Trajectory, avoidance (ALM+AVM impulse at 6–8 s)",
     "Centre-of-mass path with postures: forward crawling reverses after the impulse "
     "(claim avoidance.reversal).", "avoidance", "trajectory", {}),
    ("motor-wave-avoidance", "DB motor-neuron wave, avoidance",
     "DB01–DB07 ordered head → tail and their phase against position (claim "
     "avoidance.motor-wave; window 8 s → end, after the impulse).", "avoidance",
     "motor_wave", {"classes": "DB", "t0_s": 8.0}),
    ("trajectory-riv", "Trajectory, RIV impulses (2.7 nA, 3 s every 6 s from 6 s)",
     "Centre-of-mass path; the paper expects a ≈ 90° turn per impulse (claim riv.turn-90).",
     "riv-turns", "trajectory", {}),
    ("turns-riv", "Heading per RIV impulse",
     "Signed speed with backward bouts, and the body heading with each impulse's heading "
     "change (claim riv.turn-90).", "riv-turns", "turns", {}),
    ("trajectory-riv-smdv", "Trajectory, RIV impulses with SMDV ablated",
     "The paper: SMDV ablation abolishes the turns (claim riv.smdv-ablation).",
     "riv-turns-smdv-ablated", "trajectory", {}),
]  # fmt: skip
for _id, _title, _caption, _name, _plot, _opts in _ONE_RUN:
    FIGURES.append((_id, _title, _caption, (_name,), _one_run(_plot, **_opts)))


def _bars(touch):
    def draw(d, runs, out):
        from modworm import surveys

        return surveys.velocity_bars(_store(d, runs[0]), out)

    return draw


for _touch in ("gentle-posterior", "gentle-anterior", "harsh-posterior", "harsh-anterior"):
    FIGURES.append(
        (
            f"bars-{_touch}",
            f"Ablation velocities, {_touch.replace('-', ' ')} touch (Fig. 5A)",
            "Each variant's mean signed speed (2 s → end) normalised to the control; up is "
            "forward. Black: control; green: targeted ablations; the random pairs as one "
            "bar (mean ± sd) with the pairs as dots (claims ablation.*).",
            (f"ablation-{_touch}",),
            _bars(_touch),
        )
    )


#: (id, title, caption, run)
ANIMATIONS = [
    ("anim-gentle-posterior", "Gentle posterior touch",
     "Touch of PLM → forward crawling sustained by feedback (claim touch.gentle-posterior).",
     "gentle-posterior"),
    ("anim-gentle-anterior", "Gentle anterior touch",
     "Touch of ALM+AVM → backward crawling (claim touch.gentle-anterior).", "gentle-anterior"),
    ("anim-avoidance", "Avoidance", "ALM+AVM impulse on [6, 8) s during forward crawling "
     "(claim avoidance.reversal).", "avoidance"),
    ("anim-riv-turns", "RIV turns", "RIV impulses every 6 s (claim riv.turn-90).", "riv-turns"),
]  # fmt: skip


def _survey_name(d: Path, name: str) -> str | None:
    for cand in (name + "-quick", name):
        if (d / "surveys" / cand / "manifest.json").exists():
            return cand
    return None


def make_figures(
    d: str | Path,
    *,
    animations: bool = True,
    fps: float = 8.0,
    size_px: tuple[int, int] = (320, 240),
    log: Callable[[str], None] | None = None,
) -> list[Figure]:
    """Draw every figure whose runs are cached in the validate folder ``d``.

    Figures whose run is missing are left out (the log says so). Animations are short
    and small: ``size_px`` frames at ``fps``, the run played at 2× (3× for RIV).
    """
    d = Path(d)
    out: list[Figure] = []
    say = log or (lambda s: None)
    with tempfile.TemporaryDirectory(prefix="modworm-report-") as tmp:
        for id_, title, caption, runs, draw in FIGURES:
            names = []
            for r in runs:
                if r.startswith("ablation-"):
                    s = _survey_name(d, r)
                    names.append(s)
                else:
                    names.append(r if (d / "runs" / f"{r}.nc").exists() else None)
            if any(n is None for n in names):
                say(f"  figure {id_}: left out (no cached {runs})")
                continue
            p = Path(tmp) / f"{id_}.png"
            try:
                written = draw(d, tuple(names), p)
            except Exception as e:  # noqa: BLE001 - one figure never stops the report
                say(f"  figure {id_}: left out ({type(e).__name__}: {e})")
                continue
            out.append(Figure(id_, title, caption, tuple(names), "image/png",
                              Path(written).read_bytes()))  # fmt: skip
            say(f"  figure {id_}")
        if animations:
            from modworm import plot

            for id_, title, caption, run in ANIMATIONS:
                if not (d / "runs" / f"{run}.nc").exists():
                    say(f"  animation {id_}: left out (no cached {run})")
                    continue
                ds = _run(d, run)
                speed = 3.0 if run.startswith("riv") else 2.0
                p = Path(tmp) / f"{id_}.mp4"
                try:
                    written = Path(plot.animate(ds, p, fps=fps, speed=speed, dpi=60,
                                                size_px=size_px, title=title))  # fmt: skip
                except Exception as e:  # noqa: BLE001
                    say(f"  animation {id_}: left out ({type(e).__name__}: {e})")
                    continue
                mime = "video/mp4" if written.suffix == ".mp4" else "image/gif"
                cap = f"{caption} Played at {speed:g}× real time."
                out.append(Figure(id_, title, cap, (run,), mime, written.read_bytes()))
                say(f"  animation {id_} ({written.stat().st_size // 1024} KiB)")
    return out
