"""The nervous-system modules and their composition (docs/equations.md §2, Eqs. 1–5).

Analytic cases (leak relaxation, gap-junction antisymmetry and charge conservation,
synapse signs, the exact activity update), the resting-potential solve with the
reference's self-synapse quirk against a hand-built matrix, ablations and polarity,
parameter validation, replacing a module, and invariance under the build route.
Everything is compared with formulas written here from docs/equations.md, never with numbers
produced by the code under test.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError, UnknownNameError
from modworm.data import Connectome
from modworm.engine.neural_integrator import CrankNicolsonStaggered
from modworm.engine.simulate import simulate_neural
from modworm.neural._abstract import AbstractSynapse, SynapticTerms
from modworm.neural.gap_junction import GapJunctions
from modworm.neural.leak import LeakCurrent
from modworm.neural.parameters import BASE_PARAMETERS, NeuralParameters
from modworm.neural.synapse import GradedSynapses
from modworm.neural.system import NervousSystem

P = BASE_PARAMETERS


# ----------------------------------------------------------------------------- helpers


def toy_connectome(self_synapse: float = 2.0) -> Connectome:
    """Three neurons: a gap pair, a self-gap, reciprocal synapses, a self-synapse.

    AVAL ↔ AVAR: 2 gap junctions; AVBL: 1 self-gap. Synapses (pre → post): AVAL → AVAR
    (3), AVAR → AVAL (1), AVAR → AVBL (1), AVBL → AVBL (``self_synapse``). AVAR is
    inhibitory.
    """
    gap = np.array([[0, 2, 0], [2, 0, 0], [0, 0, 1]], float)
    syn = np.zeros((3, 3))
    syn[0, 1], syn[1, 0], syn[1, 2], syn[2, 2] = 3, 1, 1, self_synapse
    return Connectome(
        name="toy",
        neurons=("AVAL", "AVAR", "AVBL"),
        gap=gap,
        syn=syn,
        inhibitory=np.array([False, True, False]),
    )


def hand_weights(conn, params=P, polarity=None):
    """W^g, W^s and E of docs/equations.md §2, written from the counts."""
    Wg = params.gap_conductance_nS * np.asarray(conn.gap, float)
    Ws = params.synapse_conductance_nS * np.asarray(conn.syn, float).T  # Ws[i, j]: j → i
    n = len(conn.neurons)
    if polarity is None:
        E = np.empty((n, n))
        for j in range(n):
            inh = bool(conn.inhibitory[j])
            E[:, j] = params.inhibitory_reversal_mV if inh else params.excitatory_reversal_mV
    else:
        E = np.asarray(polarity, float)
    return Wg, Ws, E


def hand_derivatives(conn, V, s, I, Vth, V_E=0.0, params=P, polarity=None):
    """Eqs. 1–5 with explicit sums (docs/equations.md §2, §6 for V_E)."""
    Wg, Ws, E = hand_weights(conn, params, polarity)
    Vsp = V + V_E
    I_leak = params.leak_conductance_nS * (Vsp - params.leak_reversal_mV)
    I_gap = (Wg * (Vsp[:, None] - Vsp[None, :])).sum(axis=1)
    I_syn = (Ws * s[None, :] * (Vsp[:, None] - E)).sum(axis=1)
    dV = (-(I_leak + I_gap + I_syn) + I) / params.capacitance_nF
    phi = 1.0 / (1.0 + np.exp(-params.sigmoid_slope_per_mV * (Vsp - Vth)))
    ds = params.rise_rate_per_s * phi * (1 - s) - params.decay_rate_per_s * s
    return dV, ds


def hand_resting(conn, I=0.0, params=P, s_eq=0.0909, polarity=None):
    """Vth of docs/equations.md §2 with the reference quirk: d excludes j = i, b includes it."""
    Wg, Ws, E = hand_weights(conn, params, polarity)
    n = len(conn.neurons)
    L = np.diag(Wg.sum(axis=1)) - Wg
    d = np.array([s_eq * sum(Ws[i, j] for j in range(n) if j != i) for i in range(n)])
    b = np.array([s_eq * sum(Ws[i, j] * E[i, j] for j in range(n)) for i in range(n)])
    A = params.leak_conductance_nS * np.eye(n) + L + np.diag(d)
    rhs = params.leak_conductance_nS * params.leak_reversal_mV + b + np.asarray(I, float)
    return np.linalg.solve(A, rhs.T).T if np.ndim(rhs) > 1 else np.linalg.solve(A, rhs)


def gap_weights(system):
    (gap,) = [c for c in system.currents if isinstance(c, GapJunctions)]
    return np.asarray(gap.weights_nS)


def random_state(n, seed=0):
    rng = np.random.default_rng(seed)
    V = rng.normal(-20.0, 30.0, n)
    s = rng.uniform(0.0, 1.0 / 6.0, n)
    I = rng.normal(0.0, 200.0, n)
    Vth = rng.normal(-20.0, 10.0, n)
    return V, s, I, Vth


# ----------------------------------------------------------------------------- parameters


def test_base_parameters_are_the_table_of_model_md():
    assert P.capacitance_nF == 0.0015
    assert P.leak_conductance_nS == 0.01
    assert P.leak_reversal_mV == -35.0
    assert P.gap_conductance_nS == 0.1
    assert P.synapse_conductance_nS == 0.1
    assert (P.excitatory_reversal_mV, P.inhibitory_reversal_mV) == (0.0, -48.0)
    assert P.rise_rate_per_s == pytest.approx(1 / 1.5, rel=1e-15)
    assert P.decay_rate_per_s == pytest.approx(5 / 1.5, rel=1e-15)
    assert P.sigmoid_slope_per_mV == 0.125
    assert P.resting_activity == 0.0909
    exact = NeuralParameters(resting_activity_decimals=None).resting_activity
    assert exact == pytest.approx((1 / 1.5) / (1 / 1.5 + 2 * 5 / 1.5), rel=1e-15)
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.capacitance_nF = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("capacitance_nF", -0.0015, r"capacitance_nF must be > 0; got -0\.0015"),
        ("capacitance_nF", 0.0, r"capacitance_nF must be > 0"),
        ("leak_conductance_nS", 0.0, r"leak_conductance_nS must be > 0"),
        ("gap_conductance_nS", -0.1, r"gap_conductance_nS must be >= 0"),
        ("synapse_conductance_nS", -1.0, r"synapse_conductance_nS must be >= 0"),
        ("rise_rate_per_s", 0.0, r"rise_rate_per_s must be > 0"),
        ("decay_rate_per_s", -1.0, r"decay_rate_per_s must be > 0"),
        ("sigmoid_slope_per_mV", 0.0, r"sigmoid_slope_per_mV must be > 0"),
        ("leak_reversal_mV", float("nan"), r"leak_reversal_mV must be a finite number"),
        ("capacitance_nF", float("inf"), r"capacitance_nF must be a finite number"),
        ("inhibitory_reversal_mV", "-48", r"inhibitory_reversal_mV must be a finite number"),
        ("resting_activity_decimals", -1, r"resting_activity_decimals must be None or an integer"),
        ("resting_activity_decimals", 2.5, r"resting_activity_decimals"),
    ],
)
def test_parameters_are_validated(field, value, match):
    with pytest.raises(ModwormError, match=match):
        NeuralParameters(**{field: value})


@pytest.mark.parametrize("field", ["capacitance_nF", "resting_activity_decimals"])
def test_parameters_refuse_booleans(field):
    with pytest.raises(ModwormError, match=field):
        NeuralParameters(**{field: True})


def test_parameters_are_keyword_only():
    with pytest.raises(TypeError):
        NeuralParameters(0.0015)  # type: ignore[misc]


# ----------------------------------------------------------------------------- leak


def single_neuron(params=P) -> NervousSystem:
    conn = Connectome(
        name="one",
        neurons=("AVAL",),
        gap=np.zeros((1, 1)),
        syn=np.zeros((1, 1)),
        inhibitory=np.array([False]),
    )
    return NervousSystem.from_connectome(conn, params)


def test_leak_current_formula_and_terms():
    G, E = jnp.array([0.01, 0.02]), jnp.array([-35.0, -60.0])
    leak = LeakCurrent(conductance_nS=G, reversal_mV=E)
    V = jnp.array([10.0, -70.0])
    # V - E is exact for these values (45, -10); one rounded product on each side:
    # <= 2u = 2.2e-16 relative (u = 2^-53) < 1e-15
    np.testing.assert_allclose(leak.current_pA(V), [0.01 * 45.0, 0.02 * -10.0], rtol=1e-15)
    assert leak.matrix_nS() is None
    np.testing.assert_allclose(leak.diagonal_nS() * V - leak.offset_pA(), leak.current_pA(V))
    with pytest.raises(ValueError, match="same shape"):
        LeakCurrent(conductance_nS=jnp.ones(3), reversal_mV=jnp.ones(2))


@pytest.mark.parametrize(
    ("params", "I_pA"),
    [(P, 0.0), (NeuralParameters(capacitance_nF=0.002, leak_conductance_nS=0.04), -3.0)],
)
def test_leak_relaxes_to_reversal_with_tau_C_over_G(params, I_pA):
    """An isolated neuron: V(t) = V∞ + (V0 − V∞) e^{−t/τ}, τ = C/G_c, V∞ = E_c + I/G_c."""
    system = single_neuron(params)
    tau = params.capacitance_nF / params.leak_conductance_nS
    V_inf = params.leak_reversal_mV + I_pA / params.leak_conductance_nS
    V0 = np.array([40.0])
    ds = simulate_neural(
        system,
        duration_s=1.0,
        stimulus={"AVAL": I_pA},
        V0=V0,
        s0=np.zeros(1),
        integrator=CrankNicolsonStaggered(substeps=16),
    )
    t = ds["time"].values
    exact = V_inf + (V0[0] - V_inf) * np.exp(-t / tau)
    np.testing.assert_allclose(ds["V"].values[:, 0], exact, rtol=0, atol=1e-4 * abs(V0[0] - V_inf))
    np.testing.assert_allclose(ds["Vth"].values[:, 0], V_inf, rtol=1e-12)
    # half-life read off the trajectory: τ ln 2
    k = np.argmax(np.abs(ds["V"].values[:, 0] - V_inf) < 0.5 * abs(V0[0] - V_inf))
    assert t[k - 1] < tau * np.log(2) <= t[k]


def test_leak_crank_nicolson_amplification_factor():
    """One CN step of the leak multiplies V − E_c by (1 − a)/(1 + a), a = h G_c / 2C."""
    system = single_neuron()
    ds = simulate_neural(
        system,
        duration_s=0.2,
        V0=np.array([0.0]),
        s0=np.zeros(1),
        integrator=CrankNicolsonStaggered(substeps=1, rtol=1e-14, atol_mV=1e-14),
        startup_s=0.0,
    )
    a = 0.01 * P.leak_conductance_nS / (2 * P.capacitance_nF)
    k = np.arange(ds.sizes["time"])
    expected = P.leak_reversal_mV + (0.0 - P.leak_reversal_mV) * ((1 - a) / (1 + a)) ** k
    np.testing.assert_allclose(ds["V"].values[:, 0], expected, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- gap junctions


def test_gap_junction_current_is_antisymmetric_and_conserves_charge(varshney):
    W = P.gap_conductance_nS * np.asarray(varshney.gap)
    gap = GapJunctions(weights_nS=jnp.asarray(W))
    V = np.random.default_rng(1).normal(-30.0, 40.0, varshney.n)
    I = np.asarray(gap.current_pA(jnp.asarray(V)))
    np.testing.assert_allclose(
        I, (W * (V[:, None] - V[None, :])).sum(axis=1), rtol=1e-12, atol=1e-9
    )
    assert abs(I.sum()) <= 1e-12 * np.abs(I).sum()  # Σ I = 0
    np.testing.assert_allclose(
        np.asarray(gap.current_pA(jnp.full(varshney.n, -17.3))), 0.0, atol=1e-12
    )
    np.testing.assert_allclose(np.asarray(gap.matrix_nS() @ V), I, rtol=1e-12, atol=1e-9)
    assert np.all(np.asarray(gap.diagonal_nS()) == 0) and np.all(np.asarray(gap.offset_pA()) == 0)


def test_gap_junction_pair_and_self_junction():
    W = jnp.array([[0.7, 0.3], [0.3, 0.0]])  # a self-junction on neuron 0 carries no current
    I = np.asarray(GapJunctions(weights_nS=W).current_pA(jnp.array([10.0, -5.0])))
    # the package computes rowsum·V - W@V (u = 2^-53): for neuron 0, 1.0·10 - (0.7·10 +
    # 0.3·(-5)) = 10 - 5.5, errors <= 10u (row sum) + 10u + 7u + 1.5u + 5.5u + 4.5u
    # (products, sums, difference) = 38.5u absolute, 8.6u relative to 4.5; the expected
    # value is one product (<= u): <= 9.6u = 1.07e-15 -> 2e-15 (neuron 1: <= 3u)
    np.testing.assert_allclose(I, [0.3 * 15.0, -0.3 * 15.0], rtol=2e-15)
    with pytest.raises(ValueError, match="square"):
        GapJunctions(weights_nS=jnp.ones((2, 3)))


# ----------------------------------------------------------------------------- synapses


def test_graded_synapse_current_and_terms(varshney):
    system = NervousSystem.from_connectome(varshney)
    syn = system.synapse
    _, Ws, E = hand_weights(varshney)
    V, s, _, _ = random_state(varshney.n, seed=2)
    I = np.asarray(syn.current_pA(jnp.asarray(V), jnp.asarray(s)))
    np.testing.assert_allclose(
        I, (Ws * s[None, :] * (V[:, None] - E)).sum(1), rtol=1e-11, atol=1e-9
    )
    g, j = syn.prepare()(jnp.asarray(s))
    np.testing.assert_allclose(np.asarray(g) * V - np.asarray(j), I, rtol=1e-11, atol=1e-9)
    with pytest.raises(ValueError, match="square"):
        GradedSynapses(
            weights_nS=jnp.ones((2, 2)),
            reversal_mV=jnp.ones((2, 3)),
            rise_rate_per_s=jnp.asarray(1.0),
            decay_rate_per_s=jnp.asarray(1.0),
            sigmoid_slope_per_mV=jnp.asarray(1.0),
            resting_s=jnp.asarray(0.1),
        )


@pytest.mark.parametrize(("inhibitory", "sign"), [(False, +1), (True, -1)])
def test_synapse_sign_follows_presynaptic_type(inhibitory, sign):
    """AVAL → AVAR at V_post = −35 mV: E_exc = 0 depolarises, E_inh = −48 mV hyperpolarises."""
    syn = np.zeros((2, 2))
    syn[0, 1] = 4.0  # row = presynaptic AVAL, column = postsynaptic AVAR
    conn = Connectome(
        name="pair",
        neurons=("AVAL", "AVAR"),
        gap=np.zeros((2, 2)),
        syn=syn,
        inhibitory=np.array([inhibitory, False]),
    )
    system = NervousSystem.from_connectome(conn)
    V, s = jnp.array([-35.0, -35.0]), jnp.array([0.1, 0.1])
    dV, _ = system.derivatives(V, s, jnp.zeros(2), V)
    dV0, _ = system.replace(
        synapse=eqx.tree_at(lambda m: m.weights_nS, system.synapse, system.synapse.weights_nS * 0)
    ).derivatives(V, s, jnp.zeros(2), V)
    effect = np.asarray(dV - dV0)
    assert effect[0] == 0.0  # the presynaptic neuron receives nothing
    E = P.inhibitory_reversal_mV if inhibitory else P.excitatory_reversal_mV
    expected = -(0.4 * 0.1 * (-35.0 - E)) / P.capacitance_nF
    assert np.sign(effect[1]) == sign
    np.testing.assert_allclose(effect[1], expected, rtol=1e-12)


def test_activity_derivative_formula():
    syn = NervousSystem.from_connectome(toy_connectome()).synapse
    s = jnp.array([0.0, 0.05, 0.15])
    dV = jnp.array([-40.0, 0.0, 25.0])
    phi = 1 / (1 + np.exp(-0.125 * np.asarray(dV)))
    expected = P.rise_rate_per_s * phi * (1 - np.asarray(s)) - P.decay_rate_per_s * np.asarray(s)
    np.testing.assert_allclose(np.asarray(syn.activity_derivative(s, dV)), expected, rtol=1e-13)


def _rk4(f, y, dt, n):
    h = dt / n
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 0.3])
def test_advance_activity_is_the_exact_solution_of_eq4(dt):
    syn = NervousSystem.from_connectome(toy_connectome()).synapse
    rng = np.random.default_rng(4)
    s0 = rng.uniform(0.0, 0.2, 50)
    dV = rng.uniform(-80.0, 80.0, 50)
    ar, ad, beta = P.rise_rate_per_s, P.decay_rate_per_s, P.sigmoid_slope_per_mV
    phi = 1 / (1 + np.exp(-beta * dV))
    fine = _rk4(lambda s: ar * phi * (1 - s) - ad * s, s0, dt, 2000)
    syn50 = eqx.tree_at(lambda m: m.weights_nS, syn, jnp.zeros((50, 50)))
    got = np.asarray(syn50.advance_activity(jnp.asarray(s0), jnp.asarray(dV), dt))
    np.testing.assert_allclose(got, fine, rtol=1e-11, atol=1e-14)


def test_activity_stays_within_its_bounds():
    """0 ≤ s ≤ a_r/(a_r + a_d) is invariant under the update, for any ΔV and step."""
    syn = NervousSystem.from_connectome(toy_connectome()).synapse
    upper = P.rise_rate_per_s / (P.rise_rate_per_s + P.decay_rate_per_s)
    rng = np.random.default_rng(5)
    s = jnp.asarray(rng.uniform(0.0, upper, 3))
    for dt in (1e-4, 1e-2, 1.0, 100.0):
        for _ in range(20):
            dV = jnp.asarray(rng.choice([-1e6, -50.0, 0.0, 50.0, 1e6], 3))
            s = syn.advance_activity(s, dV, dt)
            assert np.all(np.asarray(s) >= 0.0) and np.all(np.asarray(s) <= upper * (1 + 1e-15))
    s_top = syn.advance_activity(jnp.full(3, 0.0), jnp.full(3, 1e6), 100.0)
    # e^(-k·100 s) underflows to 0 and σ(huge) = 1, so s = a_r/(a_r + a_d): <= 2 roundings
    # per side (u = 2^-53 each), <= 4u = 4.4e-16 relative < 1e-14
    np.testing.assert_allclose(np.asarray(s_top), upper, rtol=1e-14)


def test_activity_stays_bounded_in_a_simulation():
    system = NervousSystem.from_connectome(toy_connectome())
    upper = P.rise_rate_per_s / (P.rise_rate_per_s + P.decay_rate_per_s)
    ds = simulate_neural(system, duration_s=2.0, stimulus={"AVAL": 5000.0, "AVBL": -3000.0}, seed=3)
    s = ds["s"].values
    assert s.max() <= upper and s.max() > 0.5 * upper  # AVAL is driven hard: s near the top
    assert s.min() >= min(0.0, s[0].min())


# ----------------------------------------------------------------------------- resting solve


@pytest.mark.parametrize("I", [np.zeros(3), np.array([10.0, -5.0, 3.0])])
def test_resting_potential_reproduces_the_reference_quirk(I):
    """(G_c I + L + diag(d)) Vth = G_c E_c + b + I, d without, b with self-synapses."""
    conn = toy_connectome(self_synapse=2.0)
    system = NervousSystem.from_connectome(conn)
    Vth = np.asarray(system.resting_potential_mV(jnp.asarray(I)))
    np.testing.assert_allclose(Vth, hand_resting(conn, I), rtol=1e-12)
    # the quirk matters in this example: including j = i in d gives another answer
    Wg, Ws, E = hand_weights(conn)
    L = np.diag(Wg.sum(1)) - Wg
    A = P.leak_conductance_nS * np.eye(3) + L + np.diag(0.0909 * Ws.sum(1))
    b = 0.0909 * (Ws * E).sum(1)
    consistent = np.linalg.solve(A, P.leak_conductance_nS * P.leak_reversal_mV + b + I)
    assert np.max(np.abs(consistent - Vth)) > 1e-3
    # the solve broadcasts over a leading time axis
    I_t = np.stack([I, 2 * I, I + 1.0])
    np.testing.assert_allclose(
        np.asarray(system.resting_potential_mV(jnp.asarray(I_t))),
        hand_resting(conn, I_t),
        rtol=1e-12,
    )


def test_residual_at_rest_is_the_self_synapse_current():
    """At V = Vth, s = s_eq the quirk leaves a residual current on self-synapsing neurons.

    I_syn(Vth, s_eq) − (d ∘ Vth − b) = s_eq W_ii Vth_i, so dV_i/dt = −s_eq W_ii Vth_i / C
    (zero for every neuron without a self-synapse).
    """
    conn = toy_connectome(self_synapse=2.0)
    system = NervousSystem.from_connectome(conn)
    Vth = np.asarray(system.resting_potential_mV(jnp.zeros(3)))
    dV, _ = system.derivatives(
        jnp.asarray(Vth), jnp.full(3, 0.0909), jnp.zeros(3), jnp.asarray(Vth)
    )
    W_self = P.synapse_conductance_nS * np.diag(conn.syn)
    np.testing.assert_allclose(np.asarray(dV), -0.0909 * W_self * Vth / P.capacitance_nF, atol=1e-9)
    assert abs(float(dV[2])) > 1.0


def test_resting_potential_of_the_base_model_against_hand_solve(varshney, cook):
    for conn in (varshney, cook):
        system = NervousSystem.from_connectome(conn)
        I = np.zeros(conn.n)
        I[list(conn.indices(["PLML", "PLMR"]))] = 2000.0
        np.testing.assert_allclose(
            np.asarray(system.resting_potential_mV(jnp.asarray(I))),
            hand_resting(conn, I),
            rtol=1e-10,
        )


def test_ablation_changes_the_resting_potentials(varshney):
    base = NervousSystem.from_connectome(varshney)
    ablated = base.ablate(["AVAL"])
    I = np.zeros(varshney.n)
    k = base.index("AVAL")
    I[k] = 100.0
    v0 = np.asarray(base.resting_potential_mV(jnp.asarray(I)))
    v1 = np.asarray(ablated.resting_potential_mV(jnp.asarray(I)))
    # the isolated neuron rests where its leak balances the input
    np.testing.assert_allclose(
        v1[k], P.leak_reversal_mV + 100.0 / P.leak_conductance_nS, rtol=1e-12
    )
    assert abs(v0[k] - v1[k]) > 1.0
    partners = np.nonzero((varshney.gap[k] > 0) | (varshney.syn[k] > 0))[0]
    assert np.all(np.abs(v1[partners] - v0[partners]) > 1e-6)
    np.testing.assert_allclose(v1, hand_resting(varshney.ablate(["AVAL"]), I), rtol=1e-10)


# ----------------------------------------------------------------------------- ablation


def test_ablation_zeroes_exactly_the_rows_and_columns(varshney):
    base = NervousSystem.from_connectome(varshney)
    names = ["AVBL", "VB1", "DD06"]  # one-digit spelling accepted
    ablated = base.ablate(names)
    idx = [varshney.index(n) for n in ("AVBL", "VB01", "DD06")]
    mask = np.ones(varshney.n, bool)
    mask[idx] = False
    keep = np.outer(mask, mask)
    for before, after in (
        (gap_weights(base), gap_weights(ablated)),
        (np.asarray(base.synapse.weights_nS), np.asarray(ablated.synapse.weights_nS)),
    ):
        assert np.all(before[idx].sum(1) + before[:, idx].sum(0) > 0)  # there was something
        assert np.all(after[~keep] == 0)
        np.testing.assert_array_equal(after[keep], before[keep])
    np.testing.assert_array_equal(ablated.synapse.reversal_mV, base.synapse.reversal_mV)
    np.testing.assert_array_equal(ablated.capacitance_nF, base.capacitance_nF)
    np.testing.assert_array_equal(
        ablated.currents[0].conductance_nS, base.currents[0].conductance_nS
    )
    assert ablated.neurons == base.neurons
    assert ablated.config["ablated_neurons"] == ["AVBL", "VB01", "DD06"]
    assert base.config["ablated_neurons"] == []  # the original is untouched


def test_ablation_build_routes_agree(varshney):
    names = ["AVAL", "AVAR"]
    a = NervousSystem.from_connectome(varshney).ablate(names)
    b = NervousSystem.from_connectome(varshney, ablate=names)
    c = NervousSystem.from_connectome(varshney.ablate(names))
    for other in (b, c):
        np.testing.assert_array_equal(gap_weights(a), gap_weights(other))
        np.testing.assert_array_equal(a.synapse.weights_nS, other.synapse.weights_nS)
    with pytest.raises(UnknownNameError, match="AVAL"):
        NervousSystem.from_connectome(varshney).ablate(["AVAX"])


@pytest.mark.parametrize("kind", ["syn", "gap", "both"])
def test_ablate_connection_removes_one_entry(varshney, kind):
    pre, post = "AVAL", "AVAR"  # synapses both ways and 5 gap junctions between them
    base = NervousSystem.from_connectome(varshney)
    cut = base.ablate_connection(pre, post, kind)
    i, j = base.index(post), base.index(pre)
    Ws0, Ws1 = np.asarray(base.synapse.weights_nS), np.asarray(cut.synapse.weights_nS)
    Wg0, Wg1 = gap_weights(base), gap_weights(cut)
    assert Ws0[i, j] > 0 and Ws0[j, i] > 0 and Wg0[i, j] > 0
    syn_mask = np.ones_like(Ws0, bool)
    gap_mask = np.ones_like(Wg0, bool)
    if kind in ("syn", "both"):
        syn_mask[i, j] = False
    if kind in ("gap", "both"):
        gap_mask[i, j] = gap_mask[j, i] = False
    np.testing.assert_array_equal(Ws1[syn_mask], Ws0[syn_mask])
    np.testing.assert_array_equal(Wg1[gap_mask], Wg0[gap_mask])
    assert np.all(Ws1[~syn_mask] == 0) and np.all(Wg1[~gap_mask] == 0)
    assert cut.config["ablated_connections"] == [["AVAL", "AVAR", kind]]


def test_ablate_connection_rejects_bad_kind(varshney):
    with pytest.raises(ModwormError, match="kind must be 'syn', 'gap' or 'both'; got 'chem'"):
        NervousSystem.from_connectome(varshney).ablate_connection("AVAL", "AVAR", "chem")


# ----------------------------------------------------------------------------- polarity


def test_polarity_matrix_is_used_per_connection(varshney):
    n = varshney.n
    pol = np.random.default_rng(6).uniform(-60.0, 10.0, (n, n))
    system = NervousSystem.from_connectome(varshney, polarity=pol)
    np.testing.assert_array_equal(np.asarray(system.synapse.reversal_mV), pol)
    assert system.config["custom_polarity"] is True
    V, s, I, Vth = random_state(n, seed=7)
    dV, ds = system.derivatives(*(jnp.asarray(x) for x in (V, s, I, Vth)))
    hdV, hds = hand_derivatives(varshney, V, s, I, Vth, polarity=pol)
    np.testing.assert_allclose(np.asarray(dV), hdV, rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(np.asarray(ds), hds, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        np.asarray(system.resting_potential_mV(jnp.asarray(I))),
        hand_resting(varshney, I, polarity=pol),
        rtol=1e-10,
    )
    # the default written out as a matrix is the default
    _, _, E = hand_weights(varshney)
    same = NervousSystem.from_connectome(varshney, polarity=E)
    base = NervousSystem.from_connectome(varshney)
    np.testing.assert_array_equal(same.synapse.reversal_mV, base.synapse.reversal_mV)
    assert np.max(np.abs(np.asarray(dV) - np.asarray(base.derivatives(V, s, I, Vth)[0]))) > 1.0


@pytest.mark.parametrize("shape", [(279,), (279, 278), (278, 278), (279, 279, 1)])
def test_polarity_of_wrong_shape_is_refused(varshney, shape):
    with pytest.raises(ModwormError, match=r"polarity must be an \(n, n\) = \(279, 279\)"):
        NervousSystem.from_connectome(varshney, polarity=np.zeros(shape))


# ----------------------------------------------------------------------------- whole system


@pytest.mark.parametrize("which", ["varshney", "cook", "toy"])
def test_derivatives_match_an_independent_implementation(which, varshney, cook):
    conn = {"varshney": varshney, "cook": cook, "toy": toy_connectome()}[which]
    system = NervousSystem.from_connectome(conn)
    V, s, I, Vth = random_state(conn.n, seed=8)
    V_E = np.random.default_rng(9).normal(0.0, 5.0, conn.n)
    for ve in (0.0, V_E):
        dV, ds = system.derivatives(*(jnp.asarray(x) for x in (V, s, I, Vth)), ve)
        hdV, hds = hand_derivatives(conn, V, s, I, Vth, ve)
        np.testing.assert_allclose(np.asarray(dV), hdV, rtol=1e-10, atol=1e-6)
        np.testing.assert_allclose(np.asarray(ds), hds, rtol=1e-12, atol=1e-15)


def test_derivatives_of_the_raw_cect_connectome():
    from modworm.data import load_connectome

    try:
        conn = load_connectome("varshney2011")
    except (ModwormError, ImportError) as e:
        pytest.skip(f"cect's Varshney data unavailable: {e}")
    system = NervousSystem.from_connectome(conn, ablate=["AVBL"])
    conn = conn.ablate(["AVBL"])
    V, s, I, Vth = random_state(conn.n, seed=10)
    dV, ds = system.derivatives(*(jnp.asarray(x) for x in (V, s, I, Vth)))
    hdV, hds = hand_derivatives(conn, V, s, I, Vth)
    np.testing.assert_allclose(np.asarray(dV), hdV, rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(np.asarray(ds), hds, rtol=1e-12, atol=1e-15)


def test_from_connectome_accepts_any_object_with_the_arrays():
    c = toy_connectome()
    ns = SimpleNamespace(neurons=c.neurons, gap=c.gap, syn=c.syn, inhibitory=c.inhibitory)
    a, b = NervousSystem.from_connectome(ns), NervousSystem.from_connectome(c)
    np.testing.assert_array_equal(a.synapse.weights_nS, b.synapse.weights_nS)
    assert a.config["connectome"] == "custom" and b.config["connectome"] == "toy"


def test_index_names_and_closest_matches(varshney):
    system = NervousSystem.from_connectome(varshney)
    assert system.index("VB1") == system.index("VB01") == varshney.index("VB01")
    with pytest.raises(UnknownNameError, match="did you mean 'AVAR', 'AVAL'|did you mean 'AVAL'"):
        system.index("AVAX")


def test_capacitance_shape_is_checked():
    system = NervousSystem.from_connectome(toy_connectome())
    with pytest.raises(ModwormError, match=r"capacitance_nF must have shape \(3,\)"):
        system.replace(capacitance_nF=jnp.ones(2))


# ----------------------------------------------------------------------------- replacing modules


class NoSynapses(AbstractSynapse):
    """A synapse module without chemical synapses (zero current, frozen activity)."""

    n: int = eqx.field(static=True)

    def current_pA(self, V_mV, s):
        return jnp.zeros_like(V_mV)

    def prepare(self):
        return _ZeroTerms(self.n)

    def activity_derivative(self, s, dV_mV):
        return jnp.zeros_like(s)

    def advance_activity(self, s, dV_mV, dt_s):
        return s

    def resting_activity(self):
        return jnp.zeros(self.n)

    def resting_terms(self):
        return jnp.zeros(self.n), jnp.zeros(self.n)


class _ZeroTerms(SynapticTerms):
    n: int = eqx.field(static=True)

    def __call__(self, s):
        return jnp.zeros(self.n), jnp.zeros(self.n)


def test_scaling_the_synapse_changes_only_the_synaptic_current(varshney):
    base = NervousSystem.from_connectome(varshney)
    scaled = eqx.tree_at(lambda m: m.synapse.weights_nS, base, base.synapse.weights_nS * 1.7)
    V, s, I, Vth = (jnp.asarray(x) for x in random_state(varshney.n, seed=11))
    dV0, ds0 = base.derivatives(V, s, I, Vth)
    dV1, ds1 = scaled.derivatives(V, s, I, Vth)
    dI = scaled.synapse.current_pA(V, s) - base.synapse.current_pA(V, s)
    np.testing.assert_allclose(np.asarray(dV1 - dV0), np.asarray(-dI / P.capacitance_nF), atol=1e-6)
    np.testing.assert_allclose(
        np.asarray(dI), 0.7 * np.asarray(base.synapse.current_pA(V, s)), atol=1e-9
    )
    np.testing.assert_array_equal(np.asarray(ds1), np.asarray(ds0))
    for a, b in zip(
        jax.tree_util.tree_leaves(scaled.currents),
        jax.tree_util.tree_leaves(base.currents),
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)


def test_a_different_synapse_class_acts_only_through_the_synapse(varshney):
    """NoSynapses in place of GradedSynapses ≡ the connectome without chemical synapses."""
    base = NervousSystem.from_connectome(varshney)
    swapped = base.replace(synapse=NoSynapses(n=varshney.n))
    no_syn = NervousSystem.from_connectome(
        dataclasses.replace(varshney, syn=np.zeros_like(varshney.syn))
    )
    V, s, I, Vth = (jnp.asarray(x) for x in random_state(varshney.n, seed=12))
    np.testing.assert_allclose(
        np.asarray(swapped.derivatives(V, s, I, Vth)[0]),
        np.asarray(no_syn.derivatives(V, s, I, Vth)[0]),
        rtol=1e-12,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        np.asarray(swapped.resting_potential_mV(I)),
        np.asarray(no_syn.resting_potential_mV(I)),
        rtol=1e-12,
    )


def test_a_replaced_module_runs_in_the_engine():
    """The engine only uses the interface: a new synapse class simulates without changes."""
    conn = toy_connectome()
    system = NervousSystem.from_connectome(conn)
    swapped = system.replace(synapse=NoSynapses(n=3))
    no_syn = NervousSystem.from_connectome(dataclasses.replace(conn, syn=np.zeros((3, 3))))
    kw = dict(duration_s=0.5, stimulus={"AVAL": 50.0}, seed=1)
    a, b = simulate_neural(swapped, **kw), simulate_neural(no_syn, **kw)
    np.testing.assert_allclose(a["V"].values, b["V"].values, rtol=1e-10, atol=1e-9)
    np.testing.assert_array_equal(a["s"].values, np.broadcast_to(a["s"].values[0], (50, 3)))
    c = simulate_neural(system, **kw)
    assert np.max(np.abs(c["V"].values - a["V"].values)) > 1e-3


def test_building_twice_and_permuting_give_identical_systems(varshney):
    a = NervousSystem.from_connectome(varshney)
    b = NervousSystem.from_connectome(varshney)
    assert jax.tree_util.tree_structure(a) == jax.tree_util.tree_structure(b)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(x, y)
    V, s, I, Vth = random_state(varshney.n, seed=13)
    for x, y in zip(a.derivatives(V, s, I, Vth), b.derivatives(V, s, I, Vth), strict=True):
        np.testing.assert_array_equal(x, y)

    perm = np.random.default_rng(14).permutation(varshney.n)
    p = NervousSystem.from_connectome(varshney.reorder([varshney.neurons[i] for i in perm]))
    dV, ds = a.derivatives(V, s, I, Vth)
    pdV, pds = p.derivatives(V[perm], s[perm], I[perm], Vth[perm])
    np.testing.assert_allclose(np.asarray(pdV), np.asarray(dV)[perm], rtol=1e-12, atol=1e-8)
    np.testing.assert_allclose(np.asarray(pds), np.asarray(ds)[perm], rtol=1e-13)
    np.testing.assert_allclose(
        np.asarray(p.resting_potential_mV(I[perm])),
        np.asarray(a.resting_potential_mV(I))[perm],
        rtol=1e-11,
    )


def test_modules_are_immutable(varshney):
    system = NervousSystem.from_connectome(varshney)
    with pytest.raises(dataclasses.FrozenInstanceError):
        system.capacitance_nF = jnp.ones(varshney.n)  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        system.synapse.weights_nS = jnp.zeros((279, 279))  # type: ignore[misc]
