"""The closed loop (MODEL.md §6): :func:`simulate_model` runs a :class:`~modworm.model.WormModel`
(nervous system + muscles + body + feedback) over a time grid and returns one Dataset.

The compiled step is :func:`modworm.engine.loop.loop_chunk`; this module is the driver
around it (inputs on the grid, start-up phase, chunks, blow-up reports) and the builder of
its result Dataset. Batched runs of the same loop: :mod:`modworm.engine.batch`.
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

from modworm._errors import ModwormError
from modworm._jax import ensure_x64, single_threaded_blas

if TYPE_CHECKING:
    from modworm.model import WormModel

__all__ = ["LOOP_NEURAL_SUBSTEPS", "simulate_model"]

#: Neural substeps per grid step in the closed loop. The feedback voltage V_E jumps at
#: every grid time, which Crank–Nicolson damps slowly: measured against the reference
#: closed loop (ΔV, forces, 14 s), 2 substeps give 1.4% / 17% error, 4 give 0.14% / 3.2%
#: (docs/integrator.md).
LOOP_NEURAL_SUBSTEPS = 4


def _default_body_integrator():
    from modworm.body import default_integrator

    return default_integrator()


def _check_rows(a, shape, what):
    from modworm.engine._grid import check_finite_array

    a = check_finite_array(np.asarray(a, dtype=float), what)
    if a.shape != shape:
        raise ModwormError(
            f"{what} must have shape {shape} (time × values on the run's grid); got {a.shape}."
        )
    return a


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
    """Simulate the closed loop (MODEL.md §6) and return one Dataset.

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
        integration, MODEL.md §7: ``M⁺ E(t)``).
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
    from modworm.body import initial_state
    from modworm.engine._chunks import (
        Interrupted,
        report_blowup,
        report_interrupt,
        run_with_startup,
    )
    from modworm.engine._grid import (
        check_finite_array,
        initial_neural_state,
        stimulus_grid,
        time_grid,
    )
    from modworm.engine._memory import check_memory, check_save_every
    from modworm.engine.loop import loop_chunk
    from modworm.engine.neural_integrator import CrankNicolsonStaggered
    from modworm.engine.simulate import STARTUP_S, _init_neural, _two_phases
    from modworm.feedback import DelayBuffer

    system = model.nervous_system
    n = system.n
    save_every = check_save_every(save_every)
    check_memory(duration_s, dt_s, n, kind="closed-loop", save_every=save_every)
    t = time_grid(duration_s, dt_s)
    T = len(t)
    I = stimulus_grid(stimulus, system.neurons, t)
    # no (T, n) grid of zeros when nothing is superposed: the chunks get zero rows
    VE = (
        None
        if external_voltage_mV is None
        else _check_rows(external_voltage_mV, (T, n), "external_voltage_mV")
    )
    F = (
        None
        if external_forces is None
        else _check_rows(external_forces, (T, 48), "external_forces")
    )
    V0, s0 = initial_neural_state(V0, s0, n, seed)
    y0 = np.asarray(initial_state() if body0 is None else body0, dtype=float).reshape(-1)
    if y0.shape != (52,):
        raise ModwormError(
            f"body0 must hold 52 values (x1, y1, 24 angles, then their 26 velocities); "
            f"got shape {np.shape(body0)}."
        )
    check_finite_array(y0, "body0")
    fb = model.feedback
    if fb is not None and fb.enabled:
        steps = fb.validate(duration_s, dt_s)
        fb_steps = (int(steps.start_step), int(steps.delay_steps))
        fb_matrix = fb.operator(model.muscle_map)
    else:
        fb_steps, fb_matrix = (0, 0), None

    nint = neural_integrator or CrankNicolsonStaggered(substeps=LOOP_NEURAL_SUBSTEPS).for_system(
        system, dt_s
    )
    bint = body_integrator or _default_body_integrator()
    integ, ops, fops, n_startup, _, chunk_len = _two_phases(
        nint, system, dt_s, T, STARTUP_S, chunk_s
    )
    bstate = bint.init(model.body)
    muscles = model.muscles
    I_j = jnp.asarray(I)
    buf = DelayBuffer.init(fb_steps[1] + 1, n)
    mstate = muscles.init_state()

    def rows(start, length):
        # host-side slicing: one transfer per chunk instead of device gathers
        idx = np.minimum(np.arange(start, start + length + 1), T - 1)
        VE_rows = np.zeros((length, n)) if VE is None else VE[idx[:-1]]
        F_rows = np.zeros((length, 48)) if F is None else F[idx[:-1]]
        return jnp.asarray(I[idx]), jnp.asarray(VE_rows), jnp.asarray(F_rows)

    def chunk_with(integ_ops):
        def chunk(carry, start, length):
            # at least chunk_len rows: a shorter start-up phase runs in the same program
            I_rows, VE_rows, F_rows = rows(start, max(length, chunk_len))
            return loop_chunk(
                integ,
                bint,
                system,
                integ_ops,
                muscles,
                bstate,
                fb_matrix,
                fb_steps,
                dt_s,
                carry,
                I_rows,
                VE_rows,
                F_rows,
                jnp.asarray(start),
                include_body,
                jnp.asarray(length),
            )

        return chunk

    V_j, s_j, y_j = jnp.asarray(V0), jnp.asarray(s0), jnp.asarray(y0)

    def to_main(carry, out):
        if carry is None:
            return (_init_neural(integ, system, ops, V_j, s_j, I_j[0]), mstate, y_j, buf)
        # re-stagger the neural state for the main integrator's step; keep the rest
        s_last = jnp.asarray(out["s"][-1])
        neural = _init_neural(
            integ, system, ops, carry[0][0], s_last, I_j[n_startup], integ.gates(carry[0])
        )
        return (neural, *carry[1:])

    t_start = time.perf_counter()
    arrays, failure = run_with_startup(
        chunk_with(fops),
        chunk_with(ops),
        lambda: (_init_neural(integ, system, fops, V_j, s_j, I_j[0]), mstate, y_j, buf),
        to_main,
        n_steps=T - 1,
        n_startup=n_startup,
        chunk_len=chunk_len,
        dt_s=dt_s,
        progress=progress,
        save_every=save_every,
        lagged=frozenset({"muscle_force", "V_E"}),  # rows at the start of each step
    )
    wall = time.perf_counter() - t_start
    ds, where, time_s = _loop_dataset(
        model,
        t,
        I,
        V0,
        s0,
        y0,
        arrays,
        include_body,
        failure,
        dt_s=dt_s,
        duration_s=duration_s,
        seed=seed,
        integrators=(nint, bint),
        fb_steps=fb_steps,
        wall_s=wall,
        save_every=save_every,
        # Vth at t = 0 from the run's operators, in NumPy (no solve compiled after the run)
        Vth0_run=np.asarray(ops.Vth_base) + np.asarray(ops.R_inv) @ I[0],
    )
    if failure is not None and isinstance(failure[1], Interrupted):
        report_interrupt(
            ds, failure=failure, dt_s=dt_s, total_s=duration_s, blowup_path=blowup_path
        )
    if failure is not None:
        report_blowup(
            ds,
            time_s=time_s,
            where=where,
            blowup_path=blowup_path,
            throw=throw,
            hint="Check the stimulus, forces and body parameters (e.g. viscosity, "
            "segment lengths), or use a smaller dt.",
        )
    return ds


