"""How the variants of a batch are held and prepared (:mod:`modworm.engine.batch`).

* :class:`Parts` — per-variant pytrees (nervous system, neural operators, muscles, body
  state, feedback matrix) split into leaves stacked along a variant axis, leaves held
  once (equal in every variant) and static leaves;
* :func:`vmapped` — a per-variant function over a batch (``vmap``, or a plain call for
  one variant);
* :class:`VariantComponents` — the components of a batch of variants, with the
  operators cached across the phases, the single run's sparse synapse products (padded
  to one count) and, optionally, a preconditioner shared by the batch.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from modworm._errors import ModwormError
from modworm.engine._plan import feedback_of, prepare
from modworm.engine.neural_integrator import shared_preconditioner

__all__ = [
    "SHARED_PRECONDITIONER_MAX_CONTRACTION",
    "Parts",
    "VariantComponents",
    "Vmap",
    "common_feedback_steps",
    "vmapped",
]

log = logging.getLogger("modworm.engine.batch")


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


class Parts(NamedTuple):
    """The per-variant components of a batch, split (see :class:`_Split`): ``splits``,
    ``stacked`` and ``shared`` leaves, one entry per component."""

    splits: tuple
    stacked: tuple
    shared: tuple

    @classmethod
    def of(cls, named: Sequence[tuple[str, Sequence]], ids: Sequence[int]) -> Parts:
        out = [_split(what, trees, ids) for what, trees in named]
        return cls(tuple(o[0] for o in out), tuple(o[1] for o in out), tuple(o[2] for o in out))

    def stacked_bytes(self) -> int:
        return sum(_nbytes(s) for s in self.stacked)

    def shared_bytes(self) -> int:
        return sum(_nbytes(s) for s in self.shared)


class Vmap(NamedTuple):
    """A per-variant function ``fn(static, components, extra, batched_i)`` over ``size``
    variants (``static``: settings common to the batch, part of the compiled program;
    ``batched_i``: the tuple of one variant's arrays)."""

    fn: Callable
    static: Any
    size: int


@eqx.filter_jit
def vmapped(how: Vmap, parts: Parts, extra, batched: tuple):
    """``how.fn(how.static, components, extra, batched_i)`` for the variants, vectorised.

    ``components`` are the merged per-variant pytrees of ``parts``; ``extra`` is
    common to all variants; ``batched`` arrays have a leading variant axis.
    """
    splits, stacked, shared = parts

    def one(st, *b):
        comps = tuple(s.merge(a, c) for s, a, c in zip(splits, st, shared, strict=True))
        return how.fn(how.static, comps, extra, b)

    if how.size == 1:
        # one variant: no vmap, so that the integrators' data-dependent branches
        # (lax.cond) stay branches instead of becoming selects that run both sides
        first = jax.tree_util.tree_map(lambda a: a[0], (stacked, batched))
        return jax.tree_util.tree_map(lambda a: a[None], one(first[0], *first[1]))
    return eqx.filter_vmap(one, axis_size=how.size)(stacked, *batched)


# ------------------------------------------------------------------------------ components
class VariantComponents:
    """The per-variant components of batches of ``models`` (one structure), prepared
    with the batch's neural integrator ``integ`` (room for the start-up substeps) and
    body integrator ``bint``; ``run_substeps``: the run's substeps (after start-up).

    Operators, body states and feedback matrices are cached by the identity of their
    inputs until :meth:`clear` (once per batch), so both phases and the memory estimate
    prepare each variant once.
    """

    def __init__(self, models, integ, bint, dt_s, fb_steps, *, run_substeps, share):
        self.models, self.integ, self.bint, self.dt_s = models, integ, bint, dt_s
        self.fb_steps, self.run_substeps, self.share = fb_steps, run_substeps, share
        self.system0 = models[0].nervous_system
        self.caches: dict = {"ops": {}, "body": {}, "fb": {}, "ref": {}, "share": {}}

    def clear(self) -> None:
        for c in self.caches.values():
            c.clear()

    def parts(self, idx: Sequence[int], substeps: int) -> Parts:
        """The split components of variants ``idx``, neural operators for ``substeps``."""
        return Parts.of(self.named(idx, substeps), idx)

    def _ops(self, systems, substeps, sparse):
        integ, dt_s = self.integ, self.dt_s
        return [
            _cached(
                self.caches["ops"],
                (s,),
                lambda s=s: prepare(integ, s, dt_s, substeps=substeps, sparse=sparse),
                tag=(substeps, sparse),
            )
            for s in systems
        ]

    def named(self, idx: Sequence[int], substeps: int) -> list[tuple[str, list]]:
        """Per-variant (system, ops, muscles, body state, feedback matrix), named for
        messages; the neural operators for ``substeps`` per grid step."""
        caches, system0 = self.caches, self.system0
        ms = [self.models[i] for i in idx]
        systems = [m.nervous_system for m in ms]
        # the single run's synapse products over the nonzero synapses, when every
        # variant of the batch has the same number of them (padded); else dense ones
        ops = self._ops(systems, substeps, True)
        terms = _common_sparse([o.terms for o in ops])
        if terms is None:
            ops = self._ops(systems, substeps, False)
        else:
            ops = [eqx.tree_at(lambda o: o.terms, o, t) for o, t in zip(ops, terms, strict=True)]
        # channel neurons and synapses that solve their own substep (StaticSynapses)
        # use K outside the solve's correction: those batches stay exact
        if (
            self.share
            and not system0.channels
            and getattr(system0.synapse, "voltage_substep", None) is None
        ):
            ref = _cached_by(
                caches["ref"],
                substeps,
                lambda: prepare(self.integ, system0, self.dt_s, substeps=substeps),
            )
            # one decision per batch (both phases alike: one compiled program), from the
            # run's step, where the contraction is slowest
            share = _cached_by(
                caches["share"],
                tuple(idx),
                lambda: _contracts(ops, ref, self.run_substeps / float(substeps), idx),
            )
            if share:
                ops = _with_shared_preconditioner(ops, ref)
        bint = self.bint
        bodies = [
            _cached_by(caches["body"], _body_key(m.body), lambda m=m: bint.init(m.body)) for m in ms
        ]
        n = system0.n
        fbs = [_feedback_matrix(caches["fb"], m, self.fb_steps, n) for m in ms]
        return [
            ("nervous system", systems),
            ("neural operators", ops),
            ("muscles", [m.muscles for m in ms]),
            ("body", bodies),
            ("feedback", fbs),
        ]


# ------------------------------------------------------------------------------ helpers
def _with_shared_preconditioner(ops, ref):
    """The variants' operators on ``ref``'s dense matrices, their corrections on one
    sparsity pattern (the union of where their ``K`` differ from ``ref``'s)."""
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


def common_feedback_steps(models, N, duration_s, dt_s) -> tuple[int, int]:
    """Common (start_step, delay_steps) of the variants' feedback; (0, 0) if all off."""
    steps = None
    for i in range(N):
        model = models[i]
        if model.feedback is None or not model.feedback.enabled:
            continue
        s, _ = feedback_of(model, duration_s, dt_s, operator=False)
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
