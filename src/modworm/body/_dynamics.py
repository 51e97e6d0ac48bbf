"""Right-hand side of the body: a viscoelastic rod in a fluid (MODEL.md §5).

State ``y`` (52): ``(x1, y1, φ_1..φ_24, ẋ1, ẏ1, φ̇_1..φ̇_24)``; ``(x1, y1)`` is the
position of the first segment. Input: muscle forces ``F`` (48), dorsal ``F_D`` (24)
then ventral ``F_V`` (24), as ``muscle_force`` in the reference files. The equations
are those of MODEL.md §5 with the reference implementation's conventions:

* kinematic chain ``x_j = x_{j-1} + (h_j/2)(cos φ_{j-1} + cos φ_j)`` (``h_j``, not the
  mean of ``h_{j-1}`` and ``h_j``), and its time derivatives;
* preferred curvature ``κ_i = 4 (f_R,i - f_L,i) w_i / (8 v_i w_i² - (f_R,i + f_L,i) h_i²)``
  with ``f_R = F_D[0:23]``, ``f_L = F_V[0:23]``;
* contact moments ``M_i = EI_i (φ_{i+1} - φ_i - κ_i) + 2 b_i² δ (φ̇_{i+1} - φ̇_i)/h_i``,
  ``M_24 = 0``, ``ΔM = (M_1, M_2 - M_1, …, M_24 - M_23)``;
* fluid forces with ``|v_n|`` in the tangential drag;
* the 24 × 24 elimination system for ``φ̈`` (see :mod:`._operators` for how its
  bidiagonal factors are used) and
  ``ẍ1 = (Σ h W_x - Σ m C̈_x)/Σ m`` (likewise ``ÿ1``).
"""

from __future__ import annotations

import jax.numpy as jnp
import jax.scipy.linalg as jsl
from jax import lax
from jaxtyping import Array, Float

from modworm._jax import ensure_x64
from modworm.body._operators import RodOperators, rod_operators
from modworm.body._params import N_JOINTS, N_SEGMENTS, Body

__all__ = [
    "STATE_SIZE",
    "fluid_force_density",
    "mass_matrix",
    "preferred_curvature",
    "rhs",
    "rhs_from_operators",
    "segment_velocities",
    "split_state",
]

#: Length of the body state vector.
STATE_SIZE = 2 * (N_SEGMENTS + 2)
N_FORCES = 2 * N_SEGMENTS


def split_state(y: Float[Array, " 52"]):
    """Split a state into ``(x1, y1, φ, ẋ1, ẏ1, φ̇)``."""
    n = N_SEGMENTS
    return y[0], y[1], y[2 : n + 2], y[n + 2], y[n + 3], y[n + 4 :]


