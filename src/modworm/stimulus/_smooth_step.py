"""Smooth (tanh) switch between two current levels."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._validate import check_float, check_names, to_float, to_names

__all__ = ["SmoothStep"]


class SmoothStep(AbstractStimulus):
    r"""A smooth switch from ``before_pA`` to ``after_pA`` at ``t_switch_s``.

    Parameters
    ----------
    neurons:
        Stimulated neuron names.
    before_pA, after_pA:
        Levels :math:`a` and :math:`b` (pA) long before and long after the switch
        (one value or one per neuron).
    t_switch_s:
        Switch time :math:`t_s` (s), where the current is half-way.
    rate_s:
        Time scale :math:`r` (s) of the switch, > 0 (smaller is sharper).

    Notes
    -----
    docs/equations.md §3 (Table S1 of the paper):

    .. math::

        I(t) = a\left(\tfrac12 - \tfrac12\tanh\tfrac{t - t_s}{r}\right)
             + b\left(\tfrac12 + \tfrac12\tanh\tfrac{t - t_s}{r}\right)
    """

    neurons: tuple[str, ...] = eqx.field(static=True, converter=to_names)
    before_pA: ArrayLike = eqx.field(converter=to_float)
    after_pA: ArrayLike = eqx.field(converter=to_float)
    t_switch_s: ArrayLike = eqx.field(converter=to_float)
    rate_s: ArrayLike = eqx.field(converter=to_float)

    def __check_init__(self) -> None:
        k = len(self.neurons) if isinstance(self.neurons, tuple) else None
        check_names("SmoothStep", self.neurons)
        check_float("SmoothStep", "before_pA", self.before_pA, n=k)
        check_float("SmoothStep", "after_pA", self.after_pA, n=k)
        check_float("SmoothStep", "t_switch_s", self.t_switch_s)
        check_float("SmoothStep", "rate_s", self.rate_s, positive=True)

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)
        k = len(self.neurons)
        a = jnp.broadcast_to(jnp.asarray(self.before_pA, dtype=float), (k,))
        b = jnp.broadcast_to(jnp.asarray(self.after_pA, dtype=float), (k,))
        # 1/2 -+ tanh(x)/2 = sigmoid(-+2x), without the cancellation of the tanh form
        x = 2.0 * (t - self.t_switch_s) / self.rate_s
        return a * jax.nn.sigmoid(-x) + b * jax.nn.sigmoid(x)
