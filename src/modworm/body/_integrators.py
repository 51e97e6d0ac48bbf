"""Fixed-step integrators for one coupling interval of the body (MODEL.md §5, §6).

In the closed loop the muscle forces are held constant over each grid interval
``[t_k, t_k + dt]`` (MODEL.md §6), so the body is an autonomous ODE on each interval
and an integrator only has to advance ``y`` by ``dt`` with fixed ``F``. The rod has no
internal damping and four short tail segments: explicit Runge–Kutta methods are
stability-limited to steps of ~0.1 ms (about 480 right-hand-side evaluations per 10 ms
with SciPy's RK45), while the motion that matters (posture, centre of mass, speed)
lives below ~5 Hz. The default integrator is therefore linearly implicit:

:class:`ROS34PW2` — a Rosenbrock-W method (default ROS34PW2: order 3 for *any*
Jacobian approximation, L-stable) on ``n_substeps`` equal substeps per interval. Its
matrix is the analytic elastic part of the Jacobian,

.. math::

    W = \\begin{pmatrix} 0 & I \\\\ S & D \\end{pmatrix}, \\qquad
    S_{φφ} = 𝒜(φ_0)^{-1} K, \\quad D_{φφ} = 𝒜(φ_0)^{-1} K_δ,

with ``𝒜`` the (SPD) angular mass matrix of MODEL.md §5, ``K = -Bᵀ diag(EI) B`` and
``K_δ = -Bᵀ diag(2b²δ/h) B`` (``B`` the joint difference) and the ``ẍ1, ÿ1`` rows
that follow from ``φ̈``. Fluid drag and the ``φ̇²`` terms are left out of ``W``: they
are not stiff, and ``∂F_T/∂v_n`` is unbounded at ``v_n = 0`` (the reference's
``sqrt(|v_n|)``), which a W-method tolerates because its order holds for any ``W``.
Each stage then costs one right-hand side and one 24 × 24 solve with the Cholesky
factor of ``σ² 𝒜 - K - σ K_δ`` (``σ = 1/(γ h)``), formed once per substep:

.. math::

    (σ^2 𝒜 - K - σK_δ)\\, u_{\\dot φ} = σ 𝒜 r_{\\dot φ} + K r_{φ}, \\quad
    u_{φ} = (r_{φ} + u_{\\dot φ})/σ .

:class:`RK4` — classical explicit Runge–Kutta on many substeps (a simple baseline).

Both are small :class:`equinox.Module` classes with ``init`` / ``step`` in diffrax
style; the state they carry (:class:`IntegratorState`) holds the per-body constant
operators, so ``step`` is cheap inside a :func:`jax.lax.scan`.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import jax.scipy.linalg as jsl
from jaxtyping import Array, Float

from modworm.body._dynamics import mass_matrix, rhs_from_operators
from modworm.body._operators import RodOperators, rod_operators
from modworm.body._params import N_SEGMENTS, Body
from modworm.body._tableaux import ROS2_TABLEAU, ROS34PW2_TABLEAU, RosenbrockTableau

__all__ = [
    "ROS2",
    "RK4",
    "AbstractBodyIntegrator",
    "IntegratorState",
    "ROS34PW2",
    "AbstractRosenbrockW",
]


class IntegratorState(eqx.Module):
    """What a body integrator carries through a scan: the body's constant operators."""

    ops: RodOperators


class AbstractBodyIntegrator(eqx.Module):
    """Interface of a body integrator over one coupling interval (forces constant).

    ``state = integrator.init(body)`` once, then
    ``y_next, state = integrator.step(state, y, forces, dt_s)`` per grid step.
    """

    def init(self, body: Body) -> IntegratorState:
        """Precompute what does not change during a run (the rod operators)."""
        return IntegratorState(ops=rod_operators(body))

    @abc.abstractmethod
    def step(
        self,
        state: IntegratorState,
        y: Float[Array, "52"],
        forces: Float[Array, "48"],
        dt_s: float | Float[Array, ""],
    ) -> tuple[Float[Array, "52"], IntegratorState]:
        """Advance ``y`` by ``dt_s`` seconds with ``forces`` held constant."""

    @abc.abstractmethod
    def rhs_evaluations_per_step(self) -> int:
        """Right-hand-side evaluations per call of :meth:`step`."""


