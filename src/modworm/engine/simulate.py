"""Simulation of the nervous system alone: one jitted ``lax.scan`` over grid steps."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm._jax import ensure_x64, single_threaded_blas
from modworm.engine._chunks import (
    Interrupted,
    interrupt_status,
    report_blowup,
    report_interrupt,
    run_with_startup,
)
from modworm.engine._grid import check_finite_array, initial_neural_state, stimulus_grid, time_grid
from modworm.engine._memory import check_memory, check_save_every
from modworm.engine.loop import _masked_scan
from modworm.engine.neural_integrator import CrankNicolsonStaggered
from modworm.engine.result import neural_dataset

__all__ = ["simulate_neural", "load_initial_state", "STARTUP_S"]

log = logging.getLogger(__name__)

#: Length (s) of the start-up phase integrated with finer steps: V travels from ~0 to
#: the network's operating point (thousands of mV for stimulated neurons) within it.
STARTUP_S = 0.2
#: Substeps per grid step during the start-up phase.
STARTUP_SUBSTEPS = 8


def load_initial_state(path: str | Path, neurons) -> tuple[np.ndarray, np.ndarray]:
    """Read ``V0``, ``s0`` from an initial-state ``.npz`` (``neurons``, ``V0``, ``s0``).

    Neurons are matched by name (``VB1`` ≡ ``VB01``); neurons of the system missing from
    the file are an error, extra arrays in the file are ignored.
    """
    from modworm.io import load_npz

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
    from modworm.anatomy import two_digit_name

    pos = {two_digit_name(nm): i for i, nm in enumerate(names)}
    missing = [nm for nm in neurons if two_digit_name(nm) not in pos]
    if missing:
        raise ModwormError(
            f"initial-state file {str(path)!r} lacks {len(missing)} neuron(s) of the model, e.g. "
            f"{missing[:5]}; it must list every neuron in 'neurons'."
        )
    order = np.array([pos[two_digit_name(nm)] for nm in neurons])
    return V0[order], s0[order]


@eqx.filter_jit
def _neural_chunk(integrator, system, ops, carry, I_rows, V_E, n_valid=None, gates=False):
    """Advance ``len(I_rows) - 1`` grid steps. ``I_rows[k]`` is the input at step start+k.

    ``n_valid``: as in :func:`modworm.engine.loop.loop_chunk` (only the first steps).
    ``gates``: also output the channel gates (flattened, :meth:`NervousSystem.flat_gates`).
    """

    Vth_rows = integrator.resting_potentials(ops, I_rows)

    def body(state, k):
        I_a, I_b = I_rows[k], I_rows[k + 1]
        Vth_a, Vth_b = Vth_rows[k], Vth_rows[k + 1]
        state, (V, s) = integrator.step(system, ops, state, I_a, I_b, Vth_a, Vth_b, V_E)
        out = {"V": V, "s": s, "Vth": Vth_b}
        if gates:
            out["gates"] = system.flat_gates(integrator.gates(state))
        return state, out

    return _masked_scan(body, carry, I_rows.shape[0] - 1, n_valid)


@eqx.filter_jit
def _prepare_jit(integrator, system, dt_s, substeps):
    return integrator.prepare(system, dt_s, substeps)


@eqx.filter_jit
def _prepare_phases_jit(integrator, system, dt_s, fine_substeps):
    ops = integrator.prepare(system, dt_s)
    return ops, integrator.prepare_substeps(ops, system, dt_s, fine_substeps)


@eqx.filter_jit
def _init_neural(integ, system, ops, V, s, I0, gates=None):
    # one compiled program (cached across runs) instead of a few eager operations
    return integ.init(system, ops, V, s, I0, gates0=gates)


def _sparse_terms(ops, system, sparse: bool):
    if sparse:
        make = getattr(system.synapse, "prepare_sparse", None)
        terms = make() if make is not None else None
        if terms is not None:
            return eqx.tree_at(lambda o: o.terms, ops, terms)
    return ops


def _prepare(integrator, system, dt_s, *, substeps=None, sparse: bool = False):
    """The integrator's operators (jitted); ``sparse``: synapse products over nonzeros.

    ``substeps`` (default the integrator's) goes in as an array, so that operators for
    other substep counts come from the same compiled program.

    The single-run drivers ask for ``sparse`` (the synapse module's ``prepare_sparse``,
    when it has one and the weights are concrete): 25–30 % less time per step of the
    nervous system (docs/integrator.md, "Cost"). Batched runs keep the dense form, whose
    shapes do not depend on the connectivity.
    """
    k = integrator.substeps if substeps is None else substeps
    ops = _prepare_jit(integrator, system, dt_s, jnp.asarray(k, dtype=jnp.int32))
    return _sparse_terms(ops, system, sparse)


def _prepare_phases(integrator, system, dt_s, fine_substeps: int, *, sparse: bool = False):
    """Operators of the run and of its start-up phase (``fine_substeps``), one program.

    The start-up operators share everything but ``h`` and ``P⁻¹`` with the run's
    (:meth:`CrankNicolsonStaggered.prepare_substeps`): one resting-matrix inverse, two
    Cholesky factorisations.
    """
    ops, fops = _prepare_phases_jit(
        integrator, system, dt_s, jnp.asarray(fine_substeps, dtype=jnp.int32)
    )
    return _sparse_terms(ops, system, sparse), _sparse_terms(fops, system, sparse)


class _Phases(NamedTuple):
    integ: CrankNicolsonStaggered
    ops: object
    fops: object  # the start-up phase's operators, None without one
    n_startup: int
    fine_substeps: int
    chunk_len: int


def _two_phases(integrator, system, dt_s, n_frames, startup_s, chunk_s) -> _Phases:
    """The integrator and operators of a run with a start-up phase of ``startup_s``
    (``STARTUP_SUBSTEPS`` substeps at least) and the chunk length, for the neural and
    the closed-loop drivers. One compiled program serves both phases: the start-up
    operators run in the same integrator, as a chunk of the same length with only
    ``n_startup`` steps."""
    n_startup = min(int(round(startup_s / dt_s)), n_frames - 1) if startup_s > 0 else 0
    fine_substeps = max(STARTUP_SUBSTEPS, integrator.substeps)
    chunk_len = max(1, int(round(chunk_s / dt_s)))
    integ = integrator.with_max_substeps(fine_substeps) if n_startup > 0 else integrator
    if n_startup > 0:
        ops, fops = _prepare_phases(integ, system, dt_s, fine_substeps, sparse=True)
    else:
        ops, fops = _prepare(integ, system, dt_s, sparse=True), None
    return _Phases(integ, ops, fops, n_startup, fine_substeps, chunk_len)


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
        Initial state; default: random ``1e-4·N(0, 0.94²)`` from ``seed`` (MODEL.md §2).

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
    t = time_grid(duration_s, dt_s)
    T, n = len(t), system.n
    I = stimulus_grid(stimulus, system.neurons, t)
    V0, s0 = initial_neural_state(V0, s0, n, seed)

    I_j = jnp.asarray(I)
    integ, ops, fops, n_startup, fine_substeps, chunk_len = _two_phases(
        integrator, system, dt_s, T, startup_s, chunk_s
    )
    V_E = jnp.zeros(())  # no superposed voltage (a scalar: no K V_E product per step)
    want_gates = bool(save_gates and system.channels)
    first = {"V": V0[None], "s": s0[None], "Vth": None}
    if want_gates:
        first["gates"] = np.asarray(system.flat_gates(system.channel_state(jnp.asarray(V0))))[None]
    Vth0 = np.asarray(integ.resting_potential(ops, I_j[0]))

    def rows(start: int, length: int):
        idx = np.minimum(np.arange(start, start + length + 1), T - 1)
        return jnp.asarray(I[idx])  # host-side slicing, one transfer per chunk

    def chunk_with(integ_ops):
        return lambda c, start, length: _neural_chunk(
            integ,
            system,
            integ_ops,
            c,
            rows(start, max(length, chunk_len)),
            V_E,
            jnp.asarray(length),
            gates=want_gates,
        )

    def to_main(carry, out):
        V = carry[0] if carry is not None else jnp.asarray(V0)
        s = jnp.asarray(out["s"][-1]) if out is not None else jnp.asarray(s0)
        gates = integ.gates(carry) if carry is not None else None
        return _init_neural(integ, system, ops, V, s, I_j[n_startup], gates)

    arrays, failure = run_with_startup(
        chunk_with(fops),
        chunk_with(ops),
        lambda: _init_neural(integ, system, fops, jnp.asarray(V0), jnp.asarray(s0), I_j[0]),
        to_main,
        n_steps=T - 1,
        n_startup=n_startup,
        chunk_len=chunk_len,
        dt_s=dt_s,
        progress=progress,
        first={**first, "Vth": Vth0[None]},  # joined once
        save_every=save_every,
    )
    T_done = arrays["V"].shape[0]
    t_saved, I_saved = t[::save_every], I[::save_every]
    config = {
        "kind": "neural",
        "system": system.config,
        "integrator": {
            "name": type(integrator).__name__,
            "substeps": integrator.substeps,
            "startup_s": startup_s,
            "startup_substeps": fine_substeps,
            "rtol": integrator.rtol,
        },
        "duration_s": duration_s,
        "dt_s": dt_s,
        "save_every": save_every,
        "seed": seed,
    }
    status = "success"
    interrupted = failure is not None and isinstance(failure[1], Interrupted)
    if interrupted:
        status = interrupt_status(failure, dt_s)
    elif failure is not None:
        row, label = failure
        var, _, col = label.partition("[")
        where = label
        if col:
            where = f"{var}[{system.neurons[int(col.rstrip(']'))]}]"
        time_s = float(t[min(row + 1, T - 1)])
        status = f"blew up at t = {time_s:.4f} s in {where}"
    ds = neural_dataset(
        t_saved[:T_done],
        system.neurons,
        arrays["V"],
        arrays["s"],
        arrays["Vth"],
        I_ext=I_saved[:T_done],
        config=config,
        status=status,
    )
    if want_gates:
        ds["gates"] = xr.DataArray(
            arrays["gates"],
            dims=("time", "gate"),
            coords={"gate": system.gate_labels()},
            attrs={"units": "1", "long_name": "channel gates (CHANNELS.md)"},
        )
    if interrupted:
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
            hint="Check the stimulus amplitudes and parameters, or use a smaller dt.",
        )
    return ds
