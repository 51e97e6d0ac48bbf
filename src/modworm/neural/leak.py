"""Leak current (module i): docs/equations.md §2, Eq. 1, term ``G_c (V_i - E_c)``."""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from modworm.neural._abstract import AbstractLinearCurrent

__all__ = ["LeakCurrent"]


class LeakCurrent(AbstractLinearCurrent):
    r"""Passive leak of every neuron.

    Notes
    -----
    .. math:: I^{leak}_i = G_{c,i} (V_i - E_{c,i})

    (docs/equations.md §2, Eq. 1), with ``conductance_nS`` = :math:`G_c` (base 0.01 nS) and
    ``reversal_mV`` = :math:`E_c` (base -35 mV), one value per neuron.
    """

    conductance_nS: Float[Array, " n"]
    reversal_mV: Float[Array, " n"]

    def __check_init__(self):
        if jnp.shape(self.conductance_nS) != jnp.shape(self.reversal_mV):
            raise ValueError(
                "LeakCurrent: conductance_nS and reversal_mV must have the same shape; got "
                f"{jnp.shape(self.conductance_nS)} and {jnp.shape(self.reversal_mV)}."
            )

    def current_pA(self, V_mV):
        return self.conductance_nS * (V_mV - self.reversal_mV)

    def matrix_nS(self):
        return None

    def diagonal_nS(self):
        return self.conductance_nS

    def offset_pA(self):
        return self.conductance_nS * self.reversal_mV
