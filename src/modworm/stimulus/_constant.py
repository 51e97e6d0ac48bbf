"""Constant current into named neurons (paper SM §III; docs/stimulus.md)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._validate import check_float, check_names, to_float, to_names

__all__ = ["Constant"]


class Constant(AbstractStimulus):
    r"""A constant current, :math:`I_i(t) = A_i`.

    Parameters
    ----------
    neurons:
        Stimulated neuron names, e.g. ``("PLML", "PLMR")``.
    amplitude_pA:
        Current :math:`A` (pA): one value for all neurons or one per neuron.

    Examples
    --------
    >>> Constant(("PLML", "PLMR"), amplitude_pA=2000.0).current_pA([0.0, 1.0]).shape
    (2, 2)
    """

    neurons: tuple[str, ...] = eqx.field(static=True, converter=to_names)
    amplitude_pA: ArrayLike = eqx.field(converter=to_float)

    def __check_init__(self) -> None:
        check_names("Constant", self.neurons)
        check_float("Constant", "amplitude_pA", self.amplitude_pA, n=len(self.neurons))

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)
        amp = jnp.broadcast_to(jnp.asarray(self.amplitude_pA, dtype=float), (len(self.neurons),))
        return jnp.zeros_like(t) + amp
