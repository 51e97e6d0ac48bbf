"""The staggered Crank–Nicolson integrator of the nervous system.

Checks (STYLE.md item 19; diffrax ``test_ode_order``, jaxley ``test_init_states`` and
``test_grad``): second-order convergence against a tight SciPy solve, the network at
rest stays at rest (and what "rest" means with the reference's rounded ``s_eq``),
``jit``/``vmap`` invariance over stacked systems, chunking invariance, and gradients
through the implicit linear solve against central finite differences.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.engine._grid import stimulus_grid, time_grid
from modworm.engine.neural_integrator import CrankNicolsonStaggered
from modworm.engine.scipy_reference import scipy_reference_neural
from modworm.engine.simulate import STARTUP_SUBSTEPS, simulate_neural
from modworm.neural.parameters import NeuralParameters
from modworm.neural.system import NervousSystem
from modworm.stimulus import Constant, Periodic

DT = 0.01
PLM = Constant(("PLML", "PLMR"), 2000.0)


def rel_rms(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


@eqx.filter_jit
def run_steps(integrator, system, V0, s0, I_rows):
    """Advance ``len(I_rows) - 1`` grid steps with ``integrator.init``/``step`` only.

    Returns ``(V, s, Vth)`` at the grid steps 1 … len(I_rows) - 1.
    """
    ops = integrator.prepare(system, DT)
    state = integrator.init(system, ops, V0, s0, I_rows[0])

    def body(st, k):
        I_a, I_b = I_rows[k], I_rows[k + 1]
        Vth_a = integrator.resting_potential(ops, I_a)
        Vth_b = integrator.resting_potential(ops, I_b)
        st, (V, s) = integrator.step(system, ops, st, I_a, I_b, Vth_a, Vth_b)
        return st, (V, s, Vth_b)

    _, out = jax.lax.scan(body, state, jnp.arange(I_rows.shape[0] - 1))
    return out


@pytest.fixture(scope="module")
def settled(base_system):
    """State of the base model after the 1 s transient under PLM stimulation (engine)."""
    ds = simulate_neural(base_system, duration_s=1.01, stimulus=PLM, seed=5)
    return ds["V"].values[-1].copy(), ds["s"].values[-1].copy()


# ------------------------------------------------------------------ construction


def test_integrator_rejects_bad_settings():
    with pytest.raises(ModwormError, match="substeps"):
        CrankNicolsonStaggered(substeps=0)
    with pytest.raises(ModwormError, match="substeps"):
        CrankNicolsonStaggered(substeps=1.5)
    with pytest.raises(ModwormError, match="max_iter"):
        CrankNicolsonStaggered(max_iter=0)
    assert CrankNicolsonStaggered().order() == 2


# ------------------------------------------------------------------ convergence order


VARYING = PLM + Periodic(("ASHL", "ASHR"), 800.0, 1.0, 0.25)


@pytest.mark.parametrize(
    ("stimulus", "duration"), [(PLM, 0.5), (VARYING, 0.3)], ids=["constant", "periodic"]
)
@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_convergence_order_is_two(base_system, settled, stimulus, duration, single_thread_blas):
    """Error vs h = dt/substeps (1, 2, 4, 8) after the transient: slope ≈ 2 (≥ 1.6).

    The time-varying case checks the treatment of the input within a grid step (linear
    interpolation, docs/equations.md §3) and of the moving Vth in the staggered activity update;
    its 1-substep error is pre-asymptotic (Crank–Nicolson rings on the stiff voltage
    modes driven by the grid-kinked input), so the slope over 1…8 exceeds 2 there.
    """
    V1, s1 = settled
    t = time_grid(duration, DT)
    I = stimulus_grid(stimulus, base_system.neurons, t)
    ref = scipy_reference_neural(base_system, I, DT, V1, s1, rtol=1e-11, atol=1e-9)
    substeps = np.array([1, 2, 4, 8])
    err_V, err_s = [], []
    for m in substeps:
        integ = CrankNicolsonStaggered(substeps=int(m), rtol=1e-13, atol_mV=1e-12)
        ds = simulate_neural(
            base_system,
            duration_s=duration,
            stimulus=stimulus,
            V0=V1,
            s0=s1,
            integrator=integ,
            startup_s=0.0,
        )
        err_V.append(np.max(np.abs(ds["V"].values - ref["V"])) / np.max(np.abs(ref["V"])))
        err_s.append(np.max(np.abs(ds["s"].values - ref["s"])))
    err_V, err_s = np.array(err_V), np.array(err_s)
    h = DT / substeps
    slope_V = np.polyfit(np.log(h), np.log(err_V), 1)[0]
    slope_s = np.polyfit(np.log(h), np.log(err_s), 1)[0]
    tail_V = np.polyfit(np.log(h[1:]), np.log(err_V[1:]), 1)[0]
    msg = (
        f"errors V {err_V}, s {err_s}; slopes V {slope_V:.3f} (2–8: {tail_V:.3f}), s {slope_s:.3f}"
    )
    assert np.all(np.diff(err_V) < 0) and np.all(np.diff(err_s) < 0), msg
    assert slope_V >= 1.6 and slope_s >= 1.6 and tail_V >= 1.6, msg
    assert abs(tail_V - CrankNicolsonStaggered().order()) < 0.3, msg


# ------------------------------------------------------------------ rest


def test_exact_rest_is_a_fixed_point(varshney):
    """With exact s_eq and no self-synapses, (V, s) = (Vth, s_eq) is an equilibrium."""
    assert np.trace(varshney.syn) == 0
    system = NervousSystem.from_connectome(
        varshney, NeuralParameters(resting_activity_decimals=None)
    )
    n = system.n
    Vth = np.asarray(system.resting_potential_mV(np.zeros(n)))
    s_eq = np.asarray(system.synapse.resting_activity())
    p = NeuralParameters()
    np.testing.assert_allclose(
        s_eq, p.rise_rate_per_s / (p.rise_rate_per_s + 2 * p.decay_rate_per_s)
    )
    dV, ds = system.derivatives(Vth, s_eq, np.zeros(n), Vth)
    assert np.max(np.abs(dV)) < 1e-9 and np.max(np.abs(ds)) < 1e-12
    out = simulate_neural(system, duration_s=1.0, V0=Vth, s0=s_eq)
    drift_V = float(np.max(np.abs(out["V"].values - Vth)))
    drift_s = float(np.max(np.abs(out["s"].values - s_eq)))
    assert drift_V < 1e-9, f"V left rest by {drift_V:.2e} mV"
    assert drift_s < 1e-12, f"s left rest by {drift_s:.2e}"
    np.testing.assert_allclose(out["Vth"].values, np.broadcast_to(Vth, (100, n)), atol=1e-12)


def test_reference_rest_drifts_as_the_oracle(base_system, single_thread_blas):
    """Base model (s_eq rounded to 0.0909): (Vth, s_eq) is *not* an equilibrium.

    At ΔV = 0, Eq. 4 gives ds/dt = a_r/2 (1 − s_eq) − a_d s_eq ≠ 0 because the true
    equilibrium is a_r/2 / (a_r/2 + a_d) = 0.090909…; the network drifts slowly (≈ 1e-3
    mV in 2 s). The engine must follow that drift as the tight SciPy solve does.
    """
    system = base_system
    n = system.n
    p = NeuralParameters()
    Vth = np.asarray(system.resting_potential_mV(np.zeros(n)))
    s_eq = np.full(n, 0.0909)
    np.testing.assert_allclose(np.asarray(system.synapse.resting_activity()), s_eq, rtol=0)
    dV, ds = system.derivatives(Vth, s_eq, np.zeros(n), Vth)
    expected = p.rise_rate_per_s / 2 * (1 - 0.0909) - p.decay_rate_per_s * 0.0909
    assert expected > 1e-5
    np.testing.assert_allclose(np.asarray(ds), expected, rtol=1e-9)
    assert np.max(np.abs(dV)) < 1e-9  # no self-synapses in this connectome

    duration = 2.0
    t = time_grid(duration, DT)
    out = simulate_neural(system, duration_s=duration, V0=Vth, s0=s_eq)
    ref = scipy_reference_neural(
        system, np.zeros((len(t), n)), DT, Vth, s_eq, rtol=1e-10, atol=1e-12
    )
    drift, drift_ref = out["V"].values - Vth, ref["V"] - Vth
    assert np.max(np.abs(drift_ref)) > 1e-4  # the drift is real …
    err = rel_rms(drift, drift_ref)
    assert err < 1e-3, f"drift from rest differs from the oracle by {err:.2e} (relative rms)"
    err_s = rel_rms(out["s"].values - s_eq, ref["s"] - s_eq)
    assert err_s < 1e-3, f"s drift differs from the oracle by {err_s:.2e}"
    # … and s approaches the true equilibrium from below where ΔV stays ~0.
    assert np.all(out["s"].values[-1] > 0.0909)


def test_large_initial_synaptic_activity_is_integrated(base_system, single_thread_blas):
    """s(0) = 0.5 is a valid state (Eq. 4 relaxes it below a_r/(a_r + a_d) within ~0.3 s)."""
    n = base_system.n
    V0, s0 = np.zeros(n), np.full(n, 0.5)
    ds = simulate_neural(base_system, duration_s=0.3, stimulus=PLM, V0=V0, s0=s0)
    t = time_grid(0.3, DT)
    ref = scipy_reference_neural(
        base_system, stimulus_grid(PLM, base_system.neurons, t), DT, V0, s0
    )
    err = rel_rms(ds["V"].values, ref["V"])
    assert err <= 0.02, f"V relative rms error over 0–0.3 s = {err:.3%}"


# ------------------------------------------------------------------ jit / vmap / chunks


def test_eager_step_agrees_with_the_jitted_driver(base_system, settled):
    """``init`` + ``step`` run eagerly = the first grid step of ``simulate_neural`` (jit, scan)."""
    integ = CrankNicolsonStaggered()
    V1, s1 = (jnp.asarray(x) for x in settled)
    I = jnp.asarray(stimulus_grid(PLM, base_system.neurons, np.array([0.0, DT])))
    ops = integ.prepare(base_system, DT)
    st = integ.init(base_system, ops, V1, s1, I[0])
    Vth = integ.resting_potential(ops, I[0])
    _, (V_e, s_e) = integ.step(base_system, ops, st, I[0], I[1], Vth, Vth)
    ds = simulate_neural(
        base_system, duration_s=2 * DT, stimulus=PLM, V0=settled[0], s0=settled[1], startup_s=0.0
    )
    np.testing.assert_allclose(ds["V"].values[1], V_e, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(ds["s"].values[1], s_e, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ds["Vth"].values[1], Vth, rtol=1e-13, atol=1e-10)
    assert np.max(np.abs(V_e - V1)) > 1e-3  # the step did something


def _same_static(a: NervousSystem, b: NervousSystem) -> NervousSystem:
    """``b`` with ``a``'s static config, so that the two pytrees can be stacked."""
    return b.replace(config=a.config)


