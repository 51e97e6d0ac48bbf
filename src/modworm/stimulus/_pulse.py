"""Timed rectangular current pulses, once or repeated."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._validate import (
    check_float,
    check_names,
    concrete,
    to_float,
    to_names,
    to_optional_float,
)

__all__ = ["Impulse", "Pulse"]

#: Pulse edges are moved this much earlier (s) so that grid times computed in
#: floating point (``k * dt``) fall on the intended side of an edge.
_EDGE_TOLERANCE_S = 1e-9


class Pulse(AbstractStimulus):
    r"""Rectangular pulses of ``amplitude_pA`` starting at ``start_s``.

    Parameters
    ----------
    neurons:
        Stimulated neuron names.
    amplitude_pA:
        Current :math:`A` (pA) while a pulse is on (one value or one per neuron).
    start_s:
        Onset :math:`t_0` (s) of the first pulse.
    duration_s:
        Length :math:`D` (s) of each pulse, > 0.
    period_s:
        Repeat period :math:`P` (s), ``>= duration_s``; ``None`` (default) for a single
        pulse.
    n_pulses:
        Number of pulses when repeating; ``None`` repeats for ever.

    Notes
    -----
    .. math::

        I(t) = A \cdot [\, t \ge t_0 \;\wedge\; (t - t_0) \bmod P < D
               \;\wedge\; \lfloor (t - t_0)/P \rfloor < n \,]

    Each pulse is on over the half-open interval :math:`[t_0 + mP, t_0 + mP + D)`.
    Examples from the paper (docs/equations.md §3): ALM+AVM for 2 s at t = 6 s is
    ``Pulse(("ALML", "ALMR", "AVM"), A, start_s=6.0, duration_s=2.0)``; RIV 2.7 nA for
    3 s every 6 s is ``Pulse(("RIVL", "RIVR"), 2700.0, 0.0, 3.0, period_s=6.0)``.
    On the run's grid the current is interpolated linearly like any other input.
    """

    neurons: tuple[str, ...] = eqx.field(static=True, converter=to_names)
    amplitude_pA: ArrayLike = eqx.field(converter=to_float)
    start_s: ArrayLike = eqx.field(converter=to_float)
    duration_s: ArrayLike = eqx.field(converter=to_float)
    period_s: ArrayLike | None = eqx.field(default=None, converter=to_optional_float)
    n_pulses: int | None = eqx.field(default=None, static=True)

    def __check_init__(self) -> None:
        check_names("Pulse", self.neurons)
        check_float("Pulse", "amplitude_pA", self.amplitude_pA, n=len(self.neurons))
        check_float("Pulse", "start_s", self.start_s)
        check_float("Pulse", "duration_s", self.duration_s, positive=True)
        if self.period_s is not None:
            check_float("Pulse", "period_s", self.period_s, positive=True)
            p, d = concrete(self.period_s), concrete(self.duration_s)
            if p is not None and d is not None and float(d) > float(p):
                raise ModwormError(
                    f"`Pulse.duration_s` ({float(d)!r}) is longer than `Pulse.period_s` "
                    f"({float(p)!r}), so the pulses would overlap; give period_s >= duration_s."
                )
        if self.n_pulses is not None:
            if isinstance(self.n_pulses, bool) or not isinstance(self.n_pulses, int):
                raise ModwormError(
                    f"`Pulse.n_pulses` must be a whole number or None; got {self.n_pulses!r}."
                )
            if self.n_pulses < 1:
                raise ModwormError(f"`Pulse.n_pulses` must be >= 1; got {self.n_pulses!r}.")
            if self.period_s is None and self.n_pulses != 1:
                raise ModwormError(
                    f"`Pulse.n_pulses` is {self.n_pulses} but no `period_s` was given; "
                    "give the repeat period."
                )

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)
        amp = jnp.broadcast_to(jnp.asarray(self.amplitude_pA, dtype=float), (len(self.neurons),))
        rel = t - self.start_s + _EDGE_TOLERANCE_S
        if self.period_s is None:
            on = (rel >= 0.0) & (rel < self.duration_s)
        else:
            m = jnp.floor(rel / self.period_s)
            on = (rel >= 0.0) & (rel - m * self.period_s < self.duration_s)
            if self.n_pulses is not None:
                on = on & (m < self.n_pulses)
        return jnp.where(on, amp, 0.0)


#: Another name for :class:`Pulse` (the paper's "timed impulses").
Impulse = Pulse
