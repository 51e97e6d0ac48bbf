"""Fit the off-ramp parameters of the touch presets to the reference file.

Usage::

    python scripts/fit_touch_presets.py [path/to/stimuli.npz]

The reference implementation's four touch presets (``stimuli.npz``, docs/equations.md §3)
are smooth off-ramp pulses. For each preset this script fits

    I(t) = A (1/2 - tanh((t - t_off)/r)/2)   ⇔   log(A/I - 1) = 2 (t - t_off)/r

with A the preset's initial amplitude (docs/equations.md §3 table): a linear least-squares
fit of log(A/I - 1) against t over the ramp (samples with 1e-6 A < I < (1 - 1e-6) A),
refined by a non-linear least-squares fit of I itself, then rounded to 10 ms. It
prints the constants to paste into ``src/modworm/stimulus/_presets.py`` and the
largest error of ``modworm.stimulus.preset`` against the file (percent of the peak).
The reference arrays themselves are never copied into the package.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from modworm.io import load_npz
from modworm.stimulus import PRESETS, preset, stimulus_on_grid

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "reference" / "stimuli.npz"


def fit_one(t: np.ndarray, current: np.ndarray, amplitude: float) -> tuple[float, float]:
    """(t_off_s, rate_s) of one column."""
    ramp = (current > 1e-6 * amplitude) & (current < (1 - 1e-6) * amplitude)
    slope, intercept = np.polyfit(t[ramp], np.log(amplitude / current[ramp] - 1.0), 1)
    t_off, rate = -intercept / slope, 2.0 / slope

    def residual(p: np.ndarray) -> np.ndarray:
        return amplitude * (0.5 - 0.5 * np.tanh((t - p[0]) / p[1])) - current

    sol = least_squares(residual, x0=[t_off, rate], x_scale=[1.0, 0.1])
    return float(sol.x[0]), float(sol.x[1])


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = Path(argv[0]) if argv else DEFAULT
    z = load_npz(path, what="reference stimuli file", required=("dt",))
    dt = float(z["dt"])
    for name in PRESETS:
        neurons = [str(n) for n in z[f"{name}__neurons"]]
        current = np.asarray(z[f"{name}__current"], dtype=float)
        t = np.arange(current.shape[0]) * dt
        fits = []
        for j, n in enumerate(neurons):
            amplitude = float(np.round(current[0, j], -2))
            t_off, rate = fit_one(t, current[:, j], amplitude)
            fits.append((t_off, rate))
            print(
                f"{name:17s} {n:5s} A = {amplitude:6.0f} pA"
                f"  t_off = {t_off:.6f} s  r = {rate:.6f} s"
            )
        t_off, rate = np.round(np.mean(fits, axis=0), 2)
        model = np.asarray(stimulus_on_grid(preset(name), neurons, t))
        err = np.abs(model - current).max() / np.abs(current).max()
        print(
            f"  -> {name.upper()}_T_OFF_S = {t_off}, {name.upper()}_RATE_S = {rate}; "
            f"preset() max error {100 * err:.2e} % of peak"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
