"""The live closed loop: a run advanced a chunk at a time whose model, stimulus and
feedback may change between chunks (docs/engine.md, "Live runs and timed events").

:class:`LiveLoop` is the engine of ``modworm explore`` and of runs with timed events
(``[[events]]`` of a spec: ablations, restorations, fluid and feedback switched at given
times). It steps the same compiled chunk as :func:`~modworm.engine.simulate_model`
(:func:`~modworm.engine.loop.loop_chunk`) on the same carry, with the same start-up
phase (``STARTUP_S`` at finer neural substeps) and the same inputs on the grid, so a live
run without events is the batch run bit for bit; :func:`simulate_segments` is the
batch form of a run with events, and a live run is reproduced by it bit for bit.

At a change of model (step ``k``): the new nervous system's operators are prepared with
the run's integrator, the neural integrator's state is re-staggered from ``V(t_k)`` and
the last ``s`` exactly as at the start-up → main hand-over, and the muscles, body, and
delay buffer carry on. Feedback off keeps its delay buffer and multiplies the operator
by zero, so switching it back on needs no new program. The sparse synapse terms keep
the size of the run's first model (zero-weight padding), so an ablation reuses the
compiled chunk.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm._jax import ensure_x64, single_threaded_blas
from modworm.engine._chunks import first_nonfinite, report_failure
from modworm.engine._grid import initial_neural_state, stimulus_grid
from modworm.engine._plan import (
    STARTUP_S,
    default_body_integrator,
    failure_place,
    first_state,
    init_neural,
    initial_body,
    loop_config,
    loop_integrator,
    model_loop,
    plan_run,
    start_up_operators,
    startup_steps,
)
from modworm.engine.closed_loop import last_forces
from modworm.engine.loop import ChunkInputs, loop_chunk
from modworm.engine.result import loop_dataset

__all__ = ["LIVE_CHUNK_S", "LiveLoop", "Segment", "simulate_segments"]

#: Chunk length (s) of a live run: interventions apply at the next chunk boundary.
LIVE_CHUNK_S = 0.1
#: Outputs that belong to the start of each step (see run_in_chunks' ``lagged``).
_LAGGED = ("muscle_force", "V_E")


class Segment(NamedTuple):
    """From grid step ``start_step`` on, ``model`` runs with its feedback on or off."""

    start_step: int
    model: Any
    feedback_on: bool = True


def _pad_terms(ops, size: int | None):
    """Sparse synapse terms padded with zero weights to ``size`` entries (at the last
    row, like the module's own bucket padding), so that every segment of a run has the
    terms' shapes of its first model."""
    terms = getattr(ops, "terms", None)
    rows = getattr(terms, "rows", None)
    if size is None or rows is None or rows.shape[0] >= size:
        return ops
    pad = size - rows.shape[0]

    def grow(a, fill):
        a = jnp.asarray(a)
        return jnp.concatenate([a, jnp.full((pad, *a.shape[1:]), fill, dtype=a.dtype)])

    grown = (grow(terms.rows, terms.n - 1), grow(terms.cols, 0), grow(terms.w, 0.0),
             grow(terms.we, 0.0))  # fmt: skip
    new_terms = eqx.tree_at(lambda t: (t.rows, t.cols, t.w, t.we), terms, grown)
    return eqx.tree_at(lambda o: o.terms, ops, new_terms)


def _terms_size(ops) -> int | None:
    rows = getattr(getattr(ops, "terms", None), "rows", None)
    return None if rows is None else int(rows.shape[0])


class LiveLoop:
    """A closed loop advanced chunk by chunk (see the module docstring).

    Parameters
    ----------
    model:
        The :class:`~modworm.model.WormModel` at t = 0. Its feedback module (if any)
        fixes the feedback's delay and start for the whole run.
    dt_s, seed, V0, s0, body0:
        As :func:`~modworm.engine.simulate_model`.
    stimulus:
        Any stimulus :func:`~modworm.engine.simulate_model` takes except an array on a
        grid (the run has no fixed length); change it with :meth:`set_stimulus`.
    chunk_s:
        Grid steps per :meth:`advance` call unless it asks for fewer.
    feedback_on:
        Whether the feedback is applied from the start.
    """

    @single_threaded_blas
    def __init__(
        self,
        model,
        *,
        dt_s: float = 0.01,
        stimulus=None,
        seed: int = 0,
        chunk_s: float = LIVE_CHUNK_S,
        V0=None,
        s0=None,
        body0=None,
        feedback_on: bool = True,
    ) -> None:
        ensure_x64()
        if isinstance(stimulus, np.ndarray):
            raise ModwormError(
                "LiveLoop: a stimulus array needs a fixed run length; give a stimulus "
                "protocol (modworm.stimulus) or a {neuron: pA} mapping."
            )
        self.dt_s = float(dt_s)
        self.chunk_len = max(1, int(round(chunk_s / self.dt_s)))
        self.n_startup = startup_steps(self.dt_s, 1 << 40, STARTUP_S)
        self.seed = int(seed)
        self.model = model
        self.neurons = list(model.nervous_system.neurons)
        self.stimulus = stimulus
        self.k = 0
        self.failure: tuple[int, str] | None = None
        self._V0, self._s0 = initial_neural_state(V0, s0, len(self.neurons), self.seed)
        self._y0 = initial_body(body0)
        self._bint = default_body_integrator()
        self._fb = model.feedback
        self._feedback_on = bool(feedback_on)
        self._segments: list[Segment] = [Segment(0, model, self._feedback_on)]
        self._terms_size: int | None = None
        self._state = None
        self._last_s = None
        self._setup(model)
        self._pieces: dict[str, list[np.ndarray]] = {
            k: [v] for k, v in self._first_rows().items()
        }

    # ------------------------------------------------------------------ set-up
    def _feedback(self):
        """``((start_step, delay_steps), matrix)`` with the matrix zero when off."""
        if self._fb is None or not self._fb.enabled:
            return (0, 0), None
        steps = self._fb.steps(self.dt_s)
        matrix = self._fb.operator(self.model.muscle_map)
        if not self._feedback_on:
            matrix = jnp.zeros_like(matrix)
        return (int(steps.start_step), int(steps.delay_steps)), matrix

    def _setup(self, model) -> None:
        system = model.nervous_system
        plan = types.SimpleNamespace(dt_s=self.dt_s, n_startup=self.n_startup)
        if self.k == 0:
            self._nint = loop_integrator(None, system, self.dt_s)
        phases = start_up_operators(self._nint, system, plan)
        if self._terms_size is None:
            self._terms_size = _terms_size(phases.ops)
        ops = _pad_terms(phases.ops, self._terms_size)
        fops = _pad_terms(phases.fops, self._terms_size) if phases.fops is not None else None
        self._phases = phases._replace(ops=ops, fops=fops)
        self._loop = model_loop(
            model, self._phases, self._bint, dt_s=self.dt_s, feedback=self._feedback(),
            include_body=True,
        )  # fmt: skip

    def _first_rows(self) -> dict[str, np.ndarray]:
        ops = self._phases.ops
        I0 = self._rows(0, 0)[0]
        Vth0 = np.asarray(ops.Vth_base) + np.asarray(ops.R_inv) @ I0
        return {"V": self._V0[None], "s": self._s0[None], "Vth": Vth0[None], "body": self._y0[None]}

    def _rows(self, k0: int, length: int) -> np.ndarray:
        t = np.arange(k0, k0 + length + 1) * self.dt_s
        return stimulus_grid(self.stimulus, self.neurons, t)

    def _inputs(self, k0: int, length: int) -> ChunkInputs:
        L = max(length, self.chunk_len)
        n = len(self.neurons)
        return ChunkInputs(
            jnp.asarray(self._rows(k0, L)),
            jnp.asarray(np.zeros((L, n))),
            jnp.asarray(np.zeros((L, 48))),
            jnp.asarray(k0),
            jnp.asarray(length),
        )

    # ------------------------------------------------------------------ changes
    def set_stimulus(self, stimulus) -> None:
        """The stimulus from the next chunk on (its rows at steps already run are not
        changed: give protocols that are zero before the current time)."""
        self.stimulus = stimulus

    @single_threaded_blas
    def set_model(self, model, *, feedback_on: bool | None = None) -> None:
        """``model`` (same neurons and module types) from grid step :attr:`k` on."""
        if list(model.nervous_system.neurons) != self.neurons:
            raise ModwormError("LiveLoop.set_model: the new model has other neurons.")
        if 0 < self.k < self.n_startup:
            raise ModwormError(
                f"LiveLoop.set_model: changes apply at t = 0 or after the start-up phase "
                f"({self.n_startup * self.dt_s:g} s); the run is at step {self.k}."
            )
        if feedback_on is not None:
            self._feedback_on = bool(feedback_on)
        self.model = model
        if self.k == 0:
            self._segments = [Segment(0, model, self._feedback_on)]
            self._terms_size = None
            self._setup(model)
            self._pieces = {k: [v] for k, v in self._first_rows().items()}
            return
        self._segments.append(Segment(self.k, model, self._feedback_on))
        self._setup(model)
        if self._state is not None:
            integ, system = self._phases.integ, model.nervous_system
            I_k = jnp.asarray(self._rows(self.k, 0)[0])
            gates = integ.gates(self._state.neural)
            neural = init_neural(
                integ, system, self._phases.ops, self._state.neural[0], self._last_s, I_k, gates
            )
            self._state = self._state._replace(neural=neural)

    def set_feedback(self, on: bool) -> None:
        """Feedback on or off from grid step :attr:`k` on."""
        if self._fb is None or not self._fb.enabled:
            raise ModwormError("this model has no proprioceptive feedback to switch.")
        self.set_model(self.model, feedback_on=on)

    @property
    def feedback_on(self) -> bool:
        return self._feedback_on and self._fb is not None and self._fb.enabled

    @property
    def segments(self) -> list[Segment]:
        """The segments so far: where the model or the feedback changed."""
        return list(self._segments)

    @property
    def t_s(self) -> float:
        """Simulated time of the current state (s)."""
        return self.k * self.dt_s

    # ------------------------------------------------------------------ stepping
    def _start(self) -> dict[str, np.ndarray]:
        """The start-up phase (one chunk of ``n_startup`` steps at finer substeps)."""
        integ, system, ph = self._phases.integ, self.model.nervous_system, self._phases
        I0 = jnp.asarray(self._rows(0, 0)[0])
        V0, s0, y0 = jnp.asarray(self._V0), jnp.asarray(self._s0), jnp.asarray(self._y0)
        if self.n_startup == 0:
            neural = init_neural(integ, system, ph.ops, V0, s0, I0)
            self._state = first_state(self._loop, neural, y0)
            return {}
        state = first_state(self._loop, init_neural(integ, system, ph.fops, V0, s0, I0), y0)
        lp = self._loop._replace(neural_integrator=integ, neural_ops=ph.fops)
        state, out = loop_chunk(lp, state, self._inputs(0, self.n_startup))
        out = {k: np.asarray(v)[: self.n_startup] for k, v in out.items()}
        if first_nonfinite(out) is None:
            s_last = jnp.asarray(out["s"][-1])
            gates = integ.gates(state.neural)
            I_k = jnp.asarray(self._rows(self.n_startup, 0)[0])
            neural = init_neural(integ, system, ph.ops, state.neural[0], s_last, I_k, gates)
            self._state = state._replace(neural=neural)
        return out

    @single_threaded_blas
    def advance(self, n_steps: int | None = None) -> dict[str, np.ndarray]:
        """Advance ``n_steps`` grid steps (default one chunk; the first call runs the
        start-up phase, ``n_startup`` steps, whatever is asked). Returns the new rows
        (``V``, ``s``, ``Vth``, ``body`` at the end of each step; ``muscle_force``,
        ``V_E`` at its start); after a blow-up, the rows before it, and
        :attr:`failure` is set (no further steps)."""
        if self.failure is not None:
            raise ModwormError(
                f"this run blew up at t = {self.failure_time_s:.4f} s in "
                f"{self.failure_where}; reset it (a new LiveLoop)."
            )
        if self.k == 0:
            out, length = self._start(), self.n_startup  # sets the state unless it blew up
            bad = first_nonfinite(out)
        else:
            length = self.chunk_len if n_steps is None else int(n_steps)
            if length < 1:
                raise ModwormError(f"advance: n_steps must be >= 1; got {n_steps!r}.")
            lp = self._loop._replace(neural_integrator=self._phases.integ)
            state, out = loop_chunk(lp, self._state, self._inputs(self.k, length))
            out = {k: np.asarray(v)[:length] for k, v in out.items()}
            bad = first_nonfinite(out)
            if bad is None:
                self._state = state
        if bad is not None:
            row, label = bad
            out = {k: v[:row] for k, v in out.items()}
            self.failure = (self.k + row, label)
            length = row
        if out:
            self._last_s = jnp.asarray(out["s"][-1]) if length else self._last_s
            for k, v in out.items():
                self._pieces.setdefault(k, []).append(v)
        self.k += length
        return out

    @property
    def failure_time_s(self) -> float:
        """Grid time (s) of the step where the run went bad (NaN if it did not)."""
        return float("nan") if self.failure is None else (self.failure[0] + 1) * self.dt_s

    @property
    def failure_where(self) -> str:
        """Where the run went bad (``"V[AVAL]"``, ``"the body (phi[7])"``), or ``""``."""
        return "" if self.failure is None else failure_place(self.failure[1], self.neurons)

    # ------------------------------------------------------------------ the result
    def last_rows(self) -> dict[str, np.ndarray]:
        """The newest row of each output (``V``, ``s``, ``Vth``, ``body``: the current
        state), each of shape ``(1, …)``."""
        return {k: v[-1][-1:] for k, v in self._pieces.items() if v and len(v[-1])}

    def arrays(self) -> dict[str, np.ndarray]:
        """Every row so far, joined (``V``, ``s``, ``Vth``, ``body``: k + 1 rows)."""
        return {k: np.concatenate(v, axis=0) for k, v in self._pieces.items()}

    @single_threaded_blas
    def dataset(self, *, extra_config: dict | None = None) -> xr.Dataset:
        """The run so far as the Dataset :func:`~modworm.engine.simulate_model` returns."""
        if self.k < 1:
            raise ModwormError("the live run has no steps yet; advance it first.")
        duration = (self.k + 1) * self.dt_s
        plan = plan_run(self.neurons, duration_s=duration, dt_s=self.dt_s,
                        stimulus=self.stimulus, closed_loop=True)  # fmt: skip
        arrays = self.arrays()
        first = self._segments[0].model
        fb_steps = self._feedback()[0]
        config = loop_config(first, plan, (self._nint, self._bint), fb_steps, True, self.seed)
        config["segments"] = [
            {"start_step": s.start_step, "feedback_on": s.feedback_on,
             "model": s.model.config()} for s in self._segments
        ]  # fmt: skip
        config.update(extra_config or {})
        dV_end = arrays["V"][-1] - arrays["Vth"][-1]
        F_end = np.asarray(last_forces(self.model.muscles, jnp.asarray(dV_end)))
        status = "success"
        if self.failure is not None:
            status = f"blew up at t = {self.failure_time_s:.4f} s in {self.failure_where}"
        return loop_dataset(self.model, plan, arrays, config=config, status=status,
                            forces_at_end=F_end)  # fmt: skip


@single_threaded_blas
def simulate_segments(
    segments: Sequence[Segment],
    *,
    duration_s: float,
    dt_s: float = 0.01,
    stimulus=None,
    seed: int = 0,
    V0=None,
    s0=None,
    body0=None,
    chunk_s: float = 1.0,
    progress: Callable[[float, float], None] | None = None,
    blowup_path=None,
    throw: bool = True,
) -> xr.Dataset:
    """A closed loop whose model changes at given grid steps (``segments``, the first at
    step 0), run by :class:`LiveLoop`: the run a live session with those changes makes,
    bit for bit. Arguments as :func:`~modworm.engine.simulate_model`."""
    segs = sorted(segments, key=lambda s: s.start_step)
    if not segs or segs[0].start_step != 0:
        raise ModwormError("simulate_segments: the first segment must start at step 0.")
    T = int(round(duration_s / dt_s))
    live = LiveLoop(segs[0].model, dt_s=dt_s, stimulus=stimulus, seed=seed, chunk_s=chunk_s,
                    V0=V0, s0=s0, body0=body0, feedback_on=segs[0].feedback_on)  # fmt: skip
    bounds = [s.start_step for s in segs[1:]] + [T - 1]
    if any(0 < b < live.n_startup for b in bounds[:-1]):
        raise ModwormError(
            f"timed events apply at t = 0 or after the start-up phase ({STARTUP_S:g} s)."
        )
    if progress is not None:
        progress(0.0, (T - 1) * dt_s)
    for seg, end in zip([None, *segs[1:]], bounds, strict=True):
        if seg is not None:
            live.set_model(seg.model, feedback_on=seg.feedback_on)
        while live.k < end and live.failure is None:
            live.advance(min(live.chunk_len, end - live.k))
            if progress is not None:
                progress(live.k * dt_s, (T - 1) * dt_s)
        if live.failure is not None:
            break
    ds = live.dataset()
    if live.failure is not None:
        plan = plan_run(live.neurons, duration_s=duration_s, dt_s=dt_s, stimulus=stimulus)
        report_failure(ds, live.failure, plan, where=live.failure_where,
                       time_s=live.failure_time_s, blowup_path=blowup_path, throw=throw,
                       hint="Check the events, stimulus and body parameters.")  # fmt: skip
    return ds
