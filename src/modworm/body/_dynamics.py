"""Right-hand side of the body: a viscoelastic rod in a fluid (docs/equations.md §5).

State ``y`` (52): ``(x1, y1, φ_1..φ_24, ẋ1, ẏ1, φ̇_1..φ̇_24)``; ``(x1, y1)`` is the
position of the first segment. Input: muscle forces ``F`` (48), dorsal ``F_D`` (24)
then ventral ``F_V`` (24), as ``muscle_force`` in the reference files. The equations
are those of docs/equations.md §5 with the reference implementation's conventions:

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

The elimination system is solved in O(n) (:func:`rhs_from_operators`): with
``𝒜 = J − U T̃⁻¹ Uᵀ`` (:mod:`._operators`) the angular equation is equivalent to the
augmented system ``J φ̈ − U μ = ΔM``, ``−Uᵀ φ̈ + T̃ μ = ρ`` in 46 joint unknowns ``μ``
(two per joint), and eliminating ``φ̈`` leaves ``S μ = ρ + Uᵀ J⁻¹ ΔM`` with
``S = T̃ − Uᵀ J⁻¹ U`` symmetric negative definite and block tridiagonal (2 × 2 blocks
``T_ii I − Σ_k ĥ_k²/J_k n_k n_kᵀ``, ``n_k = (cos φ_k, sin φ_k)``), solved by block
elimination along the chain; then ``φ̈ = J⁻¹ (ΔM + U μ)``. No dense matrix is formed.
:func:`rhs_dense_from_operators` keeps the dense Cholesky form (tests, benchmarks).
"""

from __future__ import annotations

import jax.numpy as jnp
import jax.scipy.linalg as jsl
from jax import lax
from jaxtyping import Array, Float

from modworm._jax import ensure_x64
from modworm.body._operators import RodOperators, rod_operators
from modworm.body._params import N_JOINTS, N_SEGMENTS, Body
from modworm.body._trig import sincos