def _elastic_apply(coef: Float[Array, "23"], v: Float[Array, "24"]) -> Float[Array, "24"]:
    """``-Bᵀ diag(coef) B v`` (the linear part of ``ΔM`` for joint weights ``coef``)."""
    m = coef * (v[1:] - v[:-1])
    return jnp.concatenate([m[:1], m[1:] - m[:-1], -m[-1:]])


def _elastic_matrix(coef: Float[Array, "23"]) -> Float[Array, "24 24"]:
    """``Bᵀ diag(coef) B`` (tridiagonal, positive semidefinite), dense."""
    zero = jnp.zeros(1, dtype=coef.dtype)
    diag = jnp.concatenate([coef, zero]) + jnp.concatenate([zero, coef])
    return jnp.diag(diag) - jnp.diag(coef, 1) - jnp.diag(coef, -1)


class _ElasticW(eqx.Module):
    """Factor of ``σ I - W`` for the elastic Jacobian approximation ``W``."""

    sigma: Float[Array, ""]
    a_mat: Float[Array, "24 24"]
    chol: tuple
    gx: Float[Array, "24"]
    gy: Float[Array, "24"]
    ei: Float[Array, "23"]
    dcoef: Float[Array, "23"]

    @classmethod
    def build(cls, ops: RodOperators, y: Float[Array, "52"], sigma) -> _ElasticW:
        phi = y[2 : N_SEGMENTS + 2]
        a_mat = mass_matrix(ops, phi)
        w_mat = sigma * sigma * a_mat + _elastic_matrix(ops.bending_EI + sigma * ops.damping_coef)
        chol = jsl.cho_factor(w_mat)
        gx = ops.omega * jnp.sin(phi) / ops.total_mass
        gy = -ops.omega * jnp.cos(phi) / ops.total_mass
        return cls(sigma, a_mat, chol, gx, gy, ops.bending_EI, ops.damping_coef)

    def solve(self, r: Float[Array, "52"]) -> Float[Array, "52"]:
        """Solve ``(σ I - W) u = r``."""
        n = N_SEGMENTS
        s = self.sigma
        rq_x, rq_phi = r[:2], r[2 : n + 2]
        rp_x, rp_phi = r[n + 2 : n + 4], r[n + 4 :]
        rhs_phi = s * (self.a_mat @ rp_phi) + _elastic_apply(self.ei, rq_phi)
        up_phi = jsl.cho_solve(self.chol, rhs_phi)
        z = s * up_phi - rp_phi  # = 𝒜⁻¹ (K u_φ + K_δ u_φ̇)
        up_x = (rp_x + jnp.stack([self.gx @ z, self.gy @ z])) / s
        uq = (jnp.concatenate([rq_x, rq_phi]) + jnp.concatenate([up_x, up_phi])) / s
        return jnp.concatenate([uq, up_x, up_phi])


