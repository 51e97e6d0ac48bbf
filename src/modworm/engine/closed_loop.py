"""The closed loop (docs/equations.md §6): :func:`simulate_model` runs a
:class:`~modworm.model.WormModel`
(nervous system + muscles + body + feedback) over a time grid and returns one Dataset.

A front end: the plan of the run (grid, inputs, start-up phase, chunks, blow-up labels)
and its driver are :mod:`modworm.engine._plan`, the compiled step
:func:`modworm.engine.loop.loop_chunk`, the Dataset :func:`modworm.engine.result.loop_dataset`.
Batched runs of the same loop: :mod:`modworm.engine.batch`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import xarray as xr

from modworm._jax import ensure_x64, single_threaded_blas
from modworm.engine._chunks import report_failure
from modworm.engine._grid import initial_neural_state
from modworm.engine._memory import check_memory, check_save_every
from modworm.engine._plan import (
    LOOP_NEURAL_SUBSTEPS,
    STARTUP_S,
    default_body_integrator,
    feedback_of,
    initial_body,
    loop_config,
    loop_integrator,
    model_loop,
    plan_run,
    run_plan,
    run_status,
    start_up_operators,
)
from modworm.engine.result import loop_dataset

if TYPE_CHECKING:
    from modworm.model import WormModel

__all__ = ["LOOP_NEURAL_SUBSTEPS", "simulate_model"]


@single_threaded_blas
def simulate_model(
    model: WormModel,
    *,
    duration_s: float,
    dt_s: float = 0.01,
    stimulus=None,
    V0: np.ndarray | None = None,
    s0: np.ndarray | None = None,
    body0: np.ndarray | None = None,
    seed: int = 0,
    external_voltage_mV: np.ndarray | None = None,
    external_forces: np.ndarray | None = None,
    include_body: bool = True,
    neural_integrator=None,
    body_integrator=None,
    chunk_s: float = 1.0,
    progress: Callable[[float, float], None] | None = None,
    blowup_path: str | Path | None = None,
    throw: bool = True,
    save_every: int = 1,
) -> xr.Dataset:
    """Simulate the closed loop (docs/equations.md §6) and return one Dataset.

    Main arguments
    --------------
    model:
        A :class:`~modworm.model.WormModel` (``feedback=None`` for no proprioception).
    duration_s, dt_s:
        Run length and coupling grid step (s).
    stimulus:
        As :func:`modworm.engine.simulate_neural` (preset, protocol, dict, array).
    V0, s0, body0:
        Initial neural state and body state (52 = x1, y1, 24 angles, 26 velocities);
        defaults: random neural state from ``seed``, one sine period at rest.

    Other arguments
    ---------------
    external_voltage_mV:
        (T, n) voltage superposed on the nervous system at each grid step (inverse
        integration, docs/equations.md §7: ``M⁺ E(t)``).
    external_forces:
        (T, 48) forces added to the muscle forces on the body (the "wave force on the
        body directly" comparison of Fig. 2).
    include_body:
        False runs the nervous system with muscles and feedback only (no body).
    neural_integrator, body_integrator:
        Defaults: :class:`~modworm.engine.CrankNicolsonStaggered` and the body package's
        default (see ``docs/body.md``).
    progress, blowup_path, throw, save_every:
        As :func:`modworm.engine.simulate_neural` (a Ctrl-C keeps the chunks done, saves
        them to ``blowup_path`` and raises :class:`~modworm._errors.SimulationInterrupted`;
        the smoothed midline is smoothed over the saved steps).
    """
    ensure_x64()
    system = model.nervous_system
    n = system.n
    save_every = check_save_every(save_every)
    check_memory(duration_s, dt_s, n, kind="closed-loop", save_every=save_every)
    plan = plan_run(
        system.neurons,
        duration_s=duration_s,
        dt_s=dt_s,
        stimulus=stimulus,
        startup_s=STARTUP_S,
        chunk_s=chunk_s,
        save_every=save_every,
        external_voltage_mV=external_voltage_mV,
        external_forces=external_forces,
        closed_loop=True,
    )
    V0, s0 = initial_neural_state(V0, s0, n, seed)
    y0 = initial_body(body0)
    fb_steps, fb_matrix = feedback_of(model, duration_s, dt_s)
    nint = loop_integrator(neural_integrator, system, dt_s)
    bint = body_integrator or default_body_integrator()
    phases = start_up_operators(nint, system, plan)
    loop = model_loop(
        model, phases, bint, dt_s=dt_s, feedback=(fb_steps, fb_matrix), include_body=include_body
    )
    # Vth at t = 0 from the run's operators, in NumPy (no solve compiled after the run)
    Vth0 = np.asarray(phases.ops.Vth_base) + np.asarray(phases.ops.R_inv) @ plan.I[0]
    first = {"V": V0[None], "s": s0[None], "Vth": Vth0[None]}
    if include_body:
        first["body"] = y0[None]
    t_start = time.perf_counter()
    arrays, failure = run_plan(
        plan,
        loop,
        phases,
        (V0, s0, y0),
        progress=progress,
        first=first,
        lagged=frozenset({"muscle_force", "V_E"}),  # rows at the start of each step
    )
    wall = time.perf_counter() - t_start
    config = loop_config(model, plan, (nint, bint), fb_steps, include_body, seed)
    status, where, time_s = run_status(plan, failure, system.neurons)
    dV_end = arrays["V"][-1] - arrays["Vth"][-1]
    F_end = np.asarray(last_forces(model.muscles, jnp.asarray(dV_end)))
    ds = loop_dataset(model, plan, arrays, config=config, status=status, forces_at_end=F_end)
    ds.attrs["wall_s"] = wall
    report_failure(
        ds,
        failure,
        plan,
        where=where,
        time_s=time_s,
        blowup_path=blowup_path,
        throw=throw,
        hint="Check the stimulus, forces and body parameters (e.g. viscosity, "
        "segment lengths), or use a smaller dt.",
    )
    return ds


@eqx.filter_jit
def last_forces(muscles, dV):
    """The muscle forces of the muscles at rest for ``dV`` (the last row of a result)."""
    # one compiled program (cached across runs) instead of a dozen eager operations
    return muscles.forces(muscles.init_state(), dV)
