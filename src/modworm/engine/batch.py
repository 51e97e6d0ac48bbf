"""Batched closed loop: N variants of one model structure as one vectorised computation.

Each variant advances through the closed loop's own scan,
:func:`modworm.engine.loop.loop_chunk` (the one :func:`modworm.model.simulate_model`
runs), mapped over the variants with :func:`jax.vmap`: one set of equations, one
compiled program per batch shape. The run has the single run's two phases (a start-up
with finer neural substeps, then chunks of grid steps, both in one compiled program)
and the same per-variant set-up (integrator operators, initial state, feedback
operator).

What may differ between variants is any *array* of the model — connection weights
(an ablation is a zero mask on them, see :meth:`NervousSystem.ablate`), neural
parameters, muscle and fluid parameters, the feedback gain — plus the initial state
and the stimulus. What must agree is the model's *static*
structure: neuron list, module types, array shapes, integrator settings, feedback
delay and start (whole grid steps that size the delay buffer). Arrays equal in every
variant are held once and broadcast (``vmap`` with ``in_axes=None``), so an ensemble
over seeds or stimulus amplitudes turns the neural matrix–vector products into
matrix–matrix products; arrays that differ are stacked along a leading variant axis.

The variants are run in batches of ``batch_size`` (chosen from a memory budget by
default); every batch has the same size (the last is padded with copies of its last
variant, whose results are dropped) so that one compiled program serves them all.
A variant that blows up is reported in its status and its rows from the failure on
are NaN; the others are unaffected (``throw=False``, the default).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from modworm._errors import ModwormError, SimulationBlowUpError
from modworm._jax import ensure_x64, single_threaded_blas

__all__ = [
    "DEFAULT_MEMORY_BUDGET_BYTES",
    "OUTPUTS",
    "BatchResult",
    "plan_batches",
    "simulate_batch",
]

log = logging.getLogger(__name__)

#: Memory budget (bytes) that sets the default batch size: the model arrays of the
#: variants of one batch, their state and one chunk of outputs (2 GiB).
DEFAULT_MEMORY_BUDGET_BYTES = 2 * 2**30

#: What a batched run can return per variant, on the full time grid (T rows):
#: V, s, Vth, V_E (neurons), muscle_force (48), body (52 = x1, y1, 24 angles, their
#: velocities) — the variables of :func:`modworm.model.simulate_model`.
OUTPUTS = ("V", "s", "Vth", "V_E", "muscle_force", "body")


#: Row of the full grid that a chunk's first output row goes to: states are at the end
#: of a step (row 0 is the initial state); forces and V_E at its start.
_ROW_OFFSET = {"V": 1, "s": 1, "Vth": 1, "body": 1, "muscle_force": 0, "V_E": 0}


class BatchResult(NamedTuple):
    """What :func:`simulate_batch` returns.

    Attributes
    ----------
    t:
        Grid times (T,), s.
    arrays:
        ``{name: array (N, T, ...)}`` for the requested outputs, on the full grid as in
        :func:`modworm.model.simulate_model` (row 0 = the initial state; ``muscle_force``
        row k acts over ``[t_k, t_{k+1}]``, the last row is the forces at the end;
        ``V_E``'s last row is 0).
    status:
        Per variant, ``"success"`` or ``"blew up at t = … s in …"``.
    memory:
        ``bytes_per_variant`` (stacked model arrays, state and one chunk of outputs of
        one variant), ``shared_bytes`` (arrays held once), ``device_bytes_per_batch``
        (the largest batch's arrays), ``host_result_bytes`` (the returned arrays),
        ``jax_live_bytes_peak`` (all live JAX buffers, sampled after each chunk).
    batch_size, n_batches:
        How the variants were run.
    wall_s:
        Wall time of the whole run (s), set-up and compilation included.
    compile_s:
        Wall time of the first chunk of the first batch minus that of the second chunk
        (a measure of compilation: one program serves every chunk; 0 with one chunk).
    """

    t: np.ndarray
    arrays: dict
    status: list
    memory: dict
    batch_size: int
    n_batches: int
    wall_s: float
    compile_s: float


# ------------------------------------------------------------------------------ layout
@dataclasses.dataclass(frozen=True)
class _Split:
    """How one per-variant pytree is held in a batch (static, hashable).

    ``stacked`` leaves have a leading variant axis; ``shared`` ones are equal in every
    variant and held once; ``static`` ones are non-array leaves (equal in every
    variant, part of the compiled program).
    """

    treedef: Any
    stacked: tuple[int, ...]
    shared: tuple[int, ...]
    static: tuple[tuple[int, Any], ...]

    def merge(self, stacked_leaves, shared_leaves):
        leaves: list[Any] = [None] * self.treedef.num_leaves
        for i, v in zip(self.stacked, stacked_leaves, strict=True):
            leaves[i] = v
        for i, v in zip(self.shared, shared_leaves, strict=True):
            leaves[i] = v
        for i, v in self.static:
            leaves[i] = v
        return jax.tree_util.tree_unflatten(self.treedef, leaves)


def _equal(a, b) -> bool:
    if a is b:
        return True
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b))


def _structure_error(what: str, k: int, k0: int, td0, tdk) -> ModwormError:
    s0, sk = str(td0), str(tdk)
    i = next(
        (j for j, (a, b) in enumerate(zip(s0, sk, strict=False)) if a != b), min(len(s0), len(sk))
    )
    lo = max(0, i - 60)
    return ModwormError(
        f"simulate_batch: the {what} of variant {k} differs in structure from variant {k0} "
        f"(variant {k0}: …{s0[lo : i + 40]}…; variant {k}: …{sk[lo : i + 40]}…). Variants of one "
        "batch may differ only in array values (weights, parameters, masks, gains, fluid); "
        "static settings (neuron list, module types, array shapes, integrator settings, "
        "feedback delay/start) must agree. Run variants with other static settings as "
        "separate ensembles."
    )


def _split(what: str, trees: Sequence, ids: Sequence[int]) -> tuple[_Split, list, list]:
    """Split per-variant pytrees into stacked, shared and static leaves (``ids``: the
    variants' numbers, for messages)."""
    flat = [jax.tree_util.tree_flatten_with_path(t) for t in trees]
    pl0, td0 = flat[0]
    for k, (_, td) in enumerate(flat[1:], 1):
        if td != td0:
            raise _structure_error(what, ids[k], ids[0], td0, td)
    stacked_idx, shared_idx, static = [], [], []
    stacked, shared = [], []
    for i, (path, leaf0) in enumerate(pl0):
        leaves = [f[0][i][1] for f in flat]
        where = f"{what}{jax.tree_util.keystr(path)}"
        if eqx.is_array(leaf0):
            s0 = np.shape(leaf0)
            for k, leaf in enumerate(leaves[1:], 1):
                if not eqx.is_array(leaf) or np.shape(leaf) != s0:
                    raise ModwormError(
                        f"simulate_batch: {where} has shape {s0} in variant {ids[0]} but "
                        f"{np.shape(leaf)} in variant {ids[k]}; every variant must have the same "
                        "shapes (same neurons, one value per neuron or a scalar alike in "
                        "all variants)."
                    )
            if all(_equal(leaf, leaf0) for leaf in leaves[1:]):
                shared_idx.append(i)
                shared.append(jnp.asarray(leaf0))
            else:
                stacked_idx.append(i)
                stacked.append(jnp.stack([jnp.asarray(x) for x in leaves]))
        else:
            for k, leaf in enumerate(leaves[1:], 1):
                if leaf != leaf0:
                    raise ModwormError(
                        f"simulate_batch: {where} is a static setting ({leaf0!r} in variant "
                        f"{ids[0]}, {leaf!r} in variant {ids[k]}); it must agree in every "
                        "variant of a batch. "
                        "Run variants with other static settings as separate ensembles."
                    )
            static.append((i, leaf0))
    layout = _Split(td0, tuple(stacked_idx), tuple(shared_idx), tuple(static))
    return layout, stacked, shared


def _nbytes(leaves) -> int:
    return int(sum(np.asarray(x).nbytes if not hasattr(x, "nbytes") else x.nbytes for x in leaves))


class _Parts(NamedTuple):
    """The per-variant components of a batch, split (see :class:`_Split`)."""

    splits: tuple
    stacked: tuple
    shared: tuple

    @classmethod
    def of(cls, named: Sequence[tuple[str, Sequence]], ids: Sequence[int]) -> _Parts:
        out = [_split(what, trees, ids) for what, trees in named]
        return cls(tuple(o[0] for o in out), tuple(o[1] for o in out), tuple(o[2] for o in out))

    def stacked_bytes(self) -> int:
        return sum(_nbytes(s) for s in self.stacked)

    def shared_bytes(self) -> int:
        return sum(_nbytes(s) for s in self.shared)


@eqx.filter_jit
def _vmapped(fn, static, size, splits, stacked, shared, extra, *batched):
    """``fn(static, components, extra, *batched_i)`` for the ``size`` variants, vectorised.

    ``components`` are the merged per-variant pytrees of ``splits``; ``extra`` is
    common to all variants; ``batched`` arrays have a leading variant axis.
    """

    def one(st, *b):
        comps = tuple(s.merge(a, c) for s, a, c in zip(splits, st, shared, strict=True))
        return fn(static, comps, extra, *b)

    if size == 1:
        # one variant: no vmap, so that the integrators' data-dependent branches
        # (lax.cond) stay branches instead of becoming selects that run both sides
        first = jax.tree_util.tree_map(lambda a: a[0], (stacked, batched))
        return jax.tree_util.tree_map(lambda a: a[None], one(first[0], *first[1]))
    return eqx.filter_vmap(one, axis_size=size)(stacked, *batched)


# ------------------------------------------------------------------------------ per-variant
# Each takes the stimulus as ``I_shared`` (in ``extra``, common to the batch) or
# ``I_own`` (a batched argument, one per variant); the other one is None.
def _pick(I_shared, I_own):
    return I_own if I_own is not None else I_shared


def _init_fn(static, comps, extra, V0, s0, y0, I0_own):
    from modworm.feedback import DelayBuffer

    integ, capacity, n = static
    system, ops, muscles, _bstate, _fbm = comps
    neural = integ.init(system, ops, V0, s0, _pick(extra, I0_own))
    return (neural, muscles.init_state(), y0, DelayBuffer.init(capacity, n))


def _to_main_fn(static, comps, extra, carry, s_last, I_own):
    (nint,) = static
    system, ops, *_ = comps
    # channel gates (if any) carry on; V and s are re-staggered for the main step
    gates = nint.gates(carry[0])
    neural = nint.init(system, ops, carry[0][0], s_last, _pick(extra, I_own), gates0=gates)
    return (neural, *carry[1:])


def _chunk_fn(static, comps, extra, carry, I_rows_own):
    """One chunk of the closed loop for one variant: the single run's scan.

    Only the first ``n_valid`` steps advance (a shorter start-up phase or last chunk in
    the same compiled program, as in the single run). Returns the new carry, the kept
    outputs, the rows of ``V``, ``Vth``, ``s`` of the last step (start-up hand-over and
    end forces) and, per output, which rows hold a non-finite or exploding value.
    """
    from modworm.engine.loop import loop_chunk

    nint, bint, fb_steps, dt_s, include_body, keep = static
    system, ops, muscles, bstate, fbm = comps
    I_rows_shared, VE_rows, F_rows, k0, n_valid = extra
    carry, out = loop_chunk(
        nint,
        bint,
        system,
        ops,
        muscles,
        bstate,
        fbm,
        fb_steps,
        dt_s,
        carry,
        _pick(I_rows_shared, I_rows_own),
        VE_rows,
        F_rows,
        k0,
        include_body,
        n_valid,
    )
    tail = {k: out[k][n_valid - 1] for k in ("V", "Vth", "s")}
    bad = {
        k: jnp.any(~jnp.isfinite(v) | (jnp.abs(jnp.nan_to_num(v)) > 1e12), axis=-1)
        for k, v in out.items()
    }
    return carry, {k: out[k] for k in keep}, tail, bad


def _vth0_fn(static, comps, extra, I0_own):
    (integ,) = static
    return integ.resting_potential(comps[1], _pick(extra, I0_own))


def _forces_fn(static, comps, extra, dV):
    muscles = comps[2]
    return muscles.forces(muscles.init_state(), dV)


# ------------------------------------------------------------------------------ planning
def plan_batches(
    n_variants: int,
    batch_size: int | None,
    bytes_per_variant: int,
    shared_bytes: int = 0,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET_BYTES,
) -> tuple[int, int]:
    """``(batch_size, n_batches)``: equal batches of at most ``batch_size`` variants.

    Without ``batch_size`` the largest batch whose arrays fit ``memory_budget_bytes``
    (``shared_bytes`` + ``batch_size × bytes_per_variant``); then the batches are made
    equal (``ceil(N / n_batches)``) so padding wastes fewer than ``n_batches`` runs.
    """
    if batch_size is None:
        room = max(memory_budget_bytes - shared_bytes, 0)
        batch_size = max(1, min(n_variants, room // max(bytes_per_variant, 1)))
    batch_size = min(int(batch_size), n_variants)
    n_batches = math.ceil(n_variants / batch_size)
    return math.ceil(n_variants / n_batches), n_batches


def _check_int(name, value, low):
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        return ModwormError(f"simulate_batch: {name} must be an integer >= {low}; got {value!r}.")
    return None


def _rows_per_variant(a, N: int, width: int, name: str, fix: str) -> np.ndarray:
    from modworm.engine._grid import check_finite_array

    a = np.asarray(a, dtype=float)
    if a.shape == (width,):
        a = np.broadcast_to(a, (N, width))
    if a.shape != (N, width):
        raise ModwormError(
            f"simulate_batch: {name} must have shape ({N}, {width}) (one row per variant) or "
            f"({width},) (the same for all); got {a.shape}. {fix}"
        )
    return check_finite_array(a, name)


# ------------------------------------------------------------------------------ driver
@single_threaded_blas
def simulate_batch(
    models: Sequence,
    *,
    duration_s: float,
    dt_s: float = 0.01,
    stimulus=None,
    stimuli: Sequence | None = None,
    seeds: Sequence[int] | None = None,
    V0: np.ndarray | None = None,
    s0: np.ndarray | None = None,
    body0: np.ndarray | None = None,
    external_voltage_mV: np.ndarray | None = None,
    external_forces: np.ndarray | None = None,
    include_body: bool = True,
    neural_integrator=None,
    body_integrator=None,
    outputs: Sequence[str] = OUTPUTS,
    batch_size: int | None = None,
    memory_budget_bytes: int = DEFAULT_MEMORY_BUDGET_BYTES,
    chunk_s: float = 1.0,
    progress: Callable[[float, float], None] | None = None,
    throw: bool = False,
    shared_preconditioner: bool = False,
) -> BatchResult:
    """Simulate N closed-loop variants of one model structure, vectorised.

    Main arguments
    --------------
    models:
        N :class:`~modworm.model.WormModel` values with the same static structure (a
        sequence; items are taken one batch at a time, so a lazy sequence keeps only
        one batch of models in memory).
    duration_s, dt_s:
        Run length and grid step (s), common to all variants.
    stimulus, stimuli:
        The input: ``stimulus`` common to all variants (anything
        :func:`modworm.model.simulate_model` accepts), or ``stimuli``, one per variant
        (the same object for variants with the same input saves its grid; equal grids
        are held once).
    seeds, V0, s0, body0:
        Initial states: ``seeds`` (N) draws each variant's random neural state as
        :func:`~modworm.engine._grid.random_initial_state` does for one run (default
        seed 0 for all); ``V0``, ``s0`` (N, n) and ``body0`` ((52,) or (N, 52)) give
        them instead.

    Other arguments
    ---------------
    external_voltage_mV, external_forces, include_body, neural_integrator,
    body_integrator, chunk_s:
        As :func:`~modworm.model.simulate_model` (common to all variants).
    outputs:
        Which of :data:`OUTPUTS` to return (fewer: less host memory).
    batch_size:
        Variants per vectorised batch; default: as many as fit
        ``memory_budget_bytes`` (:func:`plan_batches`).
    progress:
        ``progress(done, total)`` in worm-seconds after each chunk.
    throw:
        Raise :class:`~modworm.SimulationBlowUpError` if any variant blew up (default:
        report it in ``status``).
    shared_preconditioner:
        Solve every variant's voltages with the first model's dense matrices (``P⁻¹`` as
        preconditioner, ``K`` plus a sparse per-variant correction, see
        :func:`~modworm.engine.neural_integrator.shared_preconditioner`), so that
        variants with their own weights still share them: the neural mat-vecs of a batch
        become matrix–matrix products. Results agree with the exact ones to the neural
        solve's tolerance instead of to rounding (default False: exact).
    """
    ensure_x64()
    from modworm.body import default_integrator, initial_state
    from modworm.engine._grid import initial_neural_state, stimulus_grid, time_grid
    from modworm.engine.closed_loop import LOOP_NEURAL_SUBSTEPS, _check_rows
    from modworm.engine.neural_integrator import CrankNicolsonStaggered
    from modworm.engine.simulate import STARTUP_S, STARTUP_SUBSTEPS, _prepare

    t_wall = time.perf_counter()
    try:
        N = len(models)
    except TypeError:
        raise ModwormError(
            "simulate_batch: models must be a sequence of WormModel values (a list, or an "
            f"object with len() and indexing); got {type(models).__name__}."
        ) from None
    if N < 1:
        raise ModwormError(
            "simulate_batch: there must be at least one variant (N >= 1); got none. Give a "
            "non-empty list of models."
        )
    for name, value, low in (
        ("batch_size", batch_size, 1),
        ("memory_budget_bytes", memory_budget_bytes, 1),
    ):
        if value is not None and (err := _check_int(name, value, low)):
            raise err
    bad = [o for o in outputs if o not in OUTPUTS]
    if bad or not outputs:
        raise ModwormError(
            f"simulate_batch: outputs must be a non-empty selection of {list(OUTPUTS)}; got "
            f"{list(outputs)!r}."
        )
    keep = tuple(o for o in OUTPUTS if o in outputs and (include_body or o != "body"))
    model0 = models[0]
    system0 = model0.nervous_system
    n = system0.n
    t = time_grid(duration_s, dt_s)
    T = len(t)

    # ---- stimulus: common, or one per variant (gridded one batch at a time)
    if stimuli is not None:
        if stimulus is not None:
            raise ModwormError(
                "simulate_batch: give either stimulus (common to all variants) or stimuli "
                "(one per variant), not both."
            )
        stimuli = list(stimuli)
        if len(stimuli) != N:
            raise ModwormError(
                f"simulate_batch: stimuli must hold one stimulus per variant ({N}); got "
                f"{len(stimuli)}. Give stimulus=... for one common to all."
            )
        common = None
    else:
        common = stimulus_grid(stimulus, system0.neurons, t)

    def batch_stimulus(idx):
        """``(shared (T, n) or None, per-variant (B, T, n) or None)`` of a batch."""
        if common is not None:
            return common, None
        grids: dict[int, np.ndarray] = {}
        for i in idx:
            if id(stimuli[i]) not in grids:
                grids[id(stimuli[i])] = stimulus_grid(stimuli[i], system0.neurons, t)
        own = [grids[id(stimuli[i])] for i in idx]
        if all(g is own[0] or np.array_equal(g, own[0]) for g in own[1:]):
            return own[0], None
        return None, np.stack(own)

    VE = (
        np.zeros((T, n))
        if external_voltage_mV is None
        else _check_rows(external_voltage_mV, (T, n), "external_voltage_mV")
    )
    F = (
        np.zeros((T, 48))
        if external_forces is None
        else _check_rows(external_forces, (T, 48), "external_forces")
    )

    # ---- initial states
    if seeds is not None:
        seeds = list(seeds)
        if len(seeds) != N:
            raise ModwormError(
                f"simulate_batch: seeds must hold one seed per variant ({N}); got {len(seeds)}."
            )
    else:
        seeds = [0] * N
    for name, a in (("V0", V0), ("s0", s0)):
        if a is not None and np.shape(a) != (N, n):
            raise ModwormError(
                f"simulate_batch: {name} must have shape ({N}, {n}) (variants × neurons); got "
                f"{np.shape(a)}."
            )
    V0s, s0s = np.empty((N, n)), np.empty((N, n))
    for i in range(N):
        V0s[i], s0s[i] = initial_neural_state(
            None if V0 is None else V0[i], None if s0 is None else s0[i], n, seeds[i]
        )
    y0s = _rows_per_variant(
        initial_state() if body0 is None else body0,
        N,
        52,
        "body0",
        "body0 holds x1, y1, 24 angles, then their 26 velocities.",
    )

    # ---- integrators (as in simulate_model)
    nint = neural_integrator or CrankNicolsonStaggered(substeps=LOOP_NEURAL_SUBSTEPS).for_system(
        system0, dt_s
    )
    bint = body_integrator or default_integrator()
    n_startup = min(int(round(STARTUP_S / dt_s)), T - 1)
    fine_substeps = max(STARTUP_SUBSTEPS, nint.substeps)
    # one compiled program for both phases, as in simulate_model: the start-up operators
    # (fine_substeps) run in the same integrator, as a chunk with n_startup valid steps
    integ = nint.with_max_substeps(fine_substeps) if n_startup > 0 else nint
    chunk_len = max(1, int(round(chunk_s / dt_s)))
    fb_steps = _feedback_steps(models, N, duration_s, dt_s)

    caches: dict = {"ops": {}, "body": {}, "fb": {}, "ref": {}, "share": {}}

    def components(idx, substeps):
        """Per-variant (system, ops, muscles, body state, feedback matrix); the neural
        operators for ``substeps`` per grid step."""
        ms = [models[i] for i in idx]
        systems = [m.nervous_system for m in ms]

        def ops_of(sparse):
            return [
                _cached(
                    caches["ops"],
                    (s,),
                    lambda s=s: _prepare(integ, s, dt_s, substeps=substeps, sparse=sparse),
                    tag=(substeps, sparse),
                )
                for s in systems
            ]

        # the single run's synapse products over the nonzero synapses, when every
        # variant of the batch has the same number of them (padded); else dense ones
        ops = ops_of(True)
        terms = _common_sparse([o.terms for o in ops])
        if terms is None:
            ops = ops_of(False)
        else:
            ops = [eqx.tree_at(lambda o: o.terms, o, t) for o, t in zip(ops, terms, strict=True)]
        # channel neurons and synapses that solve their own substep (StaticSynapses)
        # use K outside the solve's correction: those batches stay exact
        if (
            shared_preconditioner
            and not system0.channels
            and getattr(system0.synapse, "voltage_substep", None) is None
        ):
            ref = _cached_by(
                caches["ref"], substeps, lambda: _prepare(integ, system0, dt_s, substeps=substeps)
            )
            # one decision per batch (both phases alike: one compiled program), from the
            # run's step, where the contraction is slowest
            share = _cached_by(
                caches["share"],
                tuple(idx),
                lambda: _contracts(ops, ref, nint.substeps / float(substeps), idx),
            )
            if share:
                ops = _with_shared_preconditioner(ops, ref)
        bodies = [
            _cached_by(caches["body"], _body_key(m.body), lambda m=m: bint.init(m.body)) for m in ms
        ]
        fbs = [_feedback_matrix(caches["fb"], m, fb_steps, n) for m in ms]
        return [
            ("nervous system", systems),
            ("neural operators", ops),
            ("muscles", [m.muscles for m in ms]),
            ("body", bodies),
            ("feedback", fbs),
        ]

    # ---- batch plan from one variant's arrays (all of them counted as stacked, plus
    # its stimulus grid when the variants have their own)
    one = _Parts.of(components([0], nint.substeps), [0])
    per_out = min(T - 1, chunk_len) * 8 * (4 * n + 48 + 52)
    own_stimulus = 0 if common is not None else T * n * 8
    bytes_per_variant = int(
        one.shared_bytes() * (2 if n_startup > 0 else 1) + 2 * per_out + own_stimulus
    )
    del one
    B, n_batches = plan_batches(N, batch_size, bytes_per_variant, 0, memory_budget_bytes)

    # ---- host results
    width = {"V": n, "s": n, "Vth": n, "V_E": n, "muscle_force": 48, "body": 52}
    arrays = {k: np.empty((N, T, width[k])) for k in keep}
    first_bad: list[tuple[int, str] | None] = [None] * N
    memory = {
        "bytes_per_variant": bytes_per_variant,
        "shared_bytes": 0,
        "device_bytes_per_batch": 0,
        "jax_live_bytes_peak": 0,
    }
    total_ws = N * (T - 1) * dt_s
    done_ws = 0.0
    chunk_walls: list[float] = []

    def rows(start, length):
        return np.minimum(np.arange(start, start + length + 1), T - 1)

    def run_chunk(static, prts, carry, start, length, real, sel, I_sh, I_own):
        nonlocal done_ws
        idx = rows(start, length)
        extra = (
            None if I_sh is None else jnp.asarray(I_sh[idx]),
            jnp.asarray(VE[idx[:-1]]),
            jnp.asarray(F[idx[:-1]]),
            jnp.asarray(start),
            jnp.asarray(real),  # n_valid
        )
        own = None if I_own is None else jnp.asarray(I_own[:, idx])
        carry, out, tail, bad = _vmapped(_chunk_fn, static, B, *prts, extra, carry, own)
        for k, v in out.items():
            v = np.asarray(v)
            r0 = start + _ROW_OFFSET[k]
            for j, i in enumerate(sel):
                if i is not None:
                    arrays[k][i, r0 : r0 + real] = v[j, :real]
        bad = {k: np.asarray(v)[:, :real] for k, v in bad.items()}
        for j, i in enumerate(sel):
            if i is not None and first_bad[i] is None:
                hits = [(int(np.argmax(v[j])), k) for k, v in bad.items() if v[j].any()]
                if hits:
                    row, k = min(hits)
                    col = _label(k, arrays, i, start + _ROW_OFFSET[k] + row)
                    first_bad[i] = (start + row, col)
        done_ws += sum(i is not None for i in sel) * real * dt_s
        memory["jax_live_bytes_peak"] = max(memory["jax_live_bytes_peak"], _live_bytes())
        if progress is not None:
            progress(done_ws, total_ws)
        return carry, {k: np.asarray(v) for k, v in tail.items()}

    def at(I_sh, I_own, k):
        """The stimulus row k: (shared, per-variant), one of them None."""
        return (
            None if I_sh is None else jnp.asarray(I_sh[k]),
            None if I_own is None else jnp.asarray(I_own[:, k]),
        )

    for b in range(n_batches):
        idx_real = list(range(b * B, min(N, (b + 1) * B)))
        idx = idx_real + [idx_real[-1]] * (B - len(idx_real))  # padded: one program for all
        sel = idx_real + [None] * (B - len(idx_real))
        V0_b, s0_b, y0_b = (jnp.asarray(a[idx]) for a in (V0s, s0s, y0s))
        I_sh, I_own = batch_stimulus(idx)
        capacity = fb_steps[1] + 1
        done = 0
        parts = _Parts.of(components(idx, fine_substeps if n_startup > 0 else nint.substeps), idx)
        memory["device_bytes_per_batch"] = max(
            memory["device_bytes_per_batch"], parts.stacked_bytes() + parts.shared_bytes()
        )
        sh0, own0 = at(I_sh, I_own, 0)
        carry = _vmapped(_init_fn, (integ, capacity, n), B, *parts, sh0, V0_b, s0_b, y0_b, own0)
        static = (integ, bint, fb_steps, dt_s, include_body, keep)
        if n_startup > 0:
            tc = time.perf_counter()
            carry, tail = run_chunk(static, parts, carry, 0, chunk_len, n_startup, sel, I_sh, I_own)
            if b == 0:
                chunk_walls.append(time.perf_counter() - tc)
            del parts
            done = n_startup
            parts = _Parts.of(components(idx, nint.substeps), idx)
            sh, own = at(I_sh, I_own, n_startup)
            carry = _vmapped(
                _to_main_fn, (integ,), B, *parts, sh, carry, jnp.asarray(tail["s"]), own
            )
        memory["shared_bytes"] = max(memory["shared_bytes"], parts.shared_bytes())
        memory["device_bytes_per_batch"] = max(
            memory["device_bytes_per_batch"], parts.stacked_bytes() + parts.shared_bytes()
        )
        while done < T - 1:
            real = min(chunk_len, T - 1 - done)
            tc = time.perf_counter()
            carry, tail = run_chunk(static, parts, carry, done, chunk_len, real, sel, I_sh, I_own)
            if b == 0:
                chunk_walls.append(time.perf_counter() - tc)
            done += real
        # the initial row and the end rows, as simulate_model writes them
        Vth0 = np.asarray(_vmapped(_vth0_fn, (integ,), B, *parts, sh0, own0))
        F_last = np.asarray(
            _vmapped(_forces_fn, (), B, *parts, None, jnp.asarray(tail["V"] - tail["Vth"]))
        )
        for j, i in enumerate(sel):
            if i is None:
                continue
            first = {"V": V0s[i], "s": s0s[i], "Vth": Vth0[j], "body": y0s[i]}
            for k in keep:
                if k in first:
                    arrays[k][i, 0] = first[k]
            if "muscle_force" in keep:
                arrays["muscle_force"][i, T - 1] = F_last[j]
            if "V_E" in keep:
                arrays["V_E"][i, T - 1] = 0.0
        del parts, carry
        for c in caches.values():
            c.clear()

    status = []
    for i in range(N):
        if first_bad[i] is None:
            status.append("success")
            continue
        row, label = first_bad[i]
        for k in keep:
            arrays[k][i, row + 1 :] = np.nan
        status.append(
            f"blew up at t = {float(t[min(row + 1, T - 1)]):.4f} s in "
            f"{_where(label, system0.neurons)}"
        )
    failed = [i for i, s in enumerate(status) if s != "success"]
    if failed:
        msg = (
            f"{len(failed)} of {N} variants blew up (e.g. variant {failed[0]}: "
            f"{status[failed[0]]}); their rows from the failure on are NaN."
        )
        if throw:
            raise SimulationBlowUpError(msg, time_s=float("nan"), where=status[failed[0]])
        log.warning(msg)
    memory["host_result_bytes"] = int(sum(a.nbytes for a in arrays.values()))
    compile_s = max(chunk_walls[0] - chunk_walls[1], 0.0) if len(chunk_walls) > 1 else 0.0
    return BatchResult(
        t, arrays, status, memory, B, n_batches, time.perf_counter() - t_wall, compile_s
    )


# ------------------------------------------------------------------------------ helpers
def _with_shared_preconditioner(ops, ref):
    """The variants' operators on ``ref``'s dense matrices, their corrections on one
    sparsity pattern (the union of where their ``K`` differ from ``ref``'s)."""
    from modworm.engine.neural_integrator import shared_preconditioner

    K0 = np.asarray(ref.K)
    mask = np.zeros(K0.shape, dtype=bool)
    for o in ops:
        mask |= np.asarray(o.K) != K0
    np.fill_diagonal(mask, False)
    pattern = np.nonzero(mask)
    return [shared_preconditioner(o, ref, pattern) for o in ops]


#: Largest contraction factor of the fixed point ``y ← P₀⁻¹(b − (P − P₀) y)`` (spectral
#: radius of ``P₀⁻¹(P − P₀)``) for which a batch shares the first model's ``P₀⁻¹``
#: (measured: 0.04–0.07 for ±10 % weight noise, 0.93 for an AVA ablation).
SHARED_PRECONDITIONER_MAX_CONTRACTION = 0.25


def _contracts(ops, ref, tc_scale: float, idx) -> bool:
    """Whether every variant's fixed point contracts fast with ``ref``'s ``P⁻¹`` (the
    matrices of the run's step: ``2C/h`` scaled by ``tc_scale``); power iteration."""
    P0 = np.diag(np.asarray(ref.two_c_over_h) * tc_scale + np.asarray(ref.g_rest))
    P0 = P0 + np.asarray(ref.K)
    P0_inv = np.linalg.inv(P0)
    rng = np.random.default_rng(0)
    for i, o in zip(idx, ops, strict=True):
        dP = np.diag(np.asarray(o.two_c_over_h) * tc_scale + np.asarray(o.g_rest)) + np.asarray(o.K)
        dP -= P0
        if not np.any(dP):
            continue
        x = rng.standard_normal(P0.shape[0])
        rho = 0.0
        for _ in range(40):  # the eigenvalues are real: two steps per estimate
            y = P0_inv @ (dP @ (P0_inv @ (dP @ x)))
            ny, nx = np.linalg.norm(y), np.linalg.norm(x)
            if ny == 0.0:
                break
            rho, x = np.sqrt(ny / nx), y / ny
        if rho > SHARED_PRECONDITIONER_MAX_CONTRACTION:
            log.info(
                "simulate_batch: variant %d differs too much from the first model for a "
                "shared preconditioner (contraction %.2f); this batch runs exact",
                i,
                rho,
            )
            return False
    return True


def _cached(cache: dict, key_objects: tuple, make, tag=None):
    """``make()`` once per tuple of objects (by identity; the objects are kept alive with
    the value, so their ids cannot be reused while the cache holds them) and ``tag``."""
    key = (*(id(o) for o in key_objects), tag)
    if key not in cache:
        cache[key] = (key_objects, make())
    return cache[key][1]


def _common_sparse(terms):
    """The variants' synapse products over nonzeros with one count, or None.

    Counts that differ (e.g. an ablation removed synapses) are padded to the largest
    with zero weights on the last row, as ``GradedSynapses.prepare_sparse`` pads its own
    count; terms of another kind (dense products) must already stack.
    """
    if _same_shapes(terms):
        return terms
    fields = ("rows", "cols", "w", "we", "n")
    if not all(all(hasattr(t, f) for f in fields) for t in terms):
        return None
    size = max(int(t.rows.shape[0]) for t in terms)
    out = []
    for t in terms:
        p = size - int(t.rows.shape[0])
        new = (
            jnp.concatenate([t.rows, jnp.full(p, t.n - 1, dtype=t.rows.dtype)]),
            jnp.concatenate([t.cols, jnp.zeros(p, dtype=t.cols.dtype)]),
            jnp.concatenate([t.w, jnp.zeros(p, dtype=t.w.dtype)]),
            jnp.concatenate([t.we, jnp.zeros(p, dtype=t.we.dtype)]),
        )
        out.append(eqx.tree_at(lambda x: (x.rows, x.cols, x.w, x.we), t, new))
    return out if _same_shapes(out) else None


def _same_shapes(trees) -> bool:
    """Whether the pytrees have one structure and equal leaf shapes (so they stack)."""
    flat = [jax.tree_util.tree_flatten(t) for t in trees]
    td0, l0 = flat[0][1], flat[0][0]
    return all(
        td == td0 and all(np.shape(a) == np.shape(b) for a, b in zip(ls, l0, strict=True))
        for ls, td in flat[1:]
    )


def _cached_by(cache: dict, key, make):
    if key not in cache:
        cache[key] = make()
    return cache[key]


def _body_key(body) -> tuple:
    leaves, td = jax.tree_util.tree_flatten(body)
    return (str(td), *(np.asarray(x).tobytes() for x in leaves))


def _feedback_steps(models, N, duration_s, dt_s) -> tuple[int, int]:
    """Common (start_step, delay_steps) of the variants' feedback; (0, 0) if all off."""
    steps = None
    for i in range(N):
        fb = models[i].feedback
        if fb is None or not fb.enabled:
            continue
        s = fb.validate(duration_s, dt_s)
        s = (int(s.start_step), int(s.delay_steps))
        if steps is None:
            steps, first = s, i
        elif s != steps:
            raise ModwormError(
                f"simulate_batch: the feedback timing of variant {i} (start {s[0]}, delay "
                f"{s[1]} grid steps) differs from variant {first}'s (start {steps[0]}, delay "
                f"{steps[1]}); delay and start are static sizes of the compiled program "
                "(the delay buffer). Run one ensemble per feedback delay (e.g. a survey over "
                "model.feedback.delay_s); the gain may differ between variants."
            )
    return steps if steps is not None else (0, 0)


def _feedback_matrix(cache, model, fb_steps, n):
    """``α M⁺ M`` of one variant (as simulate_model forms it); a zero matrix for a
    variant without feedback when others have it; None when none has."""
    fb = model.feedback
    if fb is None or not fb.enabled:
        return None if fb_steps == (0, 0) else jnp.zeros((n, n))
    return _cached(cache, (fb, model.muscle_map), lambda: fb.operator(model.muscle_map))


def _label(var: str, arrays: dict, i: int, row: int) -> str:
    """``var[column]`` of the first bad value of variant ``i`` at ``row`` (if kept)."""
    if var in arrays:
        a = arrays[var][i, row]
        bad = ~np.isfinite(a) | (np.abs(np.nan_to_num(a)) > 1e12)
        if bad.any():
            return f"{var}[{int(np.argmax(bad))}]"
    return var


def _where(label: str, neurons) -> str:
    var, _, col = label.partition("[")
    if col and var in ("V", "s", "Vth", "V_E"):
        return f"{var}[{neurons[int(col.rstrip(']'))]}]"
    if var == "body" and col:
        return f"the body (state variable {int(col.rstrip(']'))})"
    return label


def _live_bytes() -> int:
    try:
        return int(sum(a.nbytes for a in jax.live_arrays()))
    except Exception:  # noqa: BLE001 - a diagnostic only
        return 0