_BODY_LABELS = (
    ["x1", "y1"]
    + [f"phi[{k}]" for k in range(1, 25)]
    + ["dx1/dt", "dy1/dt"]
    + [f"dphi[{k}]/dt" for k in range(1, 25)]
)


@eqx.filter_jit
def _last_forces(muscles, dV):
    # one compiled program (cached across runs) instead of a dozen eager operations
    return muscles.forces(muscles.init_state(), dV)


def _loop_dataset(
    model,
    t,
    I,
    V0,
    s0,
    y0,
    arrays,
    include_body,
    failure,
    *,
    dt_s,
    duration_s,
    seed,
    integrators,
    fb_steps,
    wall_s,
    Vth0_run,
    save_every=1,
):
    from modworm.engine._chunks import Interrupted, interrupt_status
    from modworm.engine.result import neural_dataset

    system = model.nervous_system
    T_done = arrays["V"].shape[0] + 1
    V = np.concatenate([V0[None], arrays["V"]])
    s = np.concatenate([s0[None], arrays["s"]])
    Vth0 = Vth0_run
    Vth = np.concatenate([Vth0[None], arrays["Vth"]])
    where, time_s = "", float("nan")
    interrupted = failure is not None and isinstance(failure[1], Interrupted)
    if failure is not None and not interrupted:
        row, label = failure
        var, _, col = label.partition("[")
        col = int(col.rstrip("]")) if col else -1
        if var == "body":
            where = f"the body ({_BODY_LABELS[col]})"
        elif var in ("V", "s", "Vth", "V_E") and col >= 0:
            where = f"{var}[{system.neurons[col]}]"
        else:
            where = label
        time_s = float(t[min(row + 1, len(t) - 1)])
    nint, bint = integrators
    config = {
        "kind": "closed_loop" if include_body else "neural_with_feedback",
        "model": model.config(),
        "integrators": {
            "neural": type(nint).__name__,
            "neural_substeps": nint.substeps,
            "body": repr(bint),
        },
        "feedback_steps": {"start_step": fb_steps[0], "delay_steps": fb_steps[1]},
        "duration_s": duration_s,
        "dt_s": dt_s,
        "save_every": save_every,
        "seed": seed,
    }
    status = "success" if failure is None else f"blew up at t = {time_s:.4f} s in {where}"
    if interrupted:
        status = interrupt_status(failure, dt_s)
    t_saved, I_saved = t[::save_every][:T_done], I[::save_every][:T_done]
    ds = neural_dataset(
        t_saved, system.neurons, V, s, Vth, I_ext=I_saved, config=config, status=status
    )
    ds.attrs["title"] = "modworm closed-loop simulation"
    ds.attrs["wall_s"] = wall_s
    # forces at t_k were applied over [t_k, t_{k+1}]; the last row is the forces at the end
    F = arrays["muscle_force"]
    F_last = np.asarray(_last_forces(model.muscles, jnp.asarray(V[-1] - Vth[-1])))
    F = np.concatenate([F, F_last[None]])[:T_done]
    labels = [f"D{k:02d}" for k in range(1, 25)] + [f"V{k:02d}" for k in range(1, 25)]
    ds = ds.assign_coords(
        muscle=("muscle", np.array(labels)),
        side=("muscle", np.array(["dorsal"] * 24 + ["ventral"] * 24)),
    )
    ds["muscle_force"] = (
        ("time", "muscle"),
        F,
        {"units": "body force units", "long_name": "muscle force"},
    )
    ds["V_E"] = (
        ("time", "neuron"),
        np.concatenate([arrays["V_E"], np.zeros((1, system.n))])[:T_done],
        {"units": "mV", "long_name": "superposed voltage (feedback + external)"},
    )
    if include_body:
        from modworm.body import midline, segment_points

        Y = np.concatenate([y0[None], arrays["body"]])[:T_done]
        x1, y1, phi = Y[:, 0], Y[:, 1], Y[:, 2:26]
        px, py = segment_points(phi, x1, y1)
        mx, my = midline(np.asarray(px), np.asarray(py))
        bu = {"units": "body units (segment length 1; body length 20.4)"}
        ds = ds.assign_coords(
            segment=("segment", np.arange(1, 25)), midline_point=("midline_point", np.arange(192))
        )
        ds["x"] = (("time", "segment"), np.asarray(px), {**bu, "long_name": "body point x"})
        ds["y"] = (("time", "segment"), np.asarray(py), {**bu, "long_name": "body point y"})
        ds["phi"] = (("time", "segment"), phi, {"units": "rad", "long_name": "segment angle"})
        ds["body_state"] = (
            ("time", "body_variable"),
            Y,
            {"long_name": "body state (x1, y1, 24 angles, their 26 velocities)"},
        )
        ds["midline_x"] = (
            ("time", "midline_point"),
            np.asarray(mx),
            {**bu, "long_name": "smoothed midline x (σ = 5 samples in time)"},
        )
        ds["midline_y"] = (
            ("time", "midline_point"),
            np.asarray(my),
            {**bu, "long_name": "smoothed midline y (σ = 5 samples in time)"},
        )
    return ds, where, time_s
