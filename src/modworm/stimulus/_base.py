"""The interface every stimulation protocol implements."""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm._jax import ensure_x64

if TYPE_CHECKING:
    from modworm.stimulus._combined import Combined

__all__ = ["AbstractStimulus"]


class AbstractStimulus(eqx.Module):
    """An external current ``I^ext(t)`` (pA) into a fixed set of named neurons.

    Subclasses are immutable equinox modules: parameters are array fields (they can
    be differentiated and vmapped), the neuron names are static. Protocols add with
    ``+`` (see :class:`~modworm.stimulus.Combined`); a neuron named by two protocols
    receives the sum of both currents.

    Attributes
    ----------
    neurons:
        Names of the stimulated neurons, in the column order of :meth:`current_pA`.
    """

    neurons: eqx.AbstractVar[tuple[str, ...]]

    @abc.abstractmethod
    def current_pA(self, t_s: ArrayLike) -> Array:
        """Current (pA) into each of :attr:`neurons` at times ``t_s`` (s).

        Parameters
        ----------
        t_s:
            Time(s) in seconds, a scalar or an array of any shape.

        Returns
        -------
        Array
            Shape ``t_s.shape + (len(neurons),)``: ``(len(t), k)`` for a 1-D time
            array, ``(k,)`` for a scalar time.
        """

    def __add__(self, other: AbstractStimulus) -> Combined:
        from modworm.stimulus._combined import Combined

        if not isinstance(other, AbstractStimulus):
            return NotImplemented
        return Combined((self, other))

    def __radd__(self, other: object) -> AbstractStimulus:
        # lets ``sum([a, b, c])`` work (sum starts from 0)
        if isinstance(other, int) and other == 0:
            return self
        return NotImplemented


def times_column(t_s: ArrayLike) -> Array:
    """``t_s`` as a float64 array with a trailing axis of length 1 (private helper)."""
    ensure_x64()
    return jnp.asarray(t_s, dtype=float)[..., None]