__all__ = [
    "STATE_SIZE",
    "fluid_force_density",
    "mass_matrix",
    "preferred_curvature",
    "rhs",
    "rhs_dense_from_operators",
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
    ``v = a² E π/8`` (docs/equations.md §5).
    """
    f_r = forces[:N_JOINTS]
    f_l = forces[N_SEGMENTS : N_SEGMENTS + N_JOINTS]
    kappa = ops.kappa_num * (f_r - f_l) / (ops.kappa_den0 - (f_r + f_l) * ops.h2)
    return ops.curvature_scaling * kappa + ops.curvature_forcing


def segment_velocities(ops: RodOperators, c, s, xd1, yd1, phid):
    """Velocities ``(ẋ_j, ẏ_j)`` of the 24 segment points along the reference chain.

    .. math:: ẋ_j = ẋ_1 - \\sum_{k=2}^{j} \frac{h_k}{2}(\\sin φ_{k-1} φ̇_{k-1} + \\sin φ_k φ̇_k)

    (likewise ``ẏ_j`` with ``+cos``), the time derivative of the chain
    ``x_j = x_{j-1} + (h_j/2)(cos φ_{j-1} + cos φ_j)`` of docs/equations.md §5.
    """
    # two mat-vecs (a (24, 2) product costs XLA:CPU several times more)
    return xd1 - ops.chain @ (s * phid), yd1 + ops.chain @ (c * phid)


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


def _solve_joint_system(sa, sb, sc, oa, ob, oc, g1, g2):
    """Solve the symmetric 2 × 2-block tridiagonal system of the 23 joints.

    Diagonal blocks ``[[sa, sb], [sb, sc]]`` (23), symmetric couplings
    ``[[oa, ob], [ob, oc]]`` between joints ``i`` and ``i+1`` (22), right-hand side
    ``(g1, g2)``. Block LDLᵀ elimination from the head (``D_i = S_ii − O D_{i-1}⁻¹ O``),
    then back substitution; no pivoting is needed (the matrix is definite). Two
    ``lax.scan`` loops of 23 steps over scalars: XLA:CPU compiles each into one small
    native loop.
    """
    zero = jnp.zeros(1, dtype=sa.dtype)
    # row i couples to row i-1 through O_{i-1} (none for the first joint)
    xs = jnp.stack(
        [
            sa,
            sb,
            sc,
            jnp.concatenate([zero, oa]),
            jnp.concatenate([zero, ob]),
            jnp.concatenate([zero, oc]),
            g1,
            g2,
        ],
        axis=1,
    )

    def forward(carry, x):
        # carry: D_{i-1}⁻¹ (ia, ib, ic) and v_{i-1} = D_{i-1}⁻¹ w_{i-1}
        ia, ib, ic, v1, v2 = carry
        x11 = ia * x[3] + ib * x[4]  # X_i = D_{i-1}⁻¹ O_{i-1}
        x12 = ia * x[4] + ib * x[5]
        x21 = ib * x[3] + ic * x[4]
        x22 = ib * x[4] + ic * x[5]
        a = x[0] - (x[3] * x11 + x[4] * x21)  # D_i = S_ii − O X
        b = x[1] - (x[3] * x12 + x[4] * x22)
        c = x[2] - (x[4] * x12 + x[5] * x22)
        w1 = x[6] - (x[3] * v1 + x[4] * v2)  # w_i = g_i − O v_{i-1}
        w2 = x[7] - (x[4] * v1 + x[5] * v2)
        det = a * c - b * b
        ja, jb, jc = c / det, -b / det, a / det
        v1, v2 = ja * w1 + jb * w2, jb * w1 + jc * w2
        return (ja, jb, jc, v1, v2), jnp.stack([x11, x12, x21, x22, v1, v2])

    z = jnp.zeros((), dtype=sa.dtype)
    _, fw = lax.scan(forward, (z, z, z, z, z), xs)
    # back substitution mu_i = v_i − X_{i+1} mu_{i+1}, from the tail
    xb = jnp.concatenate([fw[1:, :4], jnp.zeros((1, 4), dtype=sa.dtype)], axis=0)

    def backward(mu, x):
        x11, x12, x21, x22, v1, v2 = x
        m1 = v1 - (x11 * mu[0] + x12 * mu[1])
        m2 = v2 - (x21 * mu[0] + x22 * mu[1])
        return (m1, m2), jnp.stack([m1, m2])

    _, mu = lax.scan(backward, (z, z), jnp.concatenate([xb, fw[:, 4:]], axis=1), reverse=True)
    return mu[:, 0], mu[:, 1]


def rhs_from_operators(
    ops: RodOperators, y: Float[Array, " 52"], forces: Float[Array, " 48"]
) -> Float[Array, " 52"]:
    """:func:`rhs` with precomputed :class:`RodOperators` (the form integrators use).

    The angular equation of docs/equations.md §5 ("Elimination system")
    ``𝒜 φ̈ = (-G_c A⁺ H_s + G_s A⁺ H_c) φ̇² + ΔM
    + G_c A⁺ ΔW_y - G_s A⁺ ΔW_x`` is solved in O(n) through its joint unknowns ``μ``
    (module docstring): with ``ĥ_c = (h/2) cos φ``, ``ĥ_s = (h/2) sin φ``, ``u = φ̇²``,
    ``q = (h/m) W`` and ``(Bᵀv)_i = v_i + v_{i+1}``, ``(Dq)_i = q_i − q_{i+1}``
    (joints ``i = 1..23``), ``z = ΔM/J``,

    .. math::

        S μ = \\begin{pmatrix} D q_y − Bᵀ(ĥ_s u) + Bᵀ(ĥ_c z) \\\\
                               Bᵀ(ĥ_c u) − D q_x + Bᵀ(ĥ_s z) \\end{pmatrix},\\qquad
        φ̈ = (ΔM + ĥ_c ∘ B μ_c + ĥ_s ∘ B μ_s) / J .

    Equal to :func:`rhs_dense_from_operators` to round-off (1e-15 relative, tested).
    """
    n = N_SEGMENTS
    phi, phid = y[2 : n + 2], y[n + 4 :]
    s, c = sincos(phi)
    xd, yd = segment_velocities(ops, c, s, y[n + 2], y[n + 3], phid)
    wx, wy = fluid_force_density(ops, c, s, xd, yd)
    dm = _moments(ops, phi, phid, preferred_curvature(ops, forces))
    hc, hs = ops.half_h * c, ops.half_h * s
    u = phid * phid
    qx, qy = ops.h_over_m * wx, ops.h_over_m * wy
    # one constant per product: XLA would fold (ĥ c)(ΔM/J) into (ĥ/J)(c ΔM) when the
    # operators are compile-time constants (advance) but not when they are arguments
    # (step), and the two would differ in the last bit
    cdm, sdm = c * dm, s * dm
    hcu, hsu, hcz, hsz = hc * u, hs * u, ops.half_h_over_J * cdm, ops.half_h_over_J * sdm
    g1 = (qy[:-1] - qy[1:]) - (hsu[:-1] + hsu[1:]) + (hcz[:-1] + hcz[1:])
    g2 = (hcu[:-1] + hcu[1:]) - (qx[:-1] - qx[1:]) + (hsz[:-1] + hsz[1:])
    ecc, ecs, ess = ops.joint_weight * c * c, ops.joint_weight * c * s, ops.joint_weight * s * s
    td, to = ops.joint_T_diag, ops.joint_T_off
    mu_c, mu_s = _solve_joint_system(
        td - ecc[:-1] - ecc[1:],
        -(ecs[:-1] + ecs[1:]),
        td - ess[:-1] - ess[1:],
        to - ecc[1:-1],
        -ecs[1:-1],
        to - ess[1:-1],
        g1,
        g2,
    )

    def bidiag(v):  # (B μ)_k = μ_k + μ_{k-1} (μ_0 = μ_24 = 0)
        return jnp.concatenate([v[:1], v[1:] + v[:-1], v[-1:]])

    phidd = (dm + hc * bidiag(mu_c) + hs * bidiag(mu_s)) * ops.inv_inertia_J
    # Σ m C̈ = (-ω·(s φ̈ + c u), ω·(c φ̈ - s u));  ẍ1 = (Σ h W - Σ m C̈)/Σ m
    ax = (jnp.sum(ops.h * wx) + jnp.sum(ops.omega * (s * phidd + c * u))) / ops.total_mass
    ay = (jnp.sum(ops.h * wy) - jnp.sum(ops.omega * (c * phidd - s * u))) / ops.total_mass
    return jnp.concatenate([y[n + 2 : n + 4], phid, jnp.stack([ax, ay]), phidd])


def rhs_dense_from_operators(
    ops: RodOperators, y: Float[Array, " 52"], forces: Float[Array, " 48"]
) -> Float[Array, " 52"]:
    """The right-hand side with the dense 24 × 24 elimination system (reference form).

    Same equations as :func:`rhs_from_operators`; ``𝒜 φ̈ = r`` is formed densely and
    solved by Cholesky (the implementation before the O(n) solve; kept to check it and
    to measure the speed-up).

    With ``ĥ_c = (h/2) cos φ``, ``ĥ_s = (h/2) sin φ``, ``u = φ̇²`` and ``q = (h/m) W``,
    the right-hand side of the angular equation is
    ``ĥ_s ∘ P(ĥ_c u) - ĥ_c ∘ P(ĥ_s u) + ΔM + ĥ_c ∘ Q q_y - ĥ_s ∘ Q q_x``, equal to
    the right-hand side ``(-G_c A⁺ H_s + G_s A⁺ H_c) φ̇² + ΔM + G_c A⁺ ΔW_y - G_s A⁺ ΔW_x``
    of docs/equations.md §5
    (see :mod:`._operators`). The SPD system is solved by Cholesky.
    """
    n = N_SEGMENTS
    phi, phid = y[2 : n + 2], y[n + 4 :]
    c, s = jnp.cos(phi), jnp.sin(phi)
    rel = ops.chain @ jnp.stack([s * phid, c * phid], axis=1)
    xd, yd = y[n + 2] - rel[:, 0], y[n + 3] + rel[:, 1]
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
    """Time derivative of the body state, ``dy/dt = f(y, F)`` (docs/equations.md §5).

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

    with the symbols of docs/equations.md §5 (fields of :class:`RodGeometry`,
    :class:`RodMaterial`, :class:`Fluid`). Pure JAX: jit-, vmap- and grad-able.
    Inside a loop prefer an integrator, which forms the constant operators once.
    """
    ensure_x64()
    return rhs_from_operators(rod_operators(body), jnp.asarray(y), jnp.asarray(forces))
