"""Spike thresholds and step responses of the isolated channel neurons (docs/channels.md).

Each neuron alone (no connections), at rest, then a current step from t = 0.1 s, the
default integrator (h = 0.5 ms) on a 1 ms output grid, as in docs/channels.md
"Measured". The 1 s-step threshold is found by bisection on the spike criterion (AWA: a
peak standing >= 5 mV above its surroundings during the step; AVL: V above 0 mV), and the
responses at a few currents are summarised (spike count, first-spike latency and peak).
With ``--tutorial`` AWA also gets the authors' tutorial protocol (5 s steps of 20 and
25 pA from rest), checked against SciPy Radau (rtol = atol = 1e-8).

Run: ``python scripts/channel_thresholds.py [--awa-nF C] [--avl-nF C] [--tutorial]``
(about 2 minutes per neuron on one core).
"""

from __future__ import annotations

import argparse

import jax
import numpy as np
from scipy.signal import find_peaks

jax.config.update("jax_enable_x64", True)

from modworm.engine.neural_integrator import CrankNicolsonStaggered  # noqa: E402
from modworm.engine.simulate import simulate_neural  # noqa: E402
from modworm.neural import AVL, AWA, NervousSystem  # noqa: E402
from modworm.neural.channels._scipy import scipy_membrane  # noqa: E402

DT = 1e-3
ON_S = 0.1


def run(
    name: str,
    membrane,
    amp_pA: float,
    step_s: float = 1.0,
    tail_s: float = 0.1,
    dt: float = DT,
    integrator=None,
):
    """Times (s), current (pA) and voltage (mV) of one isolated-neuron step response
    (the default integrator unless one is given)."""
    T = ON_S + step_s + tail_s
    system = NervousSystem.isolated([name]).with_channels({name: membrane})
    t = np.arange(int(round(T / dt))) * dt
    current = np.where((t >= ON_S) & (t < ON_S + step_s), amp_pA, 0.0)
    V0 = np.array([float(membrane.resting_voltage_mV())])
    ds = simulate_neural(
        system,
        duration_s=T,
        dt_s=dt,
        stimulus=current[:, None],
        V0=V0,
        s0=np.zeros(1),
        startup_s=0.0,
        integrator=integrator,
    )
    return ds.time.values, current, ds.V.values[:, 0]


def spikes(kind: str, t: np.ndarray, V: np.ndarray, step_s: float = 1.0) -> np.ndarray:
    """Indices of the spikes during the step (the docs' criteria)."""
    sel = np.flatnonzero((t >= ON_S) & (t < ON_S + step_s))
    if kind == "AWA":
        peaks, _ = find_peaks(V[sel], prominence=5.0)
    else:
        up = (V[sel][1:] > 0.0) & (V[sel][:-1] <= 0.0)
        peaks = np.flatnonzero(up) + 1
    return sel[peaks]


def threshold(kind, name, membrane, lo, hi, tol_pA=0.005):
    """Bisection of the 1 s-step spike threshold between ``lo`` (none) and ``hi``."""
    assert len(spikes(kind, *run(name, membrane, lo)[::2])) == 0, f"{lo} pA already spikes"
    assert len(spikes(kind, *run(name, membrane, hi)[::2])) > 0, f"{hi} pA does not spike"
    while hi - lo > tol_pA:
        mid = 0.5 * (lo + hi)
        if len(spikes(kind, *run(name, membrane, mid)[::2])) > 0:
            hi = mid
        else:
            lo = mid
    return lo, hi


def describe(kind, name, membrane, amps):
    for a in amps:
        t, _, V = run(name, membrane, a)
        idx = spikes(kind, t, V)
        if len(idx) == 0:
            print(f"  {a:g} pA: no spike; V at the end of the step {V[t < ON_S + 1.0][-1]:.1f} mV")
        else:
            # AWA: the peaks found; AVL: the maximum within 50 ms of each upstroke
            top = idx if kind == "AWA" else [i + np.argmax(V[i : i + 50]) for i in idx]
            peaks = ", ".join(f"{V[i]:.1f}" for i in top[:4])
            print(
                f"  {a:g} pA: {len(idx)} spike(s), first {t[idx[0]] - ON_S:.3f} s after onset, "
                f"peaks {peaks} mV"
            )


