"""Static nonlinear synapses (paper SM §XIV, docs/equations.md §8.1): ``s = σ(ΔV)`` replaces Eq. 4.

The synaptic current keeps Eq. 3, ``I_i = Σ_j Ws_ij s_j (V_i - E_ij)``, but the activity
of presynaptic neuron j has no dynamics of its own: it is the static sigmoid of its
displacement from rest,

    s_j = σ(ΔV_j) = 1 / (1 + exp(-β ΔV_j)),    ΔV_j = V_j + V_E,j - Vth_j       (Eqs. 35–36)

How it enters the integrator
----------------------------
:class:`~modworm.engine.neural_integrator.CrankNicolsonStaggered` keeps ``s`` on a grid
staggered by half a step and advances it exactly with ``V`` held; a static synapse has
nothing to advance, and taking ``s = σ(ΔV)`` from the last voltage (explicit, lagged)
is only first order and unstable at the loop's steps (measured on the 279-neuron
network: errors of the size of the signal at h = 0.6–2.5 ms, docs/variations.md). So
the module solves the voltage substep itself, implicit in ``s``
(:meth:`StaticSynapses.voltage_substep`, implicit midpoint, Newton + GMRES), and the
integrator calls it polymorphically when a synapse module has that method. Second order;
:attr:`StaticSynapses.max_step_s` (1.25 ms) bounds the step the default integrators take
(``CrankNicolsonStaggered.for_system``: 8 substeps on the 10 ms grid): measured against
BDF on the network, the error is 33 % of the signal at h = 2.5 ms, 6 % at 1.25 ms and
1 % at 0.625 ms (docs/variations.md), and at h = 5 ms Newton from the extrapolated
voltage did not always converge. :func:`static_reference_neural` is the SciPy (BDF) oracle on the
same equations.

Sign of β and resting activity
------------------------------
SM §XIV writes β = -0.125 "identical to the value used in Eqn. 5", but Eq. 5 uses
+0.125 (docs/equations.md §2): the text contradicts itself. With β < 0 a depolarised neuron
*releases less* transmitter. Checked against behaviour (closed loop, 8 s, posterior /
anterior touch; docs/variations.md): Table 1 reports (FWD, FWD) and slower locomotion;
β = -0.125 gives (FWD, FWD) with either resting activity, β = +0.125 only with the
base model's resting activity (with σ(0) it gives (BWD, BWD)). The defaults are
β = -0.125 (:data:`DEFAULT_STATIC_SLOPE_PER_MV`) and the base model's ``Vth``
(``resting="graded"``: s_eq = 0.0909 in the resting solve), as the paper's module most
likely kept it: (FWD, FWD) at +0.10 / +0.10 BL/s against the base model's +0.30 BL/s
forward ("significantly slower", §3.8.3).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from modworm._errors import ModwormError
from modworm.neural._abstract import AbstractSynapse
from modworm.neural.synapse import GradedSynapses

__all__ = [
    "DEFAULT_STATIC_SLOPE_PER_MV",
    "StaticSynapses",
    "static_reference_neural",
    "with_static_synapses",
]

#: β of the static sigmoid (mV⁻¹): SM §XIV's -0.125 (with Eq. 5's +0.125 the closed loop
#: reproduces Table 1's (FWD, FWD) only with the base model's Vth; docs/variations.md).
DEFAULT_STATIC_SLOPE_PER_MV = -0.125


class StaticSynapses(AbstractSynapse):
    r"""Chemical synapses whose activity is a static sigmoid of the presynaptic voltage.

    Notes
    -----
    .. math::
        I^{syn}_i = \sum_j W^s_{ij} s_j (V_i - E_{ij}), \qquad
        s_j = \sigma(\Delta V_j) = 1/(1 + e^{-\beta \Delta V_j}) \qquad (Eqs. 3, 35, 36)

    Fields: ``weights_nS[i, j]`` = :math:`W^s_{ij}` (post ``i``, pre ``j``),
    ``reversal_mV[i, j]`` = :math:`E_{ij}` (per connection), ``sigmoid_slope_per_mV`` =
    :math:`\beta` (scalar or one per presynaptic neuron), ``resting_s`` = the activity
    used by the resting-potential solve (default: the base model's :math:`s_{eq}`, so
    ``Vth`` is the base model's; :math:`\sigma(0) = 1/2` makes it the exact rest of
    this network). The resting terms follow the base
    model's convention (self-synapses out of ``d``, in ``b``).

    The state ``s`` carried by the integrator is :math:`\sigma(\Delta V)` itself
    (:meth:`advance_activity`); :meth:`activity_derivative` does not exist for this
    module (there is no Eq. 4): use :func:`static_reference_neural` for a SciPy solve.
    """

    weights_nS: Float[Array, "n n"]
    reversal_mV: Float[Array, "n n"]
    sigmoid_slope_per_mV: Float[Array, ...]
    resting_s: Float[Array, ...]
    max_step_s: float | None = eqx.field(static=True, default=1.25e-3)
    newton_max_iter: int = eqx.field(static=True, default=20)
    newton_rtol: float = eqx.field(static=True, default=1e-6)

    def __check_init__(self):
        ws, es = jnp.shape(self.weights_nS), jnp.shape(self.reversal_mV)
        if len(ws) != 2 or ws[0] != ws[1] or ws != es:
            raise ValueError(
                "StaticSynapses: weights_nS and reversal_mV must both be square (n, n) of the "
                f"same shape; got {ws} and {es}."
            )

    @classmethod
    def from_graded(
        cls,
        graded: GradedSynapses,
        *,
        slope_per_mV: float | None = None,
        resting: str | float = "graded",
    ) -> StaticSynapses:
        """The static form of a graded module: same weights and reversal potentials.

        ``slope_per_mV``: β (default :data:`DEFAULT_STATIC_SLOPE_PER_MV`). ``resting``:
        ``"graded"`` (default: the graded module's ``s_eq``, i.e. the base model's
        ``Vth``), ``"sigmoid"`` (σ(0) = 0.5, the exact rest of the static network) or a
        number.
        """
        for f in ("weights_nS", "reversal_mV"):
            if not hasattr(graded, f):
                raise ModwormError(
                    f"StaticSynapses.from_graded: the synapse module {type(graded).__name__} "
                    f"has no `{f}` field (n×n, post × pre)."
                )
        beta = DEFAULT_STATIC_SLOPE_PER_MV if slope_per_mV is None else float(slope_per_mV)
        if not np.isfinite(beta) or beta == 0.0:
            raise ModwormError(f"StaticSynapses: β must be a finite nonzero number; got {beta!r}.")
        if resting == "sigmoid":
            rest = jnp.asarray(0.5)
        elif resting == "graded":
            rest = jnp.asarray(graded.resting_s)
        elif isinstance(resting, int | float) and not isinstance(resting, bool):
            if not 0.0 <= float(resting) <= 1.0:
                raise ModwormError(
                    f"StaticSynapses: resting activity must be in [0, 1]; got {resting!r}."
                )
            rest = jnp.asarray(float(resting))
        else:
            raise ModwormError(
                "StaticSynapses.from_graded: resting must be 'sigmoid', 'graded' or a number "
                f"in [0, 1]; got {resting!r}."
            )
        return cls(
            weights_nS=graded.weights_nS,
            reversal_mV=graded.reversal_mV,
            sigmoid_slope_per_mV=jnp.asarray(beta),
            resting_s=rest,
        )

    # ------------------------------------------------------------------ activity
    def activity(self, dV_mV: Float[Array, " n"]) -> Float[Array, " n"]:
        """``s = σ(β ΔV)`` (Eqs. 35–36)."""
        return jax.nn.sigmoid(self.sigmoid_slope_per_mV * dV_mV)

    def advance_activity(self, s, dV_mV, dt_s):
        # no dynamics: the activity at the end of the step (see the module docstring)
        del s, dt_s
        return self.activity(dV_mV)

    def activity_derivative(self, s, dV_mV):
        raise ModwormError(
            "StaticSynapses has no activity equation (s = σ(β ΔV) replaces Eq. 4), so "
            "NervousSystem.derivatives does not apply; for a SciPy reference solve use "
            "modworm.neural.static_synapse.static_reference_neural."
        )

    # ------------------------------------------------------------------ implicit step
    def voltage_substep(
        self, ops, V, V_prev, I0, I1, Vth0, Vth1, V_E, KVE, tol, channels=None
    ):
        """One substep of the integrator, implicit in ``s``: ``(V_{n+1}, ok)``.

        :class:`~modworm.engine.neural_integrator.CrankNicolsonStaggered` calls this
        instead of its own voltage solve when the synapse module has it. It solves the
        implicit-midpoint form of the integrator's Crank–Nicolson step, the activity
        taken at the midpoint voltage,

            (2C/h + K + diag g(s)) y = (2C/h) 2 V_n - 2 (K V_E + g(s) V_E) + 2 (j0 + j(s))
                                        + I_n + I_{n+1},
            y = V_{n+1} + V_n,   s = σ(β (y/2 + V_E - (Vth_n + Vth_{n+1})/2)),

        by Newton's method from the extrapolated voltage (at most
        :attr:`newton_max_iter` steps), each solving its non-symmetric linear system by
        GMRES preconditioned with the integrator's ``P⁻¹``; gradients by implicit
        differentiation (one Newton step at the root carries them). ``ok`` is False
        when the last Newton correction exceeds ``tol`` (mV) plus :attr:`newton_rtol`
        of the predicted voltage change.

        ``channels``: for a system with channel neurons, ``(cn, current)`` from the
        integrator: ``cn`` is 1 on Crank–Nicolson rows and 0 on the channel neurons'
        backward-Euler rows (``ops.two_c_over_h`` holds ``C/(θh)`` per row), and
        ``current(V_{n+1})`` the channel currents at the end of the substep (gates
        advanced with ``V_{n+1}`` held). The residual, in ``V_{n+1}``, is then the
        integrator's θ-scheme with everything taken exactly at its time level,

            (C/(θh)) (V₁ - V₀) + (K + diag g(s)) (V₁ + cn V₀)
                + (1 + cn) (K V_E + g(s) V_E - j0 - j(s)) + I_ch(V₁) - I₁ - cn I₀ = 0,
        where a row's ``g(s)``, ``j(s)`` take the presynaptic activity at the row's own
        time level: ``s = σ(β ((V₀ + V₁)/2 + V_E − (Vth₀ + Vth₁)/2))`` on Crank–Nicolson
        rows, ``σ(β (V₁ + V_E − Vth₁))`` on backward-Euler rows (with one activity for
        all rows, a channel neuron's end-of-step activity makes its postsynaptic
        Crank–Nicolson rows first order). For ``cn = 1`` everywhere this is the form
        above; the channel currents enter with their exact dependence on ``V₁``
        (Newton, not one fixed linearisation).
        """
        tc, K = ops.two_c_over_h, ops.K
        crit = tol + self.newton_rtol * (1.0 + jnp.max(jnp.abs(2.0 * (V - V_prev))))
        if channels is not None:
            cn, current = channels
            w = 1.0 + cn
            Vth_mid = 0.5 * (Vth0 + Vth1)
            const = tc * V - cn * (K @ V) + w * (ops.j0 - KVE) + I1 + cn * I0

            def residual_v(v1):
                # a row's synaptic input at its own time level: the presynaptic activity
                # at the midpoint for Crank–Nicolson rows, at the end for backward Euler
                g_m, j_m = ops.terms(self.activity(0.5 * (v1 + V) + V_E - Vth_mid))
                g_e, j_e = ops.terms(self.activity(v1 + V_E - Vth1))
                g = cn * g_m + (1.0 - cn) * g_e
                j = cn * j_m + (1.0 - cn) * j_e
                return (
                    tc * v1 + K @ v1 + g * (v1 + cn * V) + w * (g * V_E - j) + current(v1)
                    - const
                )  # fmt: skip

            return self._newton(residual_v, 2.0 * V - V_prev, crit, ops.P_inv)
        Vth_mid = 0.5 * (Vth0 + Vth1)
        const = 2.0 * tc * V - 2.0 * KVE + 2.0 * ops.j0 + I0 + I1

        def residual(y):
            g, j = ops.terms(self.activity(0.5 * y + V_E - Vth_mid))
            return tc * y + K @ y + g * y + 2.0 * g * V_E - 2.0 * j - const

        # from the extrapolated voltage: y0 = (2 V_n - V_{n-1}) + V_n
        y, ok = self._newton(residual, 3.0 * V - V_prev, crit, ops.P_inv)
        return y - V, ok

    def _newton(self, residual, x0, crit, P_inv):
        """Root of ``residual`` from ``x0``: Newton with GMRES steps preconditioned by
        ``P_inv``, then one step at the root that carries the (implicit) derivatives.
        Returns ``(x, ok)``, ``ok`` when the last correction is within ``crit``."""

        def gmres(lin, b):
            x, _ = jax.scipy.sparse.linalg.gmres(
                lin,
                b,
                jnp.zeros_like(b),
                tol=1e-12,
                atol=0.0,
                restart=40,
                maxiter=5,
                M=lambda x: P_inv @ x,
            )
            return x

        def cond(c):
            _, last, k = c
            return (last > crit) & (k < self.newton_max_iter)

        def body(c):
            x, _, k = c
            r, lin = jax.linearize(residual, x)
            dx = gmres(lin, -r)
            return x + dx, jnp.max(jnp.abs(dx)), k + 1

        # Newton to convergence, then one more step that carries the derivatives: at the
        # root it is -J⁻¹ ∂R, the implicit derivative (the loop itself is not traced)
        x_root, _, _ = jax.lax.while_loop(
            cond, body, (jax.lax.stop_gradient(x0), jnp.asarray(jnp.inf, x0.dtype), 0)
        )
        x_root = jax.lax.stop_gradient(x_root)
        r, lin = jax.linearize(residual, x_root)
        dx = gmres(lin, -r)
        return x_root + dx, jnp.max(jnp.abs(dx)) <= crit

    # ------------------------------------------------------------------ current
    # the current and its products are the graded module's (same weights, same terms)
    current_pA = GradedSynapses.current_pA
    prepare = GradedSynapses.prepare
    prepare_sparse = GradedSynapses.prepare_sparse

    # ------------------------------------------------------------------ rest
    # the rest is the graded module's too (s = resting_s on every neuron)
    resting_activity = GradedSynapses.resting_activity
    resting_terms = GradedSynapses.resting_terms


def with_static_synapses(system, *, slope_per_mV: float | None = None, resting="graded"):
    """``system`` with its synapse module replaced by :class:`StaticSynapses` (same
    weights and per-connection reversal potentials; see :meth:`StaticSynapses.from_graded`)."""
    syn = StaticSynapses.from_graded(system.synapse, slope_per_mV=slope_per_mV, resting=resting)
    cfg = dict(system.config)
    cfg["synapse"] = {
        "module": "static",
        "slope_per_mV": float(np.asarray(syn.sigmoid_slope_per_mV)),
        "resting_s": float(np.asarray(syn.resting_s)),
    }
    return system.replace(synapse=syn, config=cfg)


def static_reference_neural(
    system,
    I_grid_pA,
    dt_s: float,
    V0_mV,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-6,
    method: str = "BDF",
) -> dict:
    """SciPy solve of Eqs. 1–3 with ``s = σ(ΔV)`` (the static module's oracle).

    The state is ``V`` (n ODEs), and the channel gates for a system with channel neurons
    (docs/channels.md; they start at their steady state at ``V0``); ``I_ext`` and ``Vth`` are
    interpolated linearly
    between grid points, as :func:`modworm.engine.scipy_reference.scipy_reference_neural`
    does for the graded model. Returns ``t``, ``V``, ``s`` (= σ(ΔV)), ``Vth`` on the grid.
    """
    from scipy.integrate import solve_ivp

    syn = system.synapse
    if not isinstance(syn, StaticSynapses):
        raise ModwormError(
            "static_reference_neural needs a system with StaticSynapses; got "
            f"{type(syn).__name__} (use modworm.engine.scipy_reference for the graded model)."
        )
    I_grid = np.asarray(I_grid_pA, dtype=float)
    T, _ = I_grid.shape
    t_grid = np.arange(T) * dt_s
    Vth_grid = np.asarray(system.resting_potential_mV(jnp.asarray(I_grid)))

    n = system.n
    V0 = np.asarray(V0_mV, float)
    # with channel neurons the state is V and the flattened gates (their steady state at V0)
    flat0, unravel = jax.flatten_util.ravel_pytree(system.channel_state(jnp.asarray(V0)))
    y0 = np.concatenate([V0, np.asarray(flat0, float)])

    @jax.jit
    def f(y, I, Vth):
        V, gates = y[:n], unravel(y[n:])
        s = syn.activity(V - Vth)
        dV = (-system.membrane_current_pA(V, s, gates) + I) / system.capacitance_nF
        if not system.channels:
            return dV
        dx, _ = jax.flatten_util.ravel_pytree(system.channel_derivatives(V, gates))
        return jnp.concatenate([dV, dx])

    jac = jax.jit(jax.jacfwd(f))

    def interp(t):
        k = min(int(np.floor(t / dt_s)), T - 2)
        w = (t - k * dt_s) / dt_s
        return (
            I_grid[k] + w * (I_grid[k + 1] - I_grid[k]),
            Vth_grid[k] + w * (Vth_grid[k + 1] - Vth_grid[k]),
        )

    sol = solve_ivp(
        lambda t, y: np.asarray(f(y, *interp(t))),
        (0.0, t_grid[-1]),
        y0,
        method=method,
        t_eval=t_grid,
        rtol=rtol,
        atol=atol,
        jac=lambda t, y: np.asarray(jac(y, *interp(t))),
    )
    if not sol.success:
        raise ModwormError(f"static_reference_neural: SciPy solve failed: {sol.message}")
    V = sol.y.T[:, :n]
    return {"t": t_grid, "V": V, "s": np.asarray(syn.activity(V - Vth_grid)), "Vth": Vth_grid}
