"""Speed benchmarks: ``modworm bench neural``, ``modworm bench loop``, ``modworm bench ensemble``.

Speeds are reported as simulated seconds per wall-clock second (× real time), with
compilation excluded and measured separately, and compared with the SciPy reference
solve of the same equations *in the same process* — ratios, not absolute timings,
are what carry between machines.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from modworm.io import atomic_path

__all__ = ["BenchReport", "bench_ensemble", "bench_neural", "bench_loop"]


@dataclasses.dataclass
class BenchReport:
    """Numbers of one benchmark run."""

    name: str
    rows: list[dict]
    machine: dict

    def text(self) -> str:
        lines = [
            f"modworm bench {self.name}  ({self.machine['cpu_count']} CPUs, "
            f"JAX {self.machine['jax']}, {self.machine['platform']})"
        ]
        for r in self.rows:
            lines.append(
                "  "
                + "  ".join(
                    f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in r.items()
                )
            )
        return "\n".join(lines)

    def save_json(self, path: str | Path) -> None:
        with atomic_path(path) as tmp:
            Path(tmp).write_text(json.dumps(dataclasses.asdict(self), indent=2))


def _machine() -> dict:
    import jax

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "cpu_count": os.cpu_count(),
        "affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "device": str(jax.devices()[0]),
    }


def _neural_case():
    from modworm.data import load_connectome
    from modworm.neural import NervousSystem
    from modworm.stimulus import preset

    system = NervousSystem.from_connectome(load_connectome("varshney2011"))
    return system, preset("gentle_posterior")


def bench_neural(
    durations_s=(10.0, 60.0), *, scipy: bool = True, scipy_duration_s: float = 10.0
) -> BenchReport:
    """Nervous system alone (raw Varshney 2011, gentle posterior touch).

    Compile time: the first 1 s run minus the second. For each duration the faster of
    two runs is reported (the first pays one-off set-up such as array transfers).
    SciPy BDF (rtol 1e-8, atol 1e-6, JAX Jacobian) on ``scipy_duration_s`` of the
    same run gives the reference speed.
    """
    from modworm.engine import scipy_reference_neural, simulate_neural
    from modworm.engine._grid import random_initial_state, stimulus_grid, time_grid

    system, stim = _neural_case()
    rows = []
    t0 = time.perf_counter()
    simulate_neural(system, duration_s=1.0, stimulus=stim)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_neural(system, duration_s=1.0, stimulus=stim)
    second = time.perf_counter() - t0
    compile_s = first - second
    for d in durations_s:
        walls = []
        for _ in range(2):  # the first run of a new length pays any one-off set-up
            t0 = time.perf_counter()
            simulate_neural(system, duration_s=float(d), stimulus=stim)
            walls.append(time.perf_counter() - t0)
        wall = min(walls)
        rows.append(
            {
                "case": "modworm CN-staggered",
                "duration_s": float(d),
                "wall_s": wall,
                "x_real_time": float(d) / wall,
                "compile_s": compile_s,
            }
        )
    if scipy:
        t = time_grid(scipy_duration_s, 0.01)
        I = stimulus_grid(stim, system.neurons, t)
        V0, s0 = random_initial_state(system.n, 0)
        r = scipy_reference_neural(system, I, 0.01, V0, s0)
        ours = next((x for x in rows if x["duration_s"] == scipy_duration_s), rows[0])
        rows.append(
            {
                "case": "SciPy BDF rtol 1e-8",
                "duration_s": scipy_duration_s,
                "wall_s": r["wall_s"],
                "x_real_time": scipy_duration_s / r["wall_s"],
                "nfev": int(r["nfev"]),
                "modworm_speedup": ours["x_real_time"] / (scipy_duration_s / r["wall_s"]),
            }
        )
    return BenchReport("neural", rows, _machine())


def bench_loop(
    durations_s=(10.0,), *, scipy: bool = True, scipy_duration_s: float = 1.0
) -> BenchReport:
    """Closed loop (gentle posterior touch, reference muscle-map shape, feedback on)."""
    rows = bench_loop_rows(list(durations_s), scipy=scipy, scipy_duration_s=scipy_duration_s)
    return BenchReport("loop", rows, _machine())


def bench_loop_rows(durations_s, *, scipy: bool = True, scipy_duration_s: float = 1.0):
    """Rows of ``modworm bench loop``: our loop vs a SciPy reference loop."""
    from modworm.engine import simulate_model
    from modworm.model import default_model
    from modworm.stimulus import preset

    model = default_model()
    stim = preset("gentle_posterior")
    t0 = time.perf_counter()
    simulate_model(model, duration_s=1.0, stimulus=stim)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_model(model, duration_s=1.0, stimulus=stim)
    compile_s = first - (time.perf_counter() - t0)
    rows = []
    for d in durations_s:
        walls = []
        for _ in range(2):
            t0 = time.perf_counter()
            simulate_model(model, duration_s=float(d), stimulus=stim)
            walls.append(time.perf_counter() - t0)
        wall = min(walls)
        rows.append(
            {
                "case": "modworm closed loop",
                "duration_s": float(d),
                "wall_s": wall,
                "x_real_time": float(d) / wall,
                "compile_s": compile_s,
            }
        )
    if scipy:
        from modworm.engine.scipy_loop import scipy_reference_loop

        r = scipy_reference_loop(model, duration_s=scipy_duration_s, stimulus=stim)
        ours = rows[0]["x_real_time"]
        x = scipy_duration_s / r["wall_s"]
        rows.append(
            {
                "case": "SciPy loop (LSODA rtol 1e-7 + RK45 rtol 2.5e-6)",
                "duration_s": scipy_duration_s,
                "wall_s": r["wall_s"],
                "x_real_time": x,
                "modworm_speedup": ours / x,
            }
        )
    return rows


def _peak_rss_mib() -> float:
    """Peak resident memory of this process so far (MiB)."""
    import resource
    import sys

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (2**20 if sys.platform == "darwin" else 2**10)


def bench_ensemble(
    sizes=(1, 8, 64, 256),
    *,
    duration_s: float = 10.0,
    noise: float = 0.1,
    what: str = "weights",
    scenario_name: str = "gentle-posterior",
    batch_size: int | None = None,
    shared_preconditioner: bool = False,
) -> BenchReport:
    """Batched ensembles: N closed-loop runs with ±``noise`` noise, beside one run.

    The run is ``scenario_name`` (default the gentle posterior touch, feedback on) for
    ``duration_s``; the variants are :func:`~modworm.surveys.variant_lists.noise_variants`
    on ``what`` (default per-connection weights, so every variant has its own matrices:
    the costly case; ``stimulus`` keeps them shared). For each N a first run of 1 s
    compiles the batched programs (they do not depend on the duration) and is reported
    as ``first_call_s``; the timed run keeps the body only (the metrics' input). The
    single-run row is :func:`modworm.experiments.run` of the same spec, the faster of
    two runs after a compiling one.

    ``shared_preconditioner``: the batches share the base model's dense neural matrices
    (:func:`~modworm.engine.batch.simulate_batch`; results to the solve's tolerance).
    ``cpu_s`` is the process's CPU time of the timed run: on a loaded machine
    ``worm_s_per_cpu_s`` compares runs more fairly than the wall time.

    Memory: ``model_bytes_per_batch`` (the batch's stacked and shared model arrays),
    ``jax_live_peak_mib`` (all live JAX buffers, sampled after each chunk) and
    ``peak_rss_mib`` (the process's peak resident memory so far).
    """
    from modworm.experiments import run, scenario
    from modworm.surveys import Ensemble, noise_variants

    base = scenario(scenario_name).with_overrides({"duration_s": float(duration_s)})
    short = base.with_overrides({"duration_s": 1.0})
    run(short, write=False)
    walls, cpus = [], []
    for _ in range(2):
        t0, c0 = time.perf_counter(), time.process_time()
        run(base, write=False)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    single = float(duration_s) / min(walls)
    rows = [
        {
            "case": "single run (modworm run)",
            "n": 1,
            "duration_s": float(duration_s),
            "wall_s": min(walls),
            "worm_s_per_s": single,
            "cpu_s": min(cpus),
            "worm_s_per_cpu_s": float(duration_s) / min(cpus),
            "peak_rss_mib": _peak_rss_mib(),
        }
    ]
    for n in sizes:
        n = int(n)
        t0 = time.perf_counter()
        Ensemble(short, noise_variants(short, n, noise, what=what)).run(
            outputs=("body",), batch_size=batch_size, shared_preconditioner=shared_preconditioner
        )
        first = time.perf_counter() - t0
        ens = Ensemble(base, noise_variants(base, n, noise, what=what))
        t0, c0 = time.perf_counter(), time.process_time()
        ds = ens.run(
            outputs=("body",), batch_size=batch_size, shared_preconditioner=shared_preconditioner
        )
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ws = n * float(duration_s) / wall
        rows.append(
            {
                "case": f"ensemble ±{noise:g} {what}"
                + (" shared preconditioner" if shared_preconditioner else ""),
                "n": n,
                "duration_s": float(duration_s),
                "wall_s": wall,
                "worm_s_per_s": ws,
                "vs_single": ws / single,
                "ms_per_worm_step": 1e3 * wall / (n * (len(ds.time) - 1)),
                "cpu_s": cpu,
                "worm_s_per_cpu_s": n * float(duration_s) / cpu,
                "batch_size": int(ds.attrs["batch_size"]),
                "n_batches": int(ds.attrs["n_batches"]),
                "first_call_s": first,
                "model_bytes_per_batch": int(ds.attrs["memory_device_bytes_per_batch"]),
                "jax_live_peak_mib": ds.attrs["memory_jax_live_bytes_peak"] / 2**20,
                "peak_rss_mib": _peak_rss_mib(),
                "failed": int((ds.status.values != "success").sum()),
            }
        )
    return BenchReport("ensemble", rows, _machine())


def _fmt(x) -> str:  # pragma: no cover - helper for ad-hoc use
    return np.format_float_positional(x, precision=4)
