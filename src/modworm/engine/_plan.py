"""The plan of a run: what every driver sets up around the compiled step, in one place.

* :class:`RunPlan` — the time grid, the inputs on it (stimulus, superposed voltage,
  body forces) sliced into the rows of each chunk, the start-up phase and the chunk
  length (:func:`plan_run`);
* the integrators' defaults and operators of the two phases (:func:`start_up_operators`,
  :func:`prepare`), the feedback's steps and operator (:func:`feedback_of`), the carry
  at ``t = 0`` (:func:`first_state`);
* :func:`run_plan`, the single-run driver of :func:`~modworm.engine.simulate_neural`
  and :func:`~modworm.engine.simulate_model` (start-up, chunks, hand-over between them);
* blow-up labels (:func:`failure_place`: ``"V[2]"`` → ``"V[AVAL]"``, ``"body[9]"`` →
  ``"the body (phi[8])"``) and the status of a run (:func:`run_status`).

The batched driver (:mod:`modworm.engine.batch`) and the differentiable rollout
(:mod:`modworm.engine.differentiable`) use the same plan, step and carry.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from modworm._errors import ModwormError
from modworm.body import default_integrator, initial_state
from modworm.engine._chunks import Interrupted, interrupt_status, run_with_startup
from modworm.engine._grid import check_finite_array, stimulus_grid, time_grid
from modworm.engine.loop import ChunkInputs, Loop, LoopState, loop_chunk
from modworm.engine.neural_integrator import CrankNicolsonStaggered, NeuralOperators
from modworm.feedback import DelayBuffer

__all__ = [
    "BODY_LABELS",
    "LOOP_NEURAL_SUBSTEPS",
    "STARTUP_S",
    "STARTUP_SUBSTEPS",
    "Phases",
    "RunPlan",
    "body_label",
    "check_rows",
    "default_body_integrator",
    "failure_place",
    "feedback_of",
    "first_state",
    "init_neural",
    "initial_body",
    "loop_config",
    "loop_integrator",
    "model_loop",
    "plan_run",
    "prepare",
    "run_plan",
    "run_status",
    "start_up_operators",
    "startup_steps",
]

#: Length (s) of the start-up phase integrated with finer steps: V travels from ~0 to
#: the network's operating point (thousands of mV for stimulated neurons) within it.
STARTUP_S = 0.2
#: Substeps per grid step during the start-up phase.
STARTUP_SUBSTEPS = 8
#: Neural substeps per grid step in the closed loop. The feedback voltage V_E jumps at
#: every grid time, which Crank–Nicolson damps slowly: measured against the reference
#: closed loop (ΔV, forces, 14 s), 2 substeps give 1.4% / 17% error, 4 give 0.14% / 3.2%
#: (docs/integrator.md).
LOOP_NEURAL_SUBSTEPS = 4


# ------------------------------------------------------------------------------ the grid
def startup_steps(dt_s: float, T: int, startup_s: float) -> int:
    """Grid steps of the start-up phase (``startup_s`` long, at most the run)."""
    return min(int(round(startup_s / dt_s)), T - 1) if startup_s > 0 else 0


@dataclasses.dataclass(frozen=True, eq=False)
class RunPlan:
    """The grid of a run and its inputs, cut into chunks (see :func:`plan_run`).

    ``n``: neurons; ``I`` (T, n): the stimulus on the grid (``None`` in a batch whose
    variants have their own). ``VE`` (T, n) and ``F`` (T, 48): superposed voltage and
    body forces of a closed loop (``None``: zeros). ``n_startup``: grid steps of the
    start-up phase; ``chunk_len``: grid steps per compiled chunk; ``closed_loop``: the
    chunks get voltage and force rows (muscles present), else one zero voltage for
    every step.
    """

    t: np.ndarray
    dt_s: float
    duration_s: float
    n: int
    I: np.ndarray | None
    n_startup: int
    chunk_len: int
    save_every: int = 1
    VE: np.ndarray | None = None
    F: np.ndarray | None = None
    closed_loop: bool = False

    @property
    def T(self) -> int:
        return len(self.t)

    def indices(self, start: int, length: int) -> np.ndarray:
        """Grid rows ``start … start + length`` (the last row repeated past the end)."""
        return np.minimum(np.arange(start, start + length + 1), self.T - 1)

    def extra_rows(self, idx: np.ndarray):
        """Superposed voltage (L, n) and body forces (L, 48) of the steps ``idx[:-1]``."""
        VE_rows = np.zeros((len(idx) - 1, self.n)) if self.VE is None else self.VE[idx[:-1]]
        F_rows = np.zeros((len(idx) - 1, 48)) if self.F is None else self.F[idx[:-1]]
        return jnp.asarray(VE_rows), jnp.asarray(F_rows)

    def inputs(self, start: int, length: int) -> ChunkInputs:
        """Inputs of the chunk of ``length`` steps from ``start``, padded to at least
        ``chunk_len`` rows (a shorter start-up phase or last chunk runs in the same
        compiled program); host-side slicing, one transfer per chunk."""
        idx = self.indices(start, max(length, self.chunk_len))
        I_rows = jnp.asarray(self.I[idx])
        n_valid = jnp.asarray(length)
        if not self.closed_loop:
            # no superposed voltage: a scalar (no K V_E product per step)
            return ChunkInputs(I_rows, jnp.zeros(()), n_valid=n_valid)
        VE_rows, F_rows = self.extra_rows(idx)
        return ChunkInputs(I_rows, VE_rows, F_rows, jnp.asarray(start), n_valid)

    def failure_time(self, row: int) -> float:
        """Grid time (s) of the step after failure row ``row`` (where it went bad)."""
        return float(self.t[min(row + 1, self.T - 1)])

    def saved(self, a: np.ndarray, rows: int) -> np.ndarray:
        """The first ``rows`` rows of grid array ``a`` on the saved grid (``save_every``)."""
        return a[:: self.save_every][:rows]


def check_rows(a, shape, what):
    """A finite array of ``shape`` (time × values on the run's grid)."""
    a = check_finite_array(np.asarray(a, dtype=float), what)
    if a.shape != shape:
        raise ModwormError(
            f"{what} must have shape {shape} (time × values on the run's grid); got {a.shape}."
        )
    return a


def plan_run(
    neurons: Sequence[str],
    *,
    duration_s: float,
    dt_s: float,
    stimulus=None,
    startup_s: float = STARTUP_S,
    chunk_s: float = 1.0,
    save_every: int = 1,
    external_voltage_mV=None,
    external_forces=None,
    closed_loop: bool = False,
    own_stimuli: bool = False,
) -> RunPlan:
    """The time grid, the stimulus on it and the external rows, checked.

    ``own_stimuli``: no common stimulus grid (the variants of a batch have their own).
    """
    t = time_grid(duration_s, dt_s)
    T = len(t)
    I = None if own_stimuli else stimulus_grid(stimulus, neurons, t)
    n = len(neurons)
    # no (T, n) grid of zeros when nothing is superposed: the chunks get zero rows
    VE = (
        None
        if external_voltage_mV is None
        else check_rows(external_voltage_mV, (T, n), "external_voltage_mV")
    )
    F = None if external_forces is None else check_rows(external_forces, (T, 48), "external_forces")
    return RunPlan(
        t=t,
        dt_s=dt_s,
        duration_s=duration_s,
        n=n,
        I=I,
        n_startup=startup_steps(dt_s, T, startup_s),
        chunk_len=max(1, int(round(chunk_s / dt_s))),
        save_every=save_every,
        VE=VE,
        F=F,
        closed_loop=closed_loop,
    )


# ------------------------------------------------------------------------------ set-up
def default_body_integrator():
    """The body package's default integrator (docs/body.md)."""
    return default_integrator()


def loop_integrator(given, system, dt_s: float) -> CrankNicolsonStaggered:
    """The closed loop's neural integrator: ``given``, else :data:`LOOP_NEURAL_SUBSTEPS`
    substeps (finer for channel neurons, :meth:`CrankNicolsonStaggered.for_system`)."""
    return given or CrankNicolsonStaggered(substeps=LOOP_NEURAL_SUBSTEPS).for_system(system, dt_s)


def initial_body(body0) -> np.ndarray:
    """The body state at t = 0 (52 values; default one sine period at rest), checked."""
    y0 = np.asarray(initial_state() if body0 is None else body0, dtype=float).reshape(-1)
    if y0.shape != (52,):
        raise ModwormError(
            f"body0 must hold 52 values (x1, y1, 24 angles, then their 26 velocities); "
            f"got shape {np.shape(body0)}."
        )
    return check_finite_array(y0, "body0")


def feedback_of(model, duration_s: float, dt_s: float, *, operator: bool = True):
    """``((start_step, delay_steps), α M⁺ M)`` of the model's feedback (checked against
    the grid); ``((0, 0), None)`` without feedback. ``operator=False``: the steps only
    (the matrix ``None``)."""
    fb = model.feedback
    if fb is None or not fb.enabled:
        return (0, 0), None
    steps = fb.validate(duration_s, dt_s)
    matrix = fb.operator(model.muscle_map) if operator else None
    return (int(steps.start_step), int(steps.delay_steps)), matrix


@eqx.filter_jit
def _prepare_jit(integrator, system, dt_s, substeps):
    return integrator.prepare(system, dt_s, substeps)


@eqx.filter_jit
def _prepare_phases_jit(integrator, system, dt_s, fine_substeps):
    ops = integrator.prepare(system, dt_s)
    return ops, integrator.prepare_substeps(ops, system, dt_s, fine_substeps)


@eqx.filter_jit
def init_neural(integ, system, ops, V, s, I0, gates=None):
    """The neural integrator's state (one compiled program, cached across runs, instead
    of a few eager operations)."""
    return integ.init(system, ops, V, s, I0, gates0=gates)


def _sparse_terms(ops, system, sparse: bool):
    if sparse:
        make = getattr(system.synapse, "prepare_sparse", None)
        terms = make() if make is not None else None
        if terms is not None:
            return eqx.tree_at(lambda o: o.terms, ops, terms)
    return ops


def prepare(integrator, system, dt_s, *, substeps=None, sparse: bool = False) -> NeuralOperators:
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


class Phases(NamedTuple):
    """The neural integrator and operators of a run's two phases.

    ``integ`` runs both (room for ``fine_substeps``); ``fops``: the start-up phase's
    operators (``fine_substeps`` per grid step), ``None`` without one.
    """

    integ: CrankNicolsonStaggered
    ops: NeuralOperators
    fops: NeuralOperators | None
    fine_substeps: int


def start_up_operators(integrator, system, plan: RunPlan) -> Phases:
    """The integrator and operators of a run with a start-up phase of
    ``plan.n_startup`` steps (``STARTUP_SUBSTEPS`` substeps at least). One compiled
    program serves both phases: the start-up operators run in the same integrator, as a
    chunk of the same length with only ``n_startup`` steps.

    The start-up operators share everything but ``h`` and ``P⁻¹`` with the run's
    (:meth:`CrankNicolsonStaggered.prepare_substeps`): one resting-matrix inverse, two
    Cholesky factorisations.
    """
    dt_s = plan.dt_s
    fine_substeps = max(STARTUP_SUBSTEPS, integrator.substeps)
    if plan.n_startup == 0:
        ops = prepare(integrator, system, dt_s, sparse=True)
        return Phases(integrator, ops, None, fine_substeps)
    integ = integrator.with_max_substeps(fine_substeps)
    ops, fops = _prepare_phases_jit(
        integ, system, dt_s, jnp.asarray(fine_substeps, dtype=jnp.int32)
    )
    return Phases(
        integ, _sparse_terms(ops, system, True), _sparse_terms(fops, system, True), fine_substeps
    )


def first_state(loop: Loop, neural, y0=None) -> LoopState:
    """The carry at ``t = 0`` around the neural state ``neural``: muscles at rest, the body
    at ``y0``, an empty delay buffer (:meth:`DelayBuffer.init`)."""
    if loop.muscles is None:
        return LoopState(neural)
    capacity = loop.feedback_steps[1] + 1
    return LoopState(
        neural, loop.muscles.init_state(), y0, DelayBuffer.init(capacity, loop.system.n)
    )


def model_loop(model, phases, bint, *, dt_s: float, feedback, include_body: bool) -> Loop:
    """What the chunks of ``model`` step: its systems with the run's integrators
    (``phases``, ``bint``) and ``feedback = (steps, matrix)``."""
    fb_steps, fb_matrix = feedback
    return Loop(
        phases.integ,
        model.nervous_system,
        phases.ops,
        dt_s,
        muscles=model.muscles,
        body_integrator=bint,
        body_state=bint.init(model.body),
        feedback_matrix=fb_matrix,
        feedback_steps=fb_steps,
        include_body=include_body,
    )


def loop_config(model, plan, integrators, fb_steps, include_body: bool, seed: int) -> dict:
    """The ``config`` attribute of a closed-loop result."""
    nint, bint = integrators
    return {
        "kind": "closed_loop" if include_body else "neural_with_feedback",
        "model": model.config(),
        "integrators": {
            "neural": type(nint).__name__,
            "neural_substeps": nint.substeps,
            "body": repr(bint),
        },
        "feedback_steps": {"start_step": fb_steps[0], "delay_steps": fb_steps[1]},
        "duration_s": plan.duration_s,
        "dt_s": plan.dt_s,
        "save_every": plan.save_every,
        "seed": seed,
    }


# ------------------------------------------------------------------------------ driver
def run_plan(
    plan: RunPlan,
    loop: Loop,
    phases: Phases,
    start: tuple,
    *,
    progress: Callable[[float, float], None] | None = None,
    first: dict[str, np.ndarray] | None = None,
    lagged: frozenset[str] = frozenset(),
):
    """One run of ``loop`` over ``plan``: the start-up phase with ``phases.fops``, then
    chunks with ``phases.ops`` (:func:`~modworm.engine._chunks.run_with_startup`).

    ``start = (V0, s0, y0)`` (``y0`` ``None`` without a body). ``first``, ``lagged``: as
    :func:`~modworm.engine._chunks.run_with_startup`. Returns its ``(outputs, failure)``.
    """
    integ, system = phases.integ, loop.system
    V0, s0 = jnp.asarray(start[0]), jnp.asarray(start[1])
    y0 = None if start[2] is None else jnp.asarray(start[2])
    I_j = jnp.asarray(plan.I)

    def chunk_with(ops):
        lp = loop._replace(neural_integrator=integ, neural_ops=ops)
        return lambda state, at, length: loop_chunk(lp, state, plan.inputs(at, length))

    def fine_init():
        return first_state(loop, init_neural(integ, system, phases.fops, V0, s0, I_j[0]), y0)

    def to_main(state: LoopState | None, out):
        if state is None:
            return first_state(loop, init_neural(integ, system, phases.ops, V0, s0, I_j[0]), y0)
        # re-stagger the neural state for the main integrator's step; keep the rest
        s_last = jnp.asarray(out["s"][-1])
        gates = integ.gates(state.neural)
        neural = init_neural(
            integ, system, phases.ops, state.neural[0], s_last, I_j[plan.n_startup], gates
        )
        return state._replace(neural=neural)

    return run_with_startup(
        chunk_with(phases.fops),
        chunk_with(phases.ops),
        fine_init,
        to_main,
        n_steps=plan.T - 1,
        n_startup=plan.n_startup,
        chunk_len=plan.chunk_len,
        dt_s=plan.dt_s,
        progress=progress,
        first=first,
        save_every=plan.save_every,
        lagged=lagged,
    )


# ------------------------------------------------------------------------------ labels
#: Names of the 52 body state variables (x1, y1, 24 angles, their 26 velocities).
BODY_LABELS = (
    ["x1", "y1"]
    + [f"phi[{k}]" for k in range(1, 25)]
    + ["dx1/dt", "dy1/dt"]
    + [f"dphi[{k}]/dt" for k in range(1, 25)]
)
_PER_NEURON = ("V", "s", "Vth", "V_E")


def body_label(col: int) -> str:
    """Name of body state variable ``col`` (``phi[7]``)."""
    return BODY_LABELS[col]


def failure_place(label: str, neurons: Sequence[str], gate_labels: Sequence[str] = ()) -> str:
    """Where a run went bad, from a failure label ``var[column]``: ``"V[AVAL]"``,
    ``"the body (phi[7])"``, ``"gates[AWAL.…]"``; other labels as they are."""
    var, _, col = label.partition("[")
    if not col:
        return label
    i = int(col.rstrip("]"))
    if var in _PER_NEURON:
        return f"{var}[{neurons[i]}]"
    if var == "body":
        return f"the body ({body_label(i)})"
    if var == "gates" and i < len(gate_labels):
        return f"{var}[{gate_labels[i]}]"
    return label


def run_status(
    plan: RunPlan, failure, neurons: Sequence[str], gate_labels: Sequence[str] = ()
) -> tuple[str, str, float]:
    """``(status, where, time_s)`` of a run that ended with ``failure`` (or None):
    ``"success"``, ``"blew up at t = … s in V[AVAL]"`` or ``"interrupted (…) at …"``;
    ``where`` and ``time_s`` of a blow-up (else ``""``, NaN)."""
    if failure is None:
        return "success", "", float("nan")
    if isinstance(failure[1], Interrupted):
        return interrupt_status(failure, plan.dt_s), "", float("nan")
    row, label = failure
    where = failure_place(label, neurons, gate_labels)
    time_s = plan.failure_time(row)
    return f"blew up at t = {time_s:.4f} s in {where}", where, time_s
