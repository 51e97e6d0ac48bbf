"""Butcher tableaux of the explicit Runge–Kutta methods used for the body (docs/equations.md §5).

Methods are data; one implementation (:mod:`._integrators`) runs any of them. An
``s``-stage explicit method for ``y' = f(y)`` with step ``h`` is

.. math::

    k_i = f\\Big(y_0 + h \\sum_{j<i} a_{ij} k_j\\Big), \\qquad
    y_1 = y_0 + h \\sum_i b_i k_i,

and its stability polynomial is ``R(z) = 1 + Σ_{k≥1} (bᵀ A^{k-1} 1) z^k``.

``LDRK64_TABLEAU`` was designed for this rod (see ``docs/body.md``): the body carries a
persistent 50–800 Hz elastic "buzz" (no internal damping) that dominates the fluid drag,
so a method must neither damp nor amplify oscillatory modes with ``|hλ|`` up to about 2.5.
Its 6 stages satisfy the 8 conditions for order 4 and fix the two free coefficients of
the stability polynomial, ``bᵀA⁴1 = 1/128`` and ``bᵀA⁵1 = 1/1152``, which cancel the
``y⁶`` and ``y⁸`` terms of ``|R(iy)|² - 1``:

.. math::

    |R(iy)|^2 = 1 + (β_5^2 - β_6/12)\\, y^{10} + β_6^2\\, y^{12}
              ≈ 1 - 1.13\\cdot 10^{-5}\\, y^{10} + 7.5\\cdot 10^{-7}\\, y^{12}

with ``β_5 = 1/128``, ``β_6 = 1/1152``, i.e. stable on the imaginary
axis up to ``y ≈ 3.9`` and dissipating less than 0.5 % per step for ``y ≤ 2``
(classical RK4: stable up to 2.83, losing 25 % per step at ``y = 2``). The remaining
free parameters minimise the 5th-order
error coefficients (numerical optimisation; the values below satisfy the stated
conditions to round-off, which a test checks).

References
----------
Hairer E, Nørsett SP, Wanner G (1993). Solving Ordinary Differential Equations I,
2nd ed., §II.2 (order conditions) and §IV.2 (stability functions). Springer.
doi:10.1007/978-3-540-78862-1
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

__all__ = ["LDRK64_TABLEAU", "RK4_TABLEAU", "ButcherTableau"]


@dataclasses.dataclass(frozen=True)
class ButcherTableau:
    """Coefficients of an explicit Runge–Kutta method.

    Attributes
    ----------
    name:
        Method name.
    order:
        Classical order.
    a:
        Strictly lower triangular coupling coefficients, one tuple per stage (row
        ``i`` holds ``a_i0 … a_i,i-1``).
    b:
        Weights.
    """

    name: str
    order: int
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]

    @property
    def stages(self) -> int:
        """Number of stages (right-hand-side evaluations per step)."""
        return len(self.b)

    @functools.cached_property
    def matrix(self) -> np.ndarray:
        """The full ``s × s`` matrix ``A``."""
        s = self.stages
        out = np.zeros((s, s))
        for i, row in enumerate(self.a):
            out[i, : len(row)] = row
        return out

    def stability_polynomial(self) -> np.ndarray:
        """Coefficients ``(1, bᵀ1, bᵀA1, …, bᵀA^{s-1}1)`` of ``R(z)`` (ascending powers)."""
        a, b = self.matrix, np.asarray(self.b)
        coef, v = [1.0], np.ones(self.stages)
        for _ in range(self.stages):
            coef.append(float(b @ v))
            v = a @ v
        return np.asarray(coef)

    def stability_function(self, z: complex | np.ndarray) -> complex | np.ndarray:
        """``R(z)``: one step of the method applied to ``y' = λy`` with ``z = hλ``."""
        coef = self.stability_polynomial()
        z = np.asarray(z)
        return sum(c * z**k for k, c in enumerate(coef))

    def order_condition_residuals(self) -> np.ndarray:
        """Residuals of the 8 order conditions up to order 4 (all ~0 for order 4)."""
        a, b = self.matrix, np.asarray(self.b)
        c = a.sum(axis=1)
        return np.asarray(
            [
                b.sum() - 1.0,
                b @ c - 1 / 2,
                b @ c**2 - 1 / 3,
                b @ a @ c - 1 / 6,
                b @ c**3 - 1 / 4,
                b @ (c * (a @ c)) - 1 / 8,
                b @ a @ c**2 - 1 / 12,
                b @ a @ a @ c - 1 / 24,
            ]
        )


#: Classical 4th-order Runge–Kutta method.
RK4_TABLEAU = ButcherTableau(
    name="RK4",
    order=4,
    a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
    b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
)

#: Low-dissipation 6-stage, 4th-order method designed for the rod (module docstring).
LDRK64_TABLEAU = ButcherTableau(
    name="LDRK64",
    order=4,
    a=(
        (),
        (0.2731304164403853,),
        (0.024112160899808034, 0.23011982094126943),
        (-0.00639286261870725, 0.20563511028986295, 0.2945148598086275),
        (0.08138993527660014, 0.04109586950116288, 0.17810237681757293, 0.42096289907349155),
        (
            0.10296788267296221,
            0.15566003350123517,
            0.20844748196536714,
            0.04966080883085892,
            0.3461637717212933,
        ),
    ),
    b=(
        0.0919346393681185,
        0.16325993608079598,
        0.14520647826130773,
        0.26179456648088145,
        0.016000868379865307,
        0.321803511429031,
    ),
)