def test_vmap_over_stacked_ablated_systems(base_system, settled):
    """A vmapped chunk over two ablated systems equals the two runs done separately."""
    sys_a = base_system.ablate(["AVBL", "AVBR"])
    sys_b = _same_static(sys_a, base_system.ablate(["AVAL", "AVAR"]))
    arr_a, static_a = eqx.partition(sys_a, eqx.is_array)
    arr_b, static_b = eqx.partition(sys_b, eqx.is_array)
    assert jax.tree_util.tree_structure(static_a) == jax.tree_util.tree_structure(static_b)
    stack = jax.tree_util.tree_map(lambda x, y: jnp.stack([x, y]), arr_a, arr_b)
    stacked = eqx.combine(stack, static_a)

    V1, s1 = (jnp.asarray(x) for x in settled)
    duration = 0.3
    t = time_grid(duration, DT)
    I = jnp.asarray(stimulus_grid(PLM, base_system.neurons, t))
    integ = CrankNicolsonStaggered()
    V_ab, s_ab, Vth_ab = eqx.filter_vmap(lambda sy: run_steps(integ, sy, V1, s1, I))(stacked)
    assert V_ab.shape == (2, len(t) - 1, base_system.n)

    for k, sy in enumerate((sys_a, sys_b)):
        V, s, Vth = run_steps(integ, sy, V1, s1, I)
        np.testing.assert_allclose(V_ab[k], V, rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(s_ab[k], s, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(Vth_ab[k], Vth, rtol=1e-12, atol=1e-9)
    # the two systems really differ (otherwise the test would prove nothing)
    assert np.max(np.abs(V_ab[0] - V_ab[1])) > 1.0


def test_chunking_and_progress_do_not_change_results(base_system):
    kw = dict(duration_s=0.6, stimulus=PLM, seed=2)
    a = simulate_neural(base_system, chunk_s=1.0, **kw)
    calls = []
    b = simulate_neural(base_system, chunk_s=0.13, progress=lambda d, T: calls.append((d, T)), **kw)
    np.testing.assert_allclose(a["V"].values, b["V"].values, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a["s"].values, b["s"].values, rtol=1e-12, atol=1e-15)
    done = [d for d, _ in calls]
    assert done == sorted(done) and len(calls) >= 4
    assert done[-1] == pytest.approx(0.59) and all(T == pytest.approx(0.59) for _, T in calls)


def test_startup_phase_is_a_finer_integration_of_the_same_equations(base_system, settled):
    """Start-up with STARTUP_SUBSTEPS ≡ a run with that many substeps (first 0.2 s)."""
    V1, s1 = settled
    kw = dict(duration_s=0.25, stimulus=PLM, V0=V1, s0=s1)
    a = simulate_neural(base_system, startup_s=0.2, **kw)
    b = simulate_neural(
        base_system,
        startup_s=0.0,
        integrator=CrankNicolsonStaggered(substeps=STARTUP_SUBSTEPS),
        **kw,
    )
    np.testing.assert_allclose(a["V"].values[:21], b["V"].values[:21], rtol=1e-9, atol=1e-6)
    assert rel_rms(a["V"].values, b["V"].values) < 1e-5


# ------------------------------------------------------------------ gradients


def _end_dv(system, integ, V1, s1, I, k):
    V, _, Vth = run_steps(integ, system, V1, s1, I)
    return V[-1, k] - Vth[-1, k]


def _scaled(system, x):
    """``system`` with synaptic weights × x[0] and leak conductance = x[1] (nS)."""
    w = system.synapse.weights_nS
    g = system.currents[0].conductance_nS
    system = eqx.tree_at(lambda s: s.synapse.weights_nS, system, w * x[0])
    return eqx.tree_at(lambda s: s.currents[0].conductance_nS, system, g * 0 + x[1])


def test_gradient_matches_central_differences(base_system, settled):
    """d ΔV_AVAL(0.3 s) / dθ (θ = synaptic scale, G_c) by jax.grad vs central differences.

    The linear solves are ``jax.lax.custom_linear_solve`` (implicit differentiation);
    the forward solve is made tight so that finite differences resolve 1e-4.
    """
    V1, s1 = (jnp.asarray(x) for x in settled)
    t = time_grid(0.3, DT)
    I = jnp.asarray(stimulus_grid(PLM, base_system.neurons, t))
    k = base_system.index("AVAL")
    integ = CrankNicolsonStaggered(rtol=1e-13, atol_mV=1e-12)
    assert type(base_system.currents[0]).__name__ == "LeakCurrent"

    def f(x):
        return _end_dv(_scaled(base_system, x), integ, V1, s1, I, k)

    x0 = jnp.array([1.0, NeuralParameters().leak_conductance_nS])
    grad = np.asarray(jax.jit(jax.grad(f))(x0))
    fj = jax.jit(f)
    for i, what in enumerate(("synapse_scale", "leak_conductance_nS")):
        h = 1e-5 * float(x0[i])
        e = jnp.zeros(2).at[i].set(h)
        fd = float((fj(x0 + e) - fj(x0 - e)) / (2 * h))
        err = abs(grad[i] - fd) / abs(fd)
        assert abs(fd) * float(x0[i]) > 1e-3, f"the scalar hardly depends on {what}"
        assert err < 1e-4, f"{what}: grad {grad[i]:.8g} vs central diff. {fd:.8g}: rel {err:.2e}"


@pytest.mark.slow
def test_gradient_with_default_tolerance(base_system, settled):
    """The default integrator's gradient is accurate enough for optimisation (1e-3)."""
    V1, s1 = (jnp.asarray(x) for x in settled)
    t = time_grid(0.3, DT)
    I = jnp.asarray(stimulus_grid(PLM, base_system.neurons, t))
    k = base_system.index("AVAL")
    x0 = jnp.array([1.0, NeuralParameters().leak_conductance_nS])

    def g(integ):
        return np.asarray(
            jax.jit(jax.grad(lambda x: _end_dv(_scaled(base_system, x), integ, V1, s1, I, k)))(x0)
        )

    g_tight = g(CrankNicolsonStaggered(rtol=1e-13, atol_mV=1e-12))
    g_def = g(CrankNicolsonStaggered())
    np.testing.assert_allclose(g_def, g_tight, rtol=1e-3)
