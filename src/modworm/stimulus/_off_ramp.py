"""Smooth off-ramp pulse: on at t = 0, fading to zero (the touch presets)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._validate import check_float, check_names, to_float, to_names

__all__ = ["OffRampPulse"]


class OffRampPulse(AbstractStimulus):
    r"""A current that starts at ``amplitude_pA`` and ramps smoothly to zero.

    Parameters
    ----------
    neurons:
        Stimulated neuron names.
    amplitude_pA:
        Initial level :math:`A` (pA), one value or one per neuron.
    t_off_s:
        Time :math:`t_{off}` (s) at which the current has fallen to :math:`A/2`.
    rate_s:
        Time scale :math:`r` (s) of the fall, > 0.

    Notes
    -----
    A :class:`SmoothStep` from :math:`A` to 0 (docs/equations.md §3):

    .. math::

        I(t) = A\left(\tfrac12 - \tfrac12\tanh\frac{t - t_{off}}{r}\right)
             = \frac{A}{1 + e^{2 (t - t_{off}) / r}}

    This is the form of the four touch presets of the reference implementation
    (see :func:`~modworm.stimulus.preset`).
    """

    neurons: tuple[str, ...] = eqx.field(static=True, converter=to_names)
    amplitude_pA: ArrayLike = eqx.field(converter=to_float)
    t_off_s: ArrayLike = eqx.field(converter=to_float)
    rate_s: ArrayLike = eqx.field(converter=to_float)

    def __check_init__(self) -> None:
        check_names("OffRampPulse", self.neurons)
        check_float("OffRampPulse", "amplitude_pA", self.amplitude_pA, n=len(self.neurons))
        check_float("OffRampPulse", "t_off_s", self.t_off_s)
        check_float("OffRampPulse", "rate_s", self.rate_s, positive=True)

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)
        amp = jnp.broadcast_to(jnp.asarray(self.amplitude_pA, dtype=float), (len(self.neurons),))
        # 1/2 - tanh(x)/2 = sigmoid(-2x), without the cancellation of the tanh form
        return amp * jax.nn.sigmoid(-2.0 * (t - self.t_off_s) / self.rate_s)
