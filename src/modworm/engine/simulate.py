"""Simulation of the nervous system alone: one jitted ``lax.scan`` over grid steps."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm._jax import ensure_x64, single_threaded_blas
from modworm.anatomy import two_digit_name
from modworm.engine._chunks import report_failure
from modworm.engine._grid import check_finite_array, initial_neural_state
from modworm.engine._memory import check_memory, check_save_every
from modworm.engine._plan import (
    STARTUP_S,
    STARTUP_SUBSTEPS,
    plan_run,
    run_plan,
    run_status,
    start_up_operators,
)
from modworm.engine.loop import Loop
from modworm.engine.neural_integrator import CrankNicolsonStaggered
from modworm.engine.result import neural_run_dataset
from modworm.io import load_npz

__all__ = ["STARTUP_S", "STARTUP_SUBSTEPS", "load_initial_state", "simulate_neural"]


def load_initial_state(path: str | Path, neurons) -> tuple[np.ndarray, np.ndarray]:
    """Read ``V0``, ``s0`` from an initial-state ``.npz`` (``neurons``, ``V0``, ``s0``).

    Neurons are matched by name (``VB1`` ≡ ``VB01``); neurons of the system missing from
    the file are an error, extra arrays in the file are ignored.
    """
    z = load_npz(path, what="initial-state file", required=("neurons", "V0", "s0"))
    names = [str(x) for x in np.asarray(z["neurons"]).reshape(-1)]
    V0 = np.asarray(z["V0"], dtype=float).reshape(-1)
    s0 = np.asarray(z["s0"], dtype=float).reshape(-1)
    if V0.shape != (len(names),) or s0.shape != (len(names),):
        raise ModwormError(
            f"initial-state file {str(path)!r}: V0 and s0 must have one value per neuron, "
            f"shape ({len(names)},); got V0 {V0.shape}, s0 {s0.shape}."
        )
    check_finite_array(V0, f"V0 in {path}")
    check_finite_array(s0, f"s0 in {path}")
    pos = {two_digit_name(nm): i for i, nm in enumerate(names)}
    missing = [nm for nm in neurons if two_digit_name(nm) not in pos]
    if missing:
        raise ModwormError(
            f"initial-state file {str(path)!r} lacks {len(missing)} neuron(s) of the model, e.g. "
            f"{missing[:5]}; it must list every neuron in 'neurons'."
        )
    order = np.array([pos[two_digit_name(nm)] for nm in neurons])
    return V0[order], s0[order]


@single_threaded_blas
def simulate_neural(
    system,
    *,
    duration_s: float,
    dt_s: float = 0.01,
    stimulus=None,
    V0: np.ndarray | None = None,
    s0: np.ndarray | None = None,
    seed: int = 0,
    integrator: CrankNicolsonStaggered | None = None,
    startup_s: float = STARTUP_S,
    chunk_s: float = 1.0,
    progress: Callable[[float, float], None] | None = None,
    blowup_path: str | Path | None = None,
    throw: bool = True,
    save_gates: bool = False,
    save_every: int = 1,
) -> xr.Dataset:
    """Simulate the nervous system and return ``V``, ``s``, ``Vth`` on the time grid.

    Main arguments
    --------------
    system:
        A :class:`~modworm.neural.NervousSystem`.
    duration_s, dt_s:
        Length of the run and grid step (s); outputs at ``k·dt_s``, k = 0 … T-1.
    stimulus:
        ``None``, ``{neuron: pA}``, a :mod:`modworm.stimulus` protocol, or a (T, n) array.
    V0, s0:
        Initial state; default: random ``1e-4·N(0, 0.94²)`` from ``seed`` (docs/equations.md §2).

    Other arguments
    ---------------
    integrator:
        Default :class:`CrankNicolsonStaggered` (h = dt/2); the first ``startup_s`` seconds
        use 8 substeps per grid step (the initial transient is violent).
    chunk_s:
        Simulated seconds per compiled chunk (progress and blow-up checks between chunks).
    progress:
        Called as ``progress(done_s, total_s)`` after each chunk.
    blowup_path:
        Where to save the partial result if the run blows up.
    throw:
        If False, a blow-up returns the partial dataset with ``attrs['status']`` set
        instead of raising :class:`~modworm._errors.SimulationBlowUpError`.
    save_gates:
        For a system with channels (:meth:`~modworm.neural.NervousSystem.with_channels`):
        also return their gates, variable ``gates`` (dims ``time``, ``gate``; labels
        ``neuron.Channel.gate``). Their initial values are the steady state at ``V0``.
    save_every:
        Keep every k-th grid step in the result (times ``0, k·dt, 2k·dt, …``); the run
        itself still steps at ``dt_s``. For long runs whose outputs would not fit in
        memory (docs/engine.md, "Memory").

    A Ctrl-C (``KeyboardInterrupt``) stops the run after the current chunk: the result
    so far is saved to ``blowup_path`` (if given) and
    :class:`~modworm._errors.SimulationInterrupted` is raised with it.
    """
    ensure_x64()
    save_every = check_save_every(save_every)
    check_memory(duration_s, dt_s, system.n, kind="neural", save_every=save_every)
    # default: h = dt/2, finer for channel neurons (CrankNicolsonStaggered.for_system)
    integrator = integrator or CrankNicolsonStaggered().for_system(system, dt_s)
    plan = plan_run(
        system.neurons,
        duration_s=duration_s,
        dt_s=dt_s,
        stimulus=stimulus,
        startup_s=startup_s,
        chunk_s=chunk_s,
        save_every=save_every,
    )
    V0, s0 = initial_neural_state(V0, s0, system.n, seed)
    phases = start_up_operators(integrator, system, plan)
    want_gates = bool(save_gates and system.channels)
    loop = Loop(phases.integ, system, phases.ops, dt_s, gates=want_gates)
    first = {"V": V0[None], "s": s0[None]}
    Vth0 = phases.integ.resting_potential(phases.ops, jnp.asarray(plan.I)[0])
    first["Vth"] = np.asarray(Vth0)[None]
    if want_gates:
        first["gates"] = np.asarray(system.flat_gates(system.channel_state(jnp.asarray(V0))))[None]
    arrays, failure = run_plan(
        plan,
        loop,
        phases,
        (V0, s0, None),
        progress=progress,
        first=first,  # joined once
    )
    config = {
        "kind": "neural",
        "system": system.config,
        "integrator": {
            "name": type(integrator).__name__,
            "substeps": integrator.substeps,
            "startup_s": startup_s,
            "startup_substeps": phases.fine_substeps,
            "rtol": integrator.rtol,
        },
        "duration_s": duration_s,
        "dt_s": dt_s,
        "save_every": save_every,
        "seed": seed,
    }
    gate_labels = system.gate_labels() if want_gates else ()
    status, where, time_s = run_status(plan, failure, system.neurons, gate_labels)
    ds = neural_run_dataset(plan, system, arrays, config=config, status=status)
    report_failure(
        ds,
        failure,
        plan,
        where=where,
        time_s=time_s,
        blowup_path=blowup_path,
        throw=throw,
        hint="Check the stimulus amplitudes and parameters, or use a smaller dt.",
    )
    return ds