class AbstractRosenbrockW(AbstractBodyIntegrator):
    """Linearly implicit Rosenbrock-W integrator with the analytic elastic Jacobian.

    Subclasses only set the class variable ``tableau`` (methods as data).

    Parameters
    ----------
    n_substeps:
        Equal substeps per call of :meth:`step` (per coupling interval). Default 2
        (5 ms substeps for the 10 ms grid), see ``docs/body.md`` for the accuracy and
        cost measurements behind it.

    Notes
    -----
    One substep of size ``h`` with ``σ = 1/(γh)``:

    .. math::

        (σ I - W) u_i = f\\Big(y_0 + \\sum_{j<i} a_{ij} u_j\\Big)
                        + \\sum_{j<i} \\frac{c_{ij}}{h} u_j, \\qquad
        y_1 = y_0 + \\sum_i m_i u_i,

    with ``W`` the elastic Jacobian of the module docstring evaluated at ``y_0``.

    References
    ----------
    Hairer E, Wanner G (1996). Solving Ordinary Differential Equations II, §IV.7.
    Rang J, Angermann L (2005). BIT 45:761–787. doi:10.1007/s10543-005-0035-y
    """

    tableau: ClassVar[RosenbrockTableau]
    n_substeps: int = eqx.field(static=True, default=2)

    def __check_init__(self) -> None:
        from modworm._errors import ModwormError

        if not isinstance(self.n_substeps, int) or self.n_substeps < 1:
            raise ModwormError(
                f"`{type(self).__name__}.n_substeps` must be a positive integer; got "
                f"{self.n_substeps!r}. Use e.g. 2 (5 ms substeps on a 10 ms grid)."
            )

    def rhs_evaluations_per_step(self) -> int:
        """``n_substeps × stages`` right-hand sides (plus one factorisation per substep)."""
        return self.n_substeps * self.tableau.stages

    def _substep(self, ops: RodOperators, y, forces, h):
        a, c, m, _ = self.tableau.transformed
        s = self.tableau.stages
        w = _ElasticW.build(ops, y, 1.0 / (self.tableau.gamma * h))
        us = []
        for i in range(s):
            yi = y
            for j in range(i):
                if a[i, j] != 0.0:
                    yi = yi + a[i, j] * us[j]
            r = rhs_from_operators(ops, yi, forces)
            for j in range(i):
                if c[i, j] != 0.0:
                    r = r + (c[i, j] / h) * us[j]
            us.append(w.solve(r))
        y_next = y
        for i in range(s):
            if m[i] != 0.0:
                y_next = y_next + m[i] * us[i]
        return y_next

    def step(self, state, y, forces, dt_s):
        """Advance ``y`` by ``dt_s`` with ``forces`` constant (``n_substeps`` substeps)."""
        h = jnp.asarray(dt_s, dtype=y.dtype) / self.n_substeps
        for _ in range(self.n_substeps):
            y = self._substep(state.ops, y, forces, h)
        return y, state


class ROS34PW2(AbstractRosenbrockW):
    """ROS34PW2 (Rang & Angermann 2005): 4 stages, W-order 3, L-stable, stiffly accurate.

    See :class:`AbstractRosenbrockW` for the method and ``n_substeps``.
    """

    tableau: ClassVar[RosenbrockTableau] = ROS34PW2_TABLEAU


class ROS2(AbstractRosenbrockW):
    """ROS2 (Verwer et al. 1999): 2 stages, W-order 2, L-stable.

    See :class:`AbstractRosenbrockW` for the method and ``n_substeps``.
    """

    tableau: ClassVar[RosenbrockTableau] = ROS2_TABLEAU


class RK4(AbstractBodyIntegrator):
    """Classical 4th-order Runge–Kutta on ``n_substeps`` equal substeps (explicit).

    Needs substeps of about 0.1 ms or less for this rod (``n_substeps`` ≳ 100 on a
    10 ms grid); a baseline, not meant for production runs.
    """

    n_substeps: int = eqx.field(static=True, default=100)

    def rhs_evaluations_per_step(self) -> int:
        """``4 × n_substeps``."""
        return 4 * self.n_substeps

    def step(self, state, y, forces, dt_s):
        """Advance ``y`` by ``dt_s`` with ``forces`` constant."""
        import jax

        h = jnp.asarray(dt_s, dtype=y.dtype) / self.n_substeps
        ops = state.ops

        def one(yc, _):
            k1 = rhs_from_operators(ops, yc, forces)
            k2 = rhs_from_operators(ops, yc + 0.5 * h * k1, forces)
            k3 = rhs_from_operators(ops, yc + 0.5 * h * k2, forces)
            k4 = rhs_from_operators(ops, yc + h * k3, forces)
            return yc + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4), None

        y, _ = jax.lax.scan(one, y, None, length=self.n_substeps)
        return y, state


