"""The compiled step of every loop (docs/equations.md §6): one chunk of grid steps as a
``lax.scan``.

At each grid time ``t_k`` of the closed loop:

1. ``Vth(t_k)`` from the input; ``ΔV(t_k) = V(t_k) − Vth(t_k)`` with ``V(t_k)`` the state
   at the start of the step;
2. muscle forces from ``ΔV(t_k)`` (held constant over ``[t_k, t_{k+1}]`` for the body);
3. the feedback voltage ``V_E(t_k) = α M⁺ M ΔV(t_k − t_d)`` for ``k ≥ k_init`` (held for
   the nervous system), plus any external superposed voltage (inverse integration, §7);
4. both systems advance one ``dt``.

The nervous system alone (:func:`modworm.engine.simulate_neural`) is the same scan with
steps 2, 3 and the body left out (a :class:`Loop` without muscles).

The past ``ΔV`` live in a ring buffer in the scan state. The whole loop is one
jit-compiled :func:`jax.lax.scan` per chunk of grid steps, so it can be batched
(``vmap``, :mod:`modworm.engine.batch`) and differentiated (``grad``,
:mod:`modworm.engine.differentiable`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

__all__ = ["ChunkInputs", "Loop", "LoopState", "loop_chunk", "masked_scan"]


class LoopState(NamedTuple):
    """The state a chunk carries from one grid step to the next.

    ``neural``: the neural integrator's state (``neural[0]`` is ``V``); ``muscle``: the
    muscle module's state; ``body``: the body state (52: x1, y1, 24 angles, their 26
    velocities); ``delay``: the past ``ΔV`` (:class:`modworm.feedback.DelayBuffer`).
    A run of the nervous system alone has ``None`` for the last three.
    """

    neural: Any
    muscle: Any = None
    body: Any = None
    delay: Any = None


class Loop(NamedTuple):
    """What a chunk steps: the systems and their integrators (the model side of a chunk).

    ``muscles=None``: the nervous system alone (no muscles, feedback or body).
    ``feedback_matrix`` is ``α M⁺ M`` or ``None`` (feedback off);
    ``feedback_steps = (start_step, delay_steps)`` and ``dt_s`` are Python numbers (part
    of the compiled program). ``gates``: also output the channel gates (flattened,
    :meth:`~modworm.neural.NervousSystem.flat_gates`).
    """

    neural_integrator: Any
    system: Any
    neural_ops: Any
    dt_s: float
    muscles: Any = None
    body_integrator: Any = None
    body_state: Any = None
    feedback_matrix: Any = None
    feedback_steps: tuple[int, int] = (0, 0)
    include_body: bool = False
    gates: bool = False


class ChunkInputs(NamedTuple):
    """The inputs of one chunk of ``L`` grid steps starting at grid step ``k0``.

    ``I_rows`` (L + 1, n): the external current at steps ``k0 … k0 + L``. ``V_E``: the
    superposed voltage, (L, n) rows (one per step) or one 0-d value for every step (the
    nervous system alone: no ``K V_E`` product per step). ``F_rows`` (L, 48): forces added
    to the muscle forces (``None`` without muscles). ``n_valid`` (an integer array,
    optional): only the first ``n_valid`` steps advance; the state is returned after
    them and the later rows of the outputs are zeros. The drivers use it to run the
    start-up phase as a chunk of the same length as the others, i.e. in the same
    compiled program.
    """

    I_rows: Any
    V_E: Any
    F_rows: Any = None
    k0: Any = None
    n_valid: Any = None


@eqx.filter_jit
def loop_chunk(loop: Loop, state: LoopState, inputs: ChunkInputs):
    """Advance ``len(inputs.I_rows) − 1`` grid steps; returns ``(state, outputs)``.

    Outputs, one row per step: ``V``, ``s`` and ``Vth`` at its end; with muscles also
    ``muscle_force`` and ``V_E`` (applied over the step), and ``body`` (at its end) when
    ``loop.include_body``; ``gates`` when ``loop.gates``.
    """
    integ, system, ops = loop.neural_integrator, loop.system, loop.neural_ops
    start_step, delay_steps = loop.feedback_steps
    I_rows = inputs.I_rows
    per_step_VE = jnp.ndim(inputs.V_E) > 0
    Vth_rows = integ.resting_potentials(ops, I_rows)

    def step(c: LoopState, i):
        I_a, I_b = I_rows[i], I_rows[i + 1]
        Vth_a, Vth_b = Vth_rows[i], Vth_rows[i + 1]
        mstate, y, buf = c.muscle, c.body, c.delay
        V_E = inputs.V_E[i] if per_step_VE else inputs.V_E
        if loop.muscles is not None:
            dV = c.neural[0] - Vth_a
            mstate, forces = loop.muscles.step(c.muscle, dV, loop.dt_s)
            forces = forces + inputs.F_rows[i]
            if loop.feedback_matrix is not None:
                buf = buf.push(dV)  # a modworm.feedback.DelayBuffer of delay_steps + 1 slots
                past = buf.read(delay_steps)
                k = inputs.k0 + i
                V_E = V_E + jnp.where(k >= start_step, loop.feedback_matrix @ past, 0.0)
        nstate, (V, s) = integ.step(system, ops, c.neural, I_a, I_b, Vth_a, Vth_b, V_E)
        out = {"V": V, "s": s, "Vth": Vth_b}
        if loop.gates:
            out["gates"] = system.flat_gates(integ.gates(nstate))
        if loop.muscles is not None:
            out["muscle_force"] = forces
            out["V_E"] = V_E
        if loop.include_body:
            y, _ = loop.body_integrator.step(loop.body_state, y, forces, loop.dt_s)
            out["body"] = y
        return LoopState(nstate, mstate, y, buf), out

    return masked_scan(step, state, I_rows.shape[0] - 1, inputs.n_valid)


def masked_scan(step, carry, length: int, n_valid):
    """``lax.scan(step, carry, arange(length))``; steps ``i >= n_valid`` leave the carry."""
    if n_valid is None:
        return jax.lax.scan(step, carry, jnp.arange(length))
    out_shape = jax.eval_shape(step, carry, jnp.asarray(0))[1]

    def skip(c, _):
        return c, jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), out_shape)

    def masked(c, i):
        return jax.lax.cond(i < n_valid, step, skip, c, i)

    return jax.lax.scan(masked, carry, jnp.arange(length))
