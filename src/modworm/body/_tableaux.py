"""Coefficients of the Rosenbrock-W methods used by the body integrator.

Methods are data (one implementation in :mod:`._integrators`). A Rosenbrock-W method
with ``s`` stages, for an autonomous ODE ``y' = f(y)`` and any matrix ``W ≈ ∂f/∂y``,
is (Hairer & Wanner 1996, §IV.7, eq. 7.4 and §IV.7 "W-methods")

.. math::

    (I - γ h W) k_i = h f\\Big(y_0 + \\sum_{j<i} α_{ij} k_j\\Big)
                      + h W \\sum_{j<i} γ_{ij} k_j, \\qquad
    y_1 = y_0 + \\sum_i b_i k_i .

Implementations use the transformed variables ``u_i = Σ_j Γ_ij k_j`` (``Γ`` lower
triangular with diagonal ``γ``), which avoid products with ``W``:
``(I/(hγ) - W) u_i = f(y_0 + Σ_{j<i} a_ij u_j) + Σ_{j<i} (c_ij/h) u_j``,
``y_1 = y_0 + Σ m_i u_i`` with ``a = α Γ⁻¹``, ``c = diag(1/γ) - Γ⁻¹``, ``m = bᵀ Γ⁻¹``.

References
----------
Hairer E, Wanner G (1996). Solving Ordinary Differential Equations II, 2nd ed.
Springer. doi:10.1007/978-3-642-05221-7

Verwer JG, Spee EJ, Blom JG, Hundsdorfer W (1999). A second-order Rosenbrock method
applied to photochemical dispersion problems. SIAM J. Sci. Comput. 20:1456–1480.
doi:10.1137/S1064827597326651 (ROS2)

Rang J, Angermann L (2005). New Rosenbrock W-methods of order 3 for partial
differential algebraic equations of index 1. BIT Numer. Math. 45:761–787.
doi:10.1007/s10543-005-0035-y (ROS34PW2)
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

__all__ = ["ROS2_TABLEAU", "ROS34PW2_TABLEAU", "RosenbrockTableau"]


@dataclasses.dataclass(frozen=True)
class RosenbrockTableau:
    """Coefficients ``(γ, α, Γ, b)`` of a Rosenbrock-W method in standard form.

    Attributes
    ----------
    name:
        Method name.
    order:
        Order of the method for an arbitrary ``W`` (W-method order).
    gamma:
        Diagonal ``γ`` of ``Γ``.
    alpha:
        Strictly lower triangular ``α`` (tuple of rows).
    gamma_offdiag:
        Strictly lower triangular part of ``Γ`` (tuple of rows).
    b:
        Weights.
    b_embedded:
        Weights of the embedded lower-order solution (used for an error estimate).
    """

    name: str
    order: int
    gamma: float
    alpha: tuple[tuple[float, ...], ...]
    gamma_offdiag: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    b_embedded: tuple[float, ...]

    @property
    def stages(self) -> int:
        """Number of stages."""
        return len(self.b)

    @functools.cached_property
    def transformed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(a, c, m, m_embedded)`` for the transformed-variable form."""
        s = self.stages
        alpha = np.zeros((s, s))
        big_gamma = np.eye(s) * self.gamma
        for i in range(s):
            for j in range(i):
                alpha[i, j] = self.alpha[i][j]
                big_gamma[i, j] = self.gamma_offdiag[i][j]
        g_inv = np.linalg.inv(big_gamma)
        a = alpha @ g_inv
        c = np.eye(s) / self.gamma - g_inv
        m = np.asarray(self.b) @ g_inv
        m_hat = np.asarray(self.b_embedded) @ g_inv
        return a, c, m, m_hat

    def order_condition_residuals(self) -> dict[str, float]:
        """Residuals of the Rosenbrock order conditions up to order 3 (zero when met).

        With ``β_ij = α_ij + γ_ij`` (strictly lower), ``α_i = Σ_j α_ij``,
        ``β_i = Σ_j β_ij`` (Hairer & Wanner 1996, Table IV.7.1).
        """
        s = self.stages
        alpha = np.zeros((s, s))
        beta = np.zeros((s, s))
        for i in range(s):
            for j in range(i):
                alpha[i, j] = self.alpha[i][j]
                beta[i, j] = self.alpha[i][j] + self.gamma_offdiag[i][j]
        b = np.asarray(self.b)
        g = self.gamma
        a_i, b_i = alpha.sum(1), beta.sum(1)
        res = {
            "order1": b.sum() - 1.0,
            "order2": b @ b_i - (0.5 - g),
        }
        if self.order >= 3:
            res["order3a"] = b @ a_i**2 - 1.0 / 3.0
            res["order3b"] = b @ (beta @ b_i) - (1.0 / 6.0 - g + g * g)
        return res


_G2 = 1.0 + 1.0 / math.sqrt(2.0)

#: ROS2 (Verwer et al. 1999): 2 stages, order 2 for any ``W``, L-stable.
ROS2_TABLEAU = RosenbrockTableau(
    name="ROS2",
    order=2,
    gamma=_G2,
    alpha=((), (1.0,)),
    gamma_offdiag=((), (-2.0 * _G2,)),
    b=(0.5, 0.5),
    b_embedded=(1.0, 0.0),
)

#: ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any ``W``, L-stable,
#: stiffly accurate; embedded order 2.
ROS34PW2_TABLEAU = RosenbrockTableau(
    name="ROS34PW2",
    order=3,
    gamma=4.3586652150845900e-01,
    alpha=(
        (),
        (8.7173304301691801e-01,),
        (8.4457060015369423e-01, -1.1299064236484185e-01),
        (0.0, 0.0, 1.0),
    ),
    gamma_offdiag=(
        (),
        (-8.7173304301691801e-01,),
        (-9.0338057013044082e-01, 5.4180672388095326e-02),
        (2.4212380706095346e-01, -1.2232505839045147e00, 5.4526025533510214e-01),
    ),
    b=(
        2.4212380706095346e-01,
        -1.2232505839045147e00,
        1.5452602553351020e00,
        4.3586652150845900e-01,
    ),
    b_embedded=(
        3.7810903145819369e-01,
        -9.6042292212423178e-02,
        5.0000000000000000e-01,
        2.1793326075422950e-01,
    ),
)
