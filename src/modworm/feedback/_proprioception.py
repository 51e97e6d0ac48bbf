"""Delayed proprioceptive feedback (module vii): docs/equations.md §6, paper Eqs. 25, 27, 33."""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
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

__all__ = [
    "FeedbackSteps",
    "ProprioceptiveFeedback",
    "accepted_grid_steps",
    "feedback_projection",
    "grid_step_advice",
]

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


def _fraction(t: float) -> Fraction:
    """``t`` as the decimal it was written as (0.6 -> 3/5, not the binary float)."""
    return Fraction(repr(float(t))).limit_denominator(10**12)


#: Mantissas (× 1/100) of the round grid steps offered as examples.
_ROUND = (10, 12, 15, 20, 25, 30, 40, 50, 60, 75, 80)


def accepted_grid_steps(
    times_s: Sequence[float], max_dt_s: float, n: int = 5
) -> tuple[float | None, int, list[float]]:
    """The grid steps ``dt <= max_dt_s`` that divide every one of ``times_s`` into whole
    steps: ``dt = unit / k`` for a whole ``k >= k_min``, ``unit`` the largest step that
    divides them all (their common divisor, read as decimals).

    Returns ``(unit, k_min, examples)``: ``examples`` are the ``n`` largest such steps
    that are round (0.01, 0.008, 0.0075, 0.005; else the largest ones).
    ``unit`` is ``None`` when all ``times_s`` are 0 (any step divides them).
    """
    top = _fraction(max_dt_s)
    fracs = [_fraction(t) for t in times_s if t > 0]
    if fracs:
        num = math.lcm(*(f.denominator for f in fracs))
        unit = Fraction(math.gcd(*(int(f * num) for f in fracs)), num)
        k_min = max(1, math.ceil(unit / top))
    else:
        unit, k_min = None, 1
    # round values (1, 1.2, 1.5, 2, 2.5, 3, 4, 5, 6, 7.5, 8 × 10^e), five decades down
    e_top = math.floor(math.log10(max_dt_s)) + 1
    cands = sorted(
        {Fraction(m, 100) * Fraction(10) ** e for m in _ROUND for e in range(e_top - 5, e_top + 1)},
        reverse=True,
    )
    ok = [c for c in cands if c <= top and (unit is None or (unit / c).denominator == 1)]
    examples = [float(c) for c in ok[:n]]
    if len(examples) < n and unit is not None:  # e.g. a delay of 1/3 s: unit / k itself
        more = (float(unit / k) for k in range(k_min, k_min + n))
        examples = sorted({*examples, *more}, reverse=True)[:n]
    return (None if unit is None else float(unit)), k_min, examples


def grid_step_advice(delay_s: float | None, duration_s: float | None = None) -> str:
    """Which ``dt_s`` the closed loop accepts with this feedback delay and run length:
    at most the default body integrator's longest grid step, and a divisor of both."""
    from modworm.body import MAX_SUBSTEP_S, default_integrator

    body = default_integrator()
    top = body.max_grid_step_s()
    times = [t for t in (delay_s, duration_s) if t is not None]
    unit, k_min, ex = accepted_grid_steps(times, top)
    what = " and ".join(
        x
        for x in (
            f"the feedback delay ({delay_s:g} s)" if delay_s else "",
            f"the run ({duration_s:g} s)" if duration_s else "",
        )
        if x
    )
    listed = ", ".join(f"{v:.6g}" for v in ex[:-1]) + f" or {ex[-1]:.6g} s"
    rule = f"dt_s = {unit:.6g} s / k for a whole k >= {k_min}, e.g. " if unit else "e.g. "
    return (
        f"The closed loop accepts a dt_s of at most {top:g} s (its body integrator takes "
        f"{body.n_substeps} substeps per grid step and is stable for substeps up to "
        f"{1e3 * MAX_SUBSTEP_S:g} ms; docs/body.md)"
        + (f" that divides {what} into whole steps" if what else "")
        + f": {rule}{listed} (the default is 0.01 s)."
    )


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

    (docs/equations.md §6; paper Eq. 33 with Eq. 25 applied to the muscle input ``M ΔV``;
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

    def steps(self, dt_s: float, *, duration_s: float | None = None) -> FeedbackSteps:
        """``(start_step, delay_steps)`` on a grid of step ``dt_s``.

        The delay must be a whole number of steps (within 1e-9 of one): it is
        ``round(delay_s / dt_s)``. The start is ``round(start_s / dt_s)`` when that is a
        whole number, else the first step after ``start_s``. ``duration_s`` (optional,
        the run's length) only makes the error message's list of accepted steps divide
        the run as well.

        Raises
        ------
        ModwormError
            If ``dt_s`` is not > 0, or the delay is not a whole number of steps; the
            message lists the steps the closed loop accepts (:func:`grid_step_advice`).
        """
        dt = _check_time("ProprioceptiveFeedback.steps", "dt_s", dt_s, positive=True)
        d = self.delay_s / dt
        delay = round(d)
        if abs(d - delay) > _WHOLE_STEP_TOL * max(1.0, abs(d)):
            from modworm.body import default_integrator

            keep = ""
            lo, hi = math.floor(d) * dt, math.ceil(d) * dt
            if dt <= default_integrator().max_grid_step_s() * (1 + _WHOLE_STEP_TOL):
                delays = " or ".join(f"{v:.6g}" for v in (lo, hi) if v > 0)
                keep = f" Or keep dt_s and use delay_s = {delays} s."
            raise ModwormError(
                f"ProprioceptiveFeedback: delay_s = {self.delay_s!r} s is not a whole number of "
                f"grid steps of dt_s = {dt_s!r} s ({d:.6g} steps); the delay is applied in whole "
                f"steps. {grid_step_advice(self.delay_s, duration_s)}{keep}"
            )
        s = self.start_s / dt
        start = round(s)
        if abs(s - start) > _WHOLE_STEP_TOL * max(1.0, abs(s)):
            start = math.ceil(s)
        return FeedbackSteps(start_step=int(start), delay_steps=int(delay))

    def validate(self, duration_s: float, dt_s: float) -> FeedbackSteps:
        """:meth:`steps`, also refusing a delay longer than the run (``duration_s``)."""
        duration = _check_time("ProprioceptiveFeedback.validate", "duration_s", duration_s)
        steps = self.steps(dt_s, duration_s=duration)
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