def radau_V(membrane, t, current, *, tol: float):
    """V (mV) of ``membrane`` on ``t`` under ``current`` (pA, interpolated), by SciPy's
    Radau at rtol = atol = ``tol`` (steps of at most 1 ms)."""
    drive = lambda s: np.interp(s, t, current)  # noqa: E731
    return scipy_membrane(membrane, drive, t, rtol=tol, atol=tol, max_step_s=1e-3)["V"]


def tutorial(membrane):
    """The authors' single-neuron tutorial: 5 s steps of 20 and 25 pA from rest."""
    for amp in (20.0, 25.0):
        t, current, V = run("AWAL", membrane, amp, step_s=5.0, tail_s=0.0)
        idx = spikes("AWA", t, V, step_s=5.0)
        ref = radau_V(membrane, t, current, tol=1e-8)
        ridx = spikes("AWA", t, ref, step_s=5.0)
        print(
            f"  tutorial {amp:g} pA, 5 s: modworm {len(idx)} spike(s) at "
            f"{[round(float(t[i] - ON_S), 3) for i in idx]} s; Radau {len(ridx)} at "
            f"{[round(float(t[i] - ON_S), 3) for i in ridx]} s; max |V - Radau| "
            f"{np.max(np.abs(V - ref)):.3f} mV"
        )


def accuracy(name, membrane, amp_pA, T, dt, steps_ms=(5.0, 1.0, 0.5, 0.25, 0.125)):
    """Max |V − V_Radau| (mV) over a step response, for each internal step h."""
    out, ref = [], None
    for h_ms in steps_ms:
        sub = int(round(dt / (h_ms * 1e-3)))
        if sub < 1:
            out.append("—")
            continue
        integ = CrankNicolsonStaggered(substeps=sub)
        t, current, V = run(name, membrane, amp_pA, tail_s=T - ON_S - 1.0, dt=dt, integrator=integ)
        if ref is None:
            ref = radau_V(membrane, t, current, tol=1e-9)
        out.append(f"{np.max(np.abs(V - ref)):.3g}")
    print(
        f"  accuracy {name} {amp_pA:g} pA, grid {dt * 1e3:g} ms, {T:g} s, peak "
        f"{ref.max():.1f} mV: max |V - Radau| (mV) at h = "
        + ", ".join(f"{h:g}" for h in steps_ms)
        + " ms: "
        + " | ".join(out)
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--awa-nF", type=float, default=None, help="AWA capacitance (nF)")
    p.add_argument("--avl-nF", type=float, default=None, help="AVL capacitance (nF)")
    p.add_argument("--only", choices=("AWA", "AVL"), default=None)
    p.add_argument("--tutorial", action="store_true")
    p.add_argument("--accuracy", action="store_true", help="also the table against Radau")
    args = p.parse_args()
    if args.only in (None, "AWA"):
        awa = AWA() if args.awa_nF is None else AWA(capacitance_nF=args.awa_nF)
        print(f"AWA, C = {float(awa.capacitance_nF):g} nF")
        lo, hi = threshold("AWA", "AWAL", awa, 20.0, 23.0)
        print(f"  1 s-step threshold {lo:.3f}–{hi:.3f} pA")
        describe(
            "AWA", "AWAL", awa, (22.0, round(hi + 0.01, 2), 23.0, 23.5, 24.0, 25.0, 28.0, 30.0)
        )
        if args.tutorial:
            tutorial(awa)
        if args.accuracy:
            accuracy("AWAL", awa, 25.0, 1.6, 0.01)
            accuracy("AWAL", awa, 24.0, 1.6, 0.001, steps_ms=(1.0, 0.5, 0.25, 0.125))
    if args.only in (None, "AVL"):
        avl = AVL() if args.avl_nF is None else AVL(capacitance_nF=args.avl_nF)
        print(f"AVL, C = {float(avl.capacitance_nF):g} nF")
        lo, hi = threshold("AVL", "AVL", avl, 1.0, 12.0)
        print(f"  1 s-step threshold {lo:.3f}–{hi:.3f} pA")
        describe("AVL", "AVL", avl, (2.5, 3.0, 5.0, 5.5, 6.0, 6.5, 8.0, 10.0))
        if args.accuracy:
            accuracy("AVL", avl, 8.0, 1.6, 0.01, steps_ms=(1.0, 0.5, 0.25, 0.125))


if __name__ == "__main__":
    main()
