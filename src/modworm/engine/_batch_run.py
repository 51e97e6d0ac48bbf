"""The host side of a batched run (:func:`modworm.engine.batch.simulate_batch`).

:class:`BatchRun` runs batches of variants chunk by chunk through the per-variant
functions below (each mapped over the batch by :func:`~modworm.engine._batch_parts.vmapped`):
the single run's carry at ``t = 0`` (:func:`~modworm.engine._plan.first_state`), its
start-up hand-over, its chunk (:func:`~modworm.engine.loop.loop_chunk`) and end rows. It
writes the results on the full grid, notes the first failure of each variant (the others
go on) and keeps the memory and progress records.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from modworm.engine._batch_parts import Parts, VariantComponents, Vmap, vmapped
from modworm.engine._grid import stimulus_grid
from modworm.engine._plan import STARTUP_SUBSTEPS, RunPlan, failure_place, first_state
from modworm.engine.loop import ChunkInputs, Loop, loop_chunk

__all__ = ["BatchRun"]

#: Row of the full grid that a chunk's first output row goes to: states are at the end
#: of a step (row 0 is the initial state); forces and V_E at its start.
_ROW_OFFSET = {"V": 1, "s": 1, "Vth": 1, "body": 1, "muscle_force": 0, "V_E": 0}


# ------------------------------------------------------------------------------ per-variant
# Each is ``fn(static, components, extra, batched)`` (see :func:`vmapped`): ``static``
# holds the batch's loop template (a :class:`Loop` without the per-variant arrays),
# ``batched`` one variant's arrays; the stimulus comes as ``I_shared`` (in ``extra``,
# common to the batch) or ``I_own`` (in ``batched``, one per variant), the other None.
def _pick(I_shared, I_own):
    return I_own if I_own is not None else I_shared


def _loop_of(template: Loop, comps) -> Loop:
    """The loop of one variant: the batch's template with the variant's components."""
    system, ops, muscles, bstate, fbm = comps
    return template._replace(
        system=system, neural_ops=ops, muscles=muscles, body_state=bstate, feedback_matrix=fbm
    )


def _init_fn(template, comps, I0_shared, batched):
    V0, s0, y0, I0_own = batched
    loop = _loop_of(template, comps)
    integ = loop.neural_integrator
    neural = integ.init(loop.system, loop.neural_ops, V0, s0, _pick(I0_shared, I0_own))
    return first_state(loop, neural, y0)


def _to_main_fn(template, comps, I_shared, batched):
    state, s_last, I_own = batched
    loop = _loop_of(template, comps)
    integ = loop.neural_integrator
    # channel gates (if any) carry on; V and s are re-staggered for the main step
    gates = integ.gates(state.neural)
    neural = integ.init(
        loop.system, loop.neural_ops, state.neural[0], s_last, _pick(I_shared, I_own),
        gates0=gates,
    )  # fmt: skip
    return state._replace(neural=neural)


def _chunk_fn(static, comps, extra: ChunkInputs, batched):
    """One chunk of the closed loop for one variant: the single run's scan.

    Only the first ``n_valid`` steps advance (a shorter start-up phase or last chunk in
    the same compiled program, as in the single run). Returns the new state, the kept
    outputs, the rows of ``V``, ``Vth``, ``s`` of the last step (start-up hand-over and
    end forces) and, per output, which rows hold a non-finite or exploding value.
    """
    template, keep = static
    state, I_rows_own = batched
    inputs = extra._replace(I_rows=_pick(extra.I_rows, I_rows_own))
    state, out = loop_chunk(_loop_of(template, comps), state, inputs)
    n_valid = extra.n_valid
    tail = {k: out[k][n_valid - 1] for k in ("V", "Vth", "s")}
    bad = {
        k: jnp.any(~jnp.isfinite(v) | (jnp.abs(jnp.nan_to_num(v)) > 1e12), axis=-1)
        for k, v in out.items()
    }
    return state, {k: out[k] for k in keep}, tail, bad


def _vth0_fn(template, comps, I0_shared, batched):
    (I0_own,) = batched
    return template.neural_integrator.resting_potential(comps[1], _pick(I0_shared, I0_own))


def _forces_fn(_template, comps, _extra, batched):
    (dV,) = batched
    muscles = comps[2]
    return muscles.forces(muscles.init_state(), dV)


# ------------------------------------------------------------------------------ batches
@dataclasses.dataclass
class _Batch:
    """One batch: its variants (``idx``, padded with copies of the last; ``sel`` their
    numbers, ``None`` for padding), its stimulus (shared (T, n) or per-variant
    (B, T, n), one of them None) and the components of the current phase."""

    idx: list[int]
    sel: list[int | None]
    I_sh: np.ndarray | None
    I_own: np.ndarray | None
    parts: Parts | None = None

    def at(self, k: int):
        """The stimulus row k: (shared, per-variant), one of them None."""
        return (
            None if self.I_sh is None else jnp.asarray(self.I_sh[k]),
            None if self.I_own is None else jnp.asarray(self.I_own[:, k]),
        )


class BatchRun:
    """The host side of a batched run: batches, their chunks, the results on the full
    grid, the first failure of each variant, memory and progress."""

    def __init__(self, plan: RunPlan, comps: VariantComponents, template: Loop, keep, stimuli):
        self.plan, self.comps, self.template, self.keep = plan, comps, template, keep
        self.stimuli = stimuli
        self.fine_substeps = max(STARTUP_SUBSTEPS, comps.run_substeps)
        self.chunk_walls: list[float] = []
        self.first_batch = True

    def bytes_per_variant(self) -> int:
        """Device bytes of one variant, from its arrays (all of them counted as stacked,
        plus its stimulus grid when the variants have their own)."""
        plan = self.plan
        T, n = plan.T, plan.n
        one = self.comps.parts([0], self.comps.run_substeps)
        per_out = min(T - 1, plan.chunk_len) * 8 * (4 * n + 48 + 52)
        own_stimulus = 0 if self.stimuli is None else T * n * 8
        return int(
            one.shared_bytes() * (2 if plan.n_startup > 0 else 1) + 2 * per_out + own_stimulus
        )

    def allocate(self, N: int, B: int, bytes_per_variant: int, progress) -> None:
        """The host results (N, T, …), failures, memory record and progress of ``N``
        variants in batches of ``B``."""
        plan, n = self.plan, self.plan.n
        self.B = B
        self.memory = {
            "bytes_per_variant": bytes_per_variant,
            "shared_bytes": 0,
            "device_bytes_per_batch": 0,
            "jax_live_bytes_peak": 0,
        }
        width = {"V": n, "s": n, "Vth": n, "V_E": n, "muscle_force": 48, "body": 52}
        self.arrays = {k: np.empty((N, plan.T, width[k])) for k in self.keep}
        self.first_bad: list[tuple[int, str] | None] = [None] * N
        self.total_ws, self.done_ws = N * (plan.T - 1) * plan.dt_s, 0.0
        self.progress = progress

    def _stimulus(self, idx):
        """``(shared (T, n) or None, per-variant (B, T, n) or None)`` of a batch."""
        if self.stimuli is None:
            return self.plan.I, None
        grids: dict[int, np.ndarray] = {}
        neurons, t = self.comps.system0.neurons, self.plan.t
        for i in idx:
            if id(self.stimuli[i]) not in grids:
                grids[id(self.stimuli[i])] = stimulus_grid(self.stimuli[i], neurons, t)
        own = [grids[id(self.stimuli[i])] for i in idx]
        if all(g is own[0] or np.array_equal(g, own[0]) for g in own[1:]):
            return own[0], None
        return None, np.stack(own)

    def _count_device(self, parts: Parts) -> None:
        self.memory["device_bytes_per_batch"] = max(
            self.memory["device_bytes_per_batch"], parts.stacked_bytes() + parts.shared_bytes()
        )

    def run_batch(self, idx_real: list[int], initial) -> None:
        """Run the variants ``idx_real`` (padded to the batch size) over the whole grid."""
        plan, B, template = self.plan, self.B, self.template
        idx = idx_real + [idx_real[-1]] * (B - len(idx_real))  # padded: one program for all
        bt = _Batch(idx, idx_real + [None] * (B - len(idx_real)), *self._stimulus(idx))
        V0_b, s0_b, y0_b = (jnp.asarray(a[idx]) for a in initial)
        done = 0
        run_substeps = self.comps.run_substeps
        bt.parts = self.comps.parts(idx, self.fine_substeps if plan.n_startup > 0 else run_substeps)
        self._count_device(bt.parts)
        sh0, own0 = bt.at(0)
        state = vmapped(Vmap(_init_fn, template, B), bt.parts, sh0, (V0_b, s0_b, y0_b, own0))
        if plan.n_startup > 0:
            state, tail = self._timed_chunk(bt, state, 0, plan.n_startup)
            bt.parts = None
            done = plan.n_startup
            bt.parts = self.comps.parts(idx, run_substeps)
            sh, own = bt.at(plan.n_startup)
            how = Vmap(_to_main_fn, template, B)
            state = vmapped(how, bt.parts, sh, (state, jnp.asarray(tail["s"]), own))
        self.memory["shared_bytes"] = max(self.memory["shared_bytes"], bt.parts.shared_bytes())
        self._count_device(bt.parts)
        while done < plan.T - 1:
            real = min(plan.chunk_len, plan.T - 1 - done)
            state, tail = self._timed_chunk(bt, state, done, real)
            done += real
        self._end_rows(bt, tail, initial, (sh0, own0))
        del state
        bt.parts = None
        self.comps.clear()
        self.first_batch = False

    def _timed_chunk(self, bt: _Batch, state, start: int, real: int):
        tc = time.perf_counter()
        out = self._chunk(bt, state, start, real)
        if self.first_batch:
            self.chunk_walls.append(time.perf_counter() - tc)
        return out

    def _chunk(self, bt: _Batch, state, start: int, real: int):
        """``real`` steps from ``start`` (a chunk of ``chunk_len`` rows): results stored,
        failures noted; returns the state and the rows of the last valid step."""
        plan = self.plan
        idx = plan.indices(start, plan.chunk_len)
        VE_rows, F_rows = plan.extra_rows(idx)
        I_rows = None if bt.I_sh is None else jnp.asarray(bt.I_sh[idx])
        extra = ChunkInputs(I_rows, VE_rows, F_rows, jnp.asarray(start), jnp.asarray(real))
        own = None if bt.I_own is None else jnp.asarray(bt.I_own[:, idx])
        how = Vmap(_chunk_fn, (self.template, self.keep), self.B)
        state, out, tail, bad = vmapped(how, bt.parts, extra, (state, own))
        self._store(bt, start, real, (out, bad))
        self.done_ws += sum(i is not None for i in bt.sel) * real * plan.dt_s
        self.memory["jax_live_bytes_peak"] = max(self.memory["jax_live_bytes_peak"], _live_bytes())
        if self.progress is not None:
            self.progress(self.done_ws, self.total_ws)
        return state, {k: np.asarray(v) for k, v in tail.items()}

    def _store(self, bt: _Batch, start: int, real: int, results) -> None:
        out, bad = results
        arrays = self.arrays
        for k, v in out.items():
            v = np.asarray(v)
            r0 = start + _ROW_OFFSET[k]
            for j, i in enumerate(bt.sel):
                if i is not None:
                    arrays[k][i, r0 : r0 + real] = v[j, :real]
        bad = {k: np.asarray(v)[:, :real] for k, v in bad.items()}
        for j, i in enumerate(bt.sel):
            if i is not None and self.first_bad[i] is None:
                hits = [(int(np.argmax(v[j])), k) for k, v in bad.items() if v[j].any()]
                if hits:
                    row, k = min(hits)
                    col = _label(k, arrays, i, start + _ROW_OFFSET[k] + row)
                    self.first_bad[i] = (start + row, col)

    def _end_rows(self, bt: _Batch, tail, initial, I0) -> None:
        """The initial row and the end rows, as simulate_model writes them."""
        template, B, keep, T = self.template, self.B, self.keep, self.plan.T
        V0s, s0s, y0s = initial
        Vth0 = np.asarray(vmapped(Vmap(_vth0_fn, template, B), bt.parts, I0[0], (I0[1],)))
        dV = jnp.asarray(tail["V"] - tail["Vth"])
        F_last = np.asarray(vmapped(Vmap(_forces_fn, template, B), bt.parts, None, (dV,)))
        for j, i in enumerate(bt.sel):
            if i is None:
                continue
            first = {"V": V0s[i], "s": s0s[i], "Vth": Vth0[j], "body": y0s[i]}
            for k in keep:
                if k in first:
                    self.arrays[k][i, 0] = first[k]
            if "muscle_force" in keep:
                self.arrays["muscle_force"][i, T - 1] = F_last[j]
            if "V_E" in keep:
                self.arrays["V_E"][i, T - 1] = 0.0

    def statuses(self, neurons) -> list[str]:
        """Per variant ``"success"`` or ``"blew up at t = … s in …"`` (its rows from the
        failure on set to NaN)."""
        status = []
        for i, bad in enumerate(self.first_bad):
            if bad is None:
                status.append("success")
                continue
            row, label = bad
            for k in self.keep:
                self.arrays[k][i, row + 1 :] = np.nan
            where = failure_place(label, neurons)
            status.append(f"blew up at t = {self.plan.failure_time(row):.4f} s in {where}")
        return status


def _label(var: str, arrays: dict, i: int, row: int) -> str:
    """``var[column]`` of the first bad value of variant ``i`` at ``row`` (if kept)."""
    if var in arrays:
        a = arrays[var][i, row]
        bad = ~np.isfinite(a) | (np.abs(np.nan_to_num(a)) > 1e12)
        if bad.any():
            return f"{var}[{int(np.argmax(bad))}]"
    return var


def _live_bytes() -> int:
    try:
        return int(sum(a.nbytes for a in jax.live_arrays()))
    except Exception:  # noqa: BLE001 - a diagnostic only
        return 0
