"""Sinusoidally modulated current."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._validate import check_float, check_names, to_float, to_names

__all__ = ["Periodic"]


class Periodic(AbstractStimulus):
    r"""A current :math:`A\,(1 + d \sin(2\pi t / p + \varphi))`.

    Parameters
    ----------
    neurons:
        Stimulated neuron names.
    amplitude_pA:
        Mean level :math:`A` (pA), one value or one per neuron.
    relative_depth:
        Modulation depth :math:`d` (dimensionless; 1 swings between 0 and 2A).
    period_s:
        Period :math:`p` (s), > 0.
    phase_rad:
        Phase :math:`\varphi` (rad) at t = 0; default 0.

    Notes
    -----
    The periodic protocol of the paper (docs/equations.md §3, ``1 + a sin(2πt/p)``).
    """

    neurons: tuple[str, ...] = eqx.field(static=True, converter=to_names)
    amplitude_pA: ArrayLike = eqx.field(converter=to_float)
    relative_depth: ArrayLike = eqx.field(converter=to_float)
    period_s: ArrayLike = eqx.field(converter=to_float)
    phase_rad: ArrayLike = eqx.field(default=0.0, converter=to_float)

    def __check_init__(self) -> None:
        k = len(self.neurons) if isinstance(self.neurons, tuple) else None
        check_names("Periodic", self.neurons)
        check_float("Periodic", "amplitude_pA", self.amplitude_pA, n=k)
        check_float("Periodic", "relative_depth", self.relative_depth, n=k)
        check_float("Periodic", "period_s", self.period_s, positive=True)
        check_float("Periodic", "phase_rad", self.phase_rad, n=k)

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)
        k = len(self.neurons)
        amp = jnp.broadcast_to(jnp.asarray(self.amplitude_pA, dtype=float), (k,))
        depth = jnp.broadcast_to(jnp.asarray(self.relative_depth, dtype=float), (k,))
        phase = jnp.broadcast_to(jnp.asarray(self.phase_rad, dtype=float), (k,))
        return amp * (1.0 + depth * jnp.sin(2.0 * jnp.pi * t / self.period_s + phase))