def _safe_sqrt(x: Float[Array, " ..."]) -> Float[Array, " ..."]:
    """``sqrt(x)`` for ``x >= 0`` with a zero (not infinite) derivative at 0."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def preferred_curvature(ops: RodOperators, forces: Float[Array, " 48"]) -> Float[Array, " 23"]:
    """Preferred curvature at the 23 joints from the muscle forces.

    .. math:: κ_i = s_κ \\frac{4 (f_{R,i} - f_{L,i}) w_i}
                      {8 v_i w_i^2 - (f_{R,i} + f_{L,i}) h_i^2} + κ^0_i

    with ``f_R = F_D[0:23]`` (dorsal), ``f_L = F_V[0:23]`` (ventral), ``w = a``,
    ``v = a² E π/8`` (MODEL.md §5).
    """
    f_r = forces[:N_JOINTS]
    f_l = forces[N_SEGMENTS : N_SEGMENTS + N_JOINTS]
    kappa = ops.kappa_num * (f_r - f_l) / (ops.kappa_den0 - (f_r + f_l) * ops.h2)
    return ops.curvature_scaling * kappa + ops.curvature_forcing


def segment_velocities(ops: RodOperators, c, s, xd1, yd1, phid):
    """Velocities ``(ẋ_j, ẏ_j)`` of the 24 segment points along the reference chain.

    .. math:: ẋ_j = ẋ_1 - \\sum_{k=2}^{j} \frac{h_k}{2}(\\sin φ_{k-1} φ̇_{k-1} + \\sin φ_k φ̇_k)

    (likewise ``ẏ_j`` with ``+cos``), the time derivative of the chain
    ``x_j = x_{j-1} + (h_j/2)(cos φ_{j-1} + cos φ_j)`` of MODEL.md §5.
    """
    rel = ops.chain @ jnp.stack([s * phid, c * phid], axis=1)
    return xd1 - rel[:, 0], yd1 + rel[:, 1]


def fluid_force_density(ops: RodOperators, c, s, xd, yd):
    """Fluid force per unit length on each segment, ``(W_x, W_y)``.

    .. math::

        v_t = ẋ \\cos φ + ẏ \\sin φ, \\quad v_n = -ẋ \\sin φ + ẏ \\cos φ,\\
        F_N = a ρ_f C_N |v_n| v_n + \\sqrt{8 ρ_f a μ |v_n|}\\, v_n, \\quad
        F_T = 2.7 \\sqrt{2 ρ_f a μ |v_n|}\\, v_t,\\
        W_x = -F_T \\cos φ + F_N \\sin φ, \\quad W_y = -F_T \\sin φ - F_N \\cos φ.
    """
    vt = xd * c + yd * s
    vn = -xd * s + yd * c
    avn = jnp.abs(vn)
    sq = _safe_sqrt(avn)
    f_n = (ops.drag_n1 * avn + ops.drag_n2 * sq) * vn
    f_t = ops.drag_t * sq * vt
    return -f_t * c + f_n * s, -f_t * s - f_n * c


def _mass_matrix_cs(ops: RodOperators, hc, hs):
    # diag(J) - P ∘ (ĥĥᵀ cos(φ_i - φ_j)); the outer products as one small matmul
    # (measurably faster on XLA:CPU than broadcasting).
    cs = jnp.stack([hc, hs])
    return jnp.diag(ops.inertia_J) - ops.P * (cs.T @ cs)


def mass_matrix(ops: RodOperators, phi: Float[Array, " 24"]) -> Float[Array, "24 24"]:
    """The matrix ``J - G_c A⁺ H_c - G_s A⁺ H_s`` of the angular equation.

    Equals ``diag(J) - P ∘ (ĥ ĥᵀ cos(φ_i - φ_j))`` (symmetric positive definite).
    """
    return _mass_matrix_cs(ops, ops.half_h * jnp.cos(phi), ops.half_h * jnp.sin(phi))


def _moments(ops: RodOperators, phi, phid, kappa):
    """``ΔM = (M_1, M_2 - M_1, …, M_23 - M_22, -M_23)`` (``M_24 = 0``)."""
    m = ops.bending_EI * (phi[1:] - phi[:-1] - kappa) + ops.damping_coef * (phid[1:] - phid[:-1])
    return jnp.concatenate([m[:1], m[1:] - m[:-1], -m[-1:]])


def rhs_from_operators(
    ops: RodOperators, y: Float[Array, " 52"], forces: Float[Array, " 48"]
) -> Float[Array, " 52"]:
    """:func:`rhs` with precomputed :class:`RodOperators` (the form integrators use).

    With ``ĥ_c = (h/2) cos φ``, ``ĥ_s = (h/2) sin φ``, ``u = φ̇²`` and ``q = (h/m) W``,
    the right-hand side of the angular equation is
    ``ĥ_s ∘ P(ĥ_c u) - ĥ_c ∘ P(ĥ_s u) + ΔM + ĥ_c ∘ Q q_y - ĥ_s ∘ Q q_x``, equal to
    MODEL.md's ``(-G_c A⁺ H_s + G_s A⁺ H_c) φ̇² + ΔM + G_c A⁺ ΔW_y - G_s A⁺ ΔW_x``
    (see :mod:`._operators`). The SPD system is solved by Cholesky.
    """
    n = N_SEGMENTS
    phi, phid = y[2 : n + 2], y[n + 4 :]
    c, s = jnp.cos(phi), jnp.sin(phi)
    xd, yd = segment_velocities(ops, c, s, y[n + 2], y[n + 3], phid)
    wx, wy = fluid_force_density(ops, c, s, xd, yd)
    dm = _moments(ops, phi, phid, preferred_curvature(ops, forces))
    hc, hs = ops.half_h * c, ops.half_h * s
    u = phid * phid
    pm = ops.P @ jnp.stack([hc * u, hs * u], axis=1)
    qm = ops.Q @ jnp.stack([ops.h_over_m * wy, ops.h_over_m * wx], axis=1)
    r = hs * pm[:, 0] - hc * pm[:, 1] + dm + hc * qm[:, 0] - hs * qm[:, 1]
    chol = lax.linalg.cholesky(_mass_matrix_cs(ops, hc, hs), symmetrize_input=False)
    phidd = jsl.cho_solve((chol, True), r)
    # Σ m C̈ = (-ω·(s φ̈ + c u), ω·(c φ̈ - s u));  ẍ1 = (Σ h W - Σ m C̈)/Σ m
    sm = ops.omega @ jnp.stack([s * phidd + c * u, c * phidd - s * u], axis=1)
    hw = ops.h @ jnp.stack([wx, wy], axis=1)
    acc = (hw + jnp.stack([sm[0], -sm[1]])) / ops.total_mass
    return jnp.concatenate([y[n + 2 : n + 4], phid, acc, phidd])


def rhs(body: Body, y: Float[Array, " 52"], forces: Float[Array, " 48"]) -> Float[Array, " 52"]:
    """Time derivative of the body state, ``dy/dt = f(y, F)`` (MODEL.md §5).

    Parameters
    ----------
    body:
        The body model.
    y:
        State ``(x1, y1, φ_1..φ_24, ẋ1, ẏ1, φ̇_1..φ̇_24)`` (52; body units, rad, s).
    forces:
        Muscle forces (48): dorsal ``F_D`` (24) then ventral ``F_V`` (24), model units.

    Returns
    -------
    Array
        ``(ẋ1, ẏ1, φ̇, ẍ1, ÿ1, φ̈)`` (52).

    Notes
    -----
    .. math::

        (J - G_c A^+ H_c - G_s A^+ H_s)\\,\\ddot φ
          = (-G_c A^+ H_s + G_s A^+ H_c)\\,\\dot φ^2 + ΔM
            + G_c A^+ ΔW_y - G_s A^+ ΔW_x,\\qquad
        \\ddot x_1 = \\frac{Σ h W_x - Σ m \\ddot C_x}{Σ m}

    with the symbols of MODEL.md §5 (fields of :class:`RodGeometry`,
    :class:`RodMaterial`, :class:`Fluid`). Pure JAX: jit-, vmap- and grad-able.
    Inside a loop prefer an integrator, which forms the constant operators once.
    """
    ensure_x64()
    return rhs_from_operators(rod_operators(body), jnp.asarray(y), jnp.asarray(forces))
