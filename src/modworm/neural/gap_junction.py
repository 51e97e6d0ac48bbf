"""Gap junctions (module ii): docs/equations.md §2, Eq. 2."""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

from modworm.neural._abstract import AbstractLinearCurrent

__all__ = ["GapJunctions"]


class GapJunctions(AbstractLinearCurrent):
    r"""Electrical coupling through gap junctions.

    Notes
    -----
    .. math:: I^{gap}_i = \sum_j W^g_{ij} (V_i - V_j) = (L V)_i,
              \quad L = \mathrm{diag}(\textstyle\sum_j W^g_{ij}) - W^g

    (docs/equations.md §2, Eq. 2) with ``weights_nS[i, j]`` = :math:`W^g_{ij} = g_{gap}\,
    \mathrm{gap}[i, j]` (symmetric; self-junctions contribute nothing). The current is
    antisymmetric between partners and conserves charge: :math:`\sum_i I^{gap}_i = 0`.
    """

    weights_nS: Float[Array, "n n"]

    def __check_init__(self):
        s = jnp.shape(self.weights_nS)
        if len(s) != 2 or s[0] != s[1]:
            raise ValueError(f"GapJunctions.weights_nS must be square (n, n); got shape {s}.")

    def current_pA(self, V_mV):
        return self.weights_nS.sum(axis=1) * V_mV - self.weights_nS @ V_mV

    def matrix_nS(self):
        return jnp.diag(self.weights_nS.sum(axis=1)) - self.weights_nS

    def diagonal_nS(self):
        return jnp.zeros(self.weights_nS.shape[0], dtype=self.weights_nS.dtype)

    def offset_pA(self):
        return jnp.zeros(self.weights_nS.shape[0], dtype=self.weights_nS.dtype)
