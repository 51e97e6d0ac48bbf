"""Delayed proprioceptive feedback (module vii): MODEL.md §6, paper Eqs. 25, 27, 33."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from modworm._errors import ModwormError
from modworm._jax import ensure_x64
from modworm.feedback._delay import DelayBuffer
from modworm.muscle._map import MuscleMap, pinv_weights

__all__ = ["FeedbackSteps", "ProprioceptiveFeedback", "feedback_projection"]

_WHOLE_STEP_TOL = 1e-9


class FeedbackSteps(NamedTuple):
    """Feedback timing in grid steps (see :meth:`ProprioceptiveFeedback.steps`)."""

    start_step: int
    delay_steps: int


def _check_time(owner: str, name: str, value: Any, *, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModwormError(f"{owner}: {name} must be a number of seconds; got {value!r}.") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        bound = "> 0" if positive else ">= 0"
        raise ModwormError(f"{owner}: {name} must be finite and {bound} s; got {value!r}.")
    return v


def _map_weights(muscle_map: MuscleMap | Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(muscle_map, MuscleMap):
        return muscle_map.weights, muscle_map.pinv()
    w = np.asarray(muscle_map, dtype=np.float64)
    if w.ndim != 2 or w.shape[0] != 96 or not np.isfinite(w).all():
        raise ModwormError(
            "ProprioceptiveFeedback: the muscle map must be a MuscleMap or a finite (96, n) "
            f"array; got shape {w.shape}."
        )
    return w, pinv_weights(w)


def feedback_projection(muscle_map: MuscleMap | Any) -> np.ndarray:
    """``M⁺ M`` (n × n): the orthogonal projection onto the row space of ``M``."""
    w, p = _map_weights(muscle_map)
    out = p @ w
    out.setflags(write=False)
    return out


class ProprioceptiveFeedback(eqx.Module):
    r"""Delayed proprioceptive feedback: a superposed voltage from past muscle input.

    Parameters
    ----------
    muscle_map : MuscleMap or array_like (96, n), optional
        The map ``M`` of the muscle module (columns in the nervous system's order; use
        :meth:`MuscleMap.reorder`). Needed by :meth:`voltage`; may be omitted for a
        disabled feedback or to use only :meth:`steps`/:meth:`operator`.
    gain : float
        α, dimensionless, default 1.
    delay_s : float
        :math:`t_d` (s), default 0.6 (the reference runs; the paper finds ≈ 0.5 s closest
        to experiment).
    start_s : float
        :math:`t_{init}` (s), default 1.18: feedback acts from the first grid time
        :math:`t_k \ge t_{init}`.
    enabled : bool
        ``False`` makes :meth:`voltage` and :meth:`delayed_voltage` return zeros.

    Notes
    -----
    .. math::
        V_E(t_k) = \alpha\, M^+ M\, \Delta V(t_k - t_d) \quad (t_k \ge t_{init}),
        \qquad V^{sp} = V + V_E

    (MODEL.md §6; paper Eq. 33 with Eq. 25 applied to the muscle input ``M ΔV``;
    Eq. 27 superposes it on every current and on the synaptic activity). ``M⁺`` is the
    Moore–Penrose pseudo-inverse (:meth:`MuscleMap.pinv`), so ``M⁺ M`` projects ΔV onto
    the part of the neural state that the muscles see. Times become whole grid steps
    with ``round`` (1.18 s / 0.01 s → 118, 0.6 s → 60), so feedback first acts at step
    118 with ΔV of step 58. Engine use, in the scan over steps k::

        buf = fb.init_buffer(n, dt_s)                    # before the scan
        buf = buf.push(dV_k)                             # at step k
        V_E = fb.delayed_voltage(k, buf, dt_s)
    """

    projection: Float[Array, "n n"] | None
    gain: Float[Array, ""]
    delay_s: float = eqx.field(static=True)
    start_s: float = eqx.field(static=True)
    enabled: bool = eqx.field(static=True)

    def __init__(
        self,
        muscle_map: MuscleMap | Any | None = None,
        *,
        gain: float | Any = 1.0,
        delay_s: float = 0.6,
        start_s: float = 1.18,
        enabled: bool = True,
    ):
        ensure_x64()
        owner = "ProprioceptiveFeedback"
        self.delay_s = _check_time(owner, "delay_s", delay_s)
        self.start_s = _check_time(owner, "start_s", start_s)
        if not isinstance(enabled, bool):
            raise ModwormError(f"{owner}: enabled must be True or False; got {enabled!r}.")
        self.enabled = enabled
        if not isinstance(gain, jax.Array):
            g = np.asarray(gain, dtype=np.float64)
            if g.shape != () or not np.isfinite(g):
                raise ModwormError(
                    f"{owner}: gain must be a finite number (default 1); got {gain!r}."
                )
            gain = g
        self.gain = gain
        self.projection = None if muscle_map is None else feedback_projection(muscle_map)

    # --- timing --------------------------------------------------------------------------

    def steps(self, dt_s: float) -> FeedbackSteps:
        """``(start_step, delay_steps)`` on a grid of step ``dt_s``.

        The delay must be a whole number of steps (within 1e-9 of one): it is
        ``round(delay_s / dt_s)``. The start is ``round(start_s / dt_s)`` when that is a
        whole number, else the first step after ``start_s``.

        Raises
        ------
        ModwormError
            If ``dt_s`` is not > 0, or the delay is not a whole number of steps.
        """
        dt = _check_time("ProprioceptiveFeedback.steps", "dt_s", dt_s, positive=True)
        d = self.delay_s / dt
        delay = round(d)
        if abs(d - delay) > _WHOLE_STEP_TOL * max(1.0, abs(d)):
            lo, hi = math.floor(d) * dt, math.ceil(d) * dt
            raise ModwormError(
                f"ProprioceptiveFeedback: delay_s = {self.delay_s!r} s is not a whole number of "
                f"grid steps of dt_s = {dt_s!r} s ({d:.6g} steps); the delay is applied in whole "
                f"steps. Use delay_s = {lo:.6g} or {hi:.6g} s, or a dt_s that divides it."
            )
        s = self.start_s / dt
        start = round(s)
        if abs(s - start) > _WHOLE_STEP_TOL * max(1.0, abs(s)):
            start = math.ceil(s)
        return FeedbackSteps(start_step=int(start), delay_steps=int(delay))

    def validate(self, duration_s: float, dt_s: float) -> FeedbackSteps:
        """:meth:`steps`, also refusing a delay longer than the run (``duration_s``)."""
        steps = self.steps(dt_s)
        duration = _check_time("ProprioceptiveFeedback.validate", "duration_s", duration_s)
        if self.enabled and self.delay_s > duration:
            raise ModwormError(
                f"ProprioceptiveFeedback: delay_s = {self.delay_s!r} s is longer than the run "
                f"({duration!r} s), so the feedback would never see the run's own activity. "
                "Shorten the delay, lengthen the run, or pass enabled=False."
            )
        return steps

    # --- operator and voltage ---------------------------------------------------------------

    def operator(self, muscle_map: MuscleMap | Any | None = None) -> Float[Array, "n n"]:
        """``α M⁺ M`` (n × n) for ``muscle_map``, or for the map given at construction."""
        if muscle_map is not None:
            P = feedback_projection(muscle_map)
        elif self.projection is not None:
            P = self.projection
        else:
            raise ModwormError(
                "ProprioceptiveFeedback.operator: no muscle map; pass one "
                "(ProprioceptiveFeedback(muscle_map, ...) or .operator(muscle_map))."
            )
        return self.gain * P

    def voltage(self, dV_delayed_mV: Float[Array, "... n"]) -> Float[Array, "... n"]:
        """``V_E = α M⁺ M ΔV(t - t_d)`` (mV); zeros when disabled. No start gating here."""
        dV = jnp.asarray(dV_delayed_mV)
        if not self.enabled:
            return jnp.zeros_like(dV)
        if self.projection is None:
            raise ModwormError(
                "ProprioceptiveFeedback.voltage: built without a muscle map; pass it: "
                "ProprioceptiveFeedback(muscle_map, ...)."
            )
        return self.gain * jnp.einsum("ij,...j->...i", self.projection, dV)

    def init_buffer(self, n: int, dt_s: float) -> DelayBuffer:
        """A :class:`DelayBuffer` of ``delay_steps + 1`` slots for ΔV of ``n`` neurons."""
        return DelayBuffer.init(self.steps(dt_s).delay_steps + 1, n)

    def delayed_voltage(
        self, step: int | Int[Array, ""], buffer: DelayBuffer, dt_s: float
    ) -> Float[Array, " n"]:
        """``V_E`` at grid step ``step``: :meth:`voltage` of ΔV from ``delay_steps`` pushes
        ago, or zeros before ``start_step``. Push ΔV of ``step`` before calling."""
        start, delay = self.steps(dt_s)
        V_E = self.voltage(buffer.read(delay))
        return jnp.where(jnp.asarray(step) >= start, V_E, jnp.zeros_like(V_E))
