"""Stimulation protocols: analytic values, validation, jit/vmap, combination."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.stimulus import (
    AbstractStimulus,
    Combined,
    Constant,
    Impulse,
    OffRampPulse,
    Periodic,
    Pulse,
    Sampled,
    SmoothStep,
)

T = np.arange(0, 14.0, 0.01)


def test_constant_shape_and_value():
    s = Constant(("PLML", "PLMR"), 2000.0)
    out = np.asarray(s.current_pA(T))
    assert out.shape == (len(T), 2)
    np.testing.assert_array_equal(out, 2000.0)
    assert np.asarray(s.current_pA(3.0)).shape == (2,)
    per = Constant(("A", "B"), [1.0, 2.0]).current_pA(T)
    np.testing.assert_array_equal(np.asarray(per)[5], [1.0, 2.0])


def test_single_name_string_is_one_neuron():
    assert Constant("AVAL", 1.0).neurons == ("AVAL",)


def test_smooth_step_matches_formula():
    a, b, ts, r = 100.0, 700.0, 3.0, 0.4
    s = SmoothStep(("AVBL",), a, b, ts, r)
    th = np.tanh((T - ts) / r)
    expected = a * (0.5 - th / 2) + b * (0.5 + th / 2)
    # u = 2^-53. NumPy's tanh: 2 ulp (its accuracy tests) <= 2u, plus 0.9u from the two
    # roundings of its argument (|z| sech^2 z <= 0.45): |δth| <= 2.9u, which the formula
    # above turns into (a + b)/2 |δth| + 3u·I <= 1160u + 3u·I. The package computes
    # a σ(-x) + b σ(x) through XLA's logistic, which may go through tanh (XLA's float64
    # tanh: within 7 ulp of NumPy's here, allowed 9): (b - a)/2 · 9u = 2700u + 3u·I.
    # With I >= a = 100 pA: <= (3860 + 600)u / 100 = 45u ≈ 5e-15 relative < 1e-14
    # (measured: 2.3e-15).
    np.testing.assert_allclose(np.asarray(s.current_pA(T))[:, 0], expected, rtol=1e-14)
    np.testing.assert_allclose(np.asarray(s.current_pA(ts)), [(a + b) / 2])


def test_off_ramp_is_smooth_step_to_zero():
    ramp = OffRampPulse(("PLML",), 3000.0, t_off_s=1.2, rate_s=0.3)
    step = SmoothStep(("PLML",), 3000.0, 0.0, 1.2, 0.3)
    np.testing.assert_allclose(ramp.current_pA(T), step.current_pA(T), rtol=1e-14, atol=1e-12)
    vals = np.asarray(ramp.current_pA(T))[:, 0]
    assert vals[0] > 0.99 * 3000 and vals[-1] < 1e-6
    assert np.all(np.diff(vals) <= 0)


def test_periodic_matches_formula():
    s = Periodic(("AVAL", "AVAR"), 50.0, 0.5, 2.0, phase_rad=0.3)
    expected = 50.0 * (1 + 0.5 * np.sin(2 * np.pi * T / 2.0 + 0.3))
    out = np.asarray(s.current_pA(T))
    # The package evaluates the same argument with the same operations in the same order
    # (2π·t / period + phase), so it is the same double; sin is within 1 ulp in NumPy and
    # in XLA (which calls the C library for float64 sin): |δsin| <= 2u (u = 2^-53), times
    # 50 · 0.5 = 25 pA, plus <= 3 roundings of values <= 75 pA on each side (450u):
    # <= 500u ≈ 5.6e-14 pA, relative to I >= 25 pA: 2.2e-15 < 1e-14.
    np.testing.assert_allclose(out[:, 0], expected, rtol=1e-14)
    np.testing.assert_allclose(out[:, 1], expected, rtol=1e-14)


def test_single_pulse_alm_avm():
    s = Pulse(("ALML", "ALMR", "AVM"), 1000.0, start_s=6.0, duration_s=2.0)
    out = np.asarray(s.current_pA(T))[:, 0]
    on = T[out > 0]
    assert np.isclose(on[0], 6.0) and np.isclose(on[-1], 7.99)
    assert np.count_nonzero(out) == 200
    assert Impulse is Pulse


def test_repeated_pulse_riv():
    s = Pulse(("RIVL", "RIVR"), 2700.0, start_s=0.0, duration_s=3.0, period_s=6.0)
    out = np.asarray(s.current_pA(T))[:, 1]
    expected = np.where((T + 1e-9) % 6.0 < 3.0, 2700.0, 0.0)
    np.testing.assert_array_equal(out, expected)
    two = Pulse("RIVL", 2700.0, 0.0, 3.0, period_s=6.0, n_pulses=2)
    assert np.asarray(two.current_pA(12.5)) == 0.0
    assert np.asarray(two.current_pA(6.5)) == 2700.0


def test_sampled_linear_interpolation_and_hold():
    cur = np.array([[0.0, 10.0], [10.0, 30.0], [20.0, 0.0]])
    s = Sampled(("A", "B"), cur, dt_s=0.5, t0_s=1.0)
    np.testing.assert_allclose(s.current_pA(1.25), [5.0, 20.0])
    np.testing.assert_allclose(s.current_pA(1.5), [10.0, 30.0])
    np.testing.assert_allclose(s.current_pA(1.875), [17.5, 7.5])
    np.testing.assert_allclose(s.current_pA(0.0), [0.0, 10.0])  # held before
    np.testing.assert_allclose(s.current_pA(5.0), [20.0, 0.0])  # held after
    grid = 1.0 + 0.5 * np.arange(3)
    np.testing.assert_allclose(s.current_pA(grid), cur, atol=1e-12)


def test_combined_sums_same_neuron():
    a = Constant(("PLML", "PLMR"), 100.0)
    b = Constant(("PLMR", "AVM"), 5.0)
    c = a + b
    assert isinstance(c, Combined)
    assert c.neurons == ("PLML", "PLMR", "AVM")
    np.testing.assert_allclose(c.current_pA(0.0), [100.0, 105.0, 5.0])
    d = c + Constant("VB1", 1.0) + Constant("VB01", 2.0)  # VB1 ≡ VB01
    assert d.neurons == ("PLML", "PLMR", "AVM", "VB1")
    assert len(d.parts) == 4  # flattened
    np.testing.assert_allclose(d.current_pA(np.array([0.0, 1.0]))[:, 3], [3.0, 3.0])
    e = sum([a, b])
    np.testing.assert_allclose(e.current_pA(0.0), c.current_pA(0.0))


def test_immutable():
    s = Constant("AVAL", 1.0)
    with pytest.raises(Exception):  # noqa: B017 - dataclasses.FrozenInstanceError
        s.amplitude_pA = 2.0  # type: ignore[misc]


def test_jit_and_vmap_over_amplitude():
    s = SmoothStep(("A", "B"), 1.0, 3.0, 2.0, 0.5) + Periodic("A", 1.0, 0.2, 1.0)

    @jax.jit
    def f(stim, t):
        return stim.current_pA(t)

    np.testing.assert_allclose(f(s, jnp.asarray(T)), s.current_pA(T), rtol=1e-14)

    base = Constant("AVAL", 1.0)
    amps = jnp.array([1.0, 2.0, 3.0])

    def g(a):
        return eqx.tree_at(lambda m: m.amplitude_pA, base, a).current_pA(0.5)[0]

    np.testing.assert_allclose(jax.vmap(g)(amps), amps)
    grad = jax.grad(lambda a: g(a) * 2.0)(1.0)
    assert float(grad) == pytest.approx(2.0)


def test_all_are_stimuli():
    for s in (
        Constant("A", 1.0),
        SmoothStep("A", 0.0, 1.0, 1.0, 1.0),
        OffRampPulse("A", 1.0, 1.0, 1.0),
        Periodic("A", 1.0, 1.0, 1.0),
        Pulse("A", 1.0, 0.0, 1.0),
        Sampled("A", np.zeros((3, 1)), 0.1),
    ):
        assert isinstance(s, AbstractStimulus)
        assert np.asarray(s.current_pA(T)).shape == (len(T), 1)
        assert np.asarray(s.current_pA(T)).dtype == np.float64


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Pulse("A", 1.0, 0.0, -1.0), r"Pulse.duration_s` must be > 0"),
        (lambda: Pulse("A", 1.0, 0.0, 4.0, period_s=2.0), "overlap"),
        (lambda: Pulse("A", 1.0, 0.0, 1.0, n_pulses=3), "period_s"),
        (lambda: Constant("A", float("nan")), "must be finite"),
        (lambda: Constant("A", np.inf), "must be finite"),
        (lambda: Constant(("A", "B"), [1.0, 2.0, 3.0]), r"shape \(2,\)"),
        (lambda: SmoothStep("A", 0.0, 1.0, 1.0, 0.0), r"rate_s` must be > 0"),
        (lambda: OffRampPulse("A", 1.0, 1.0, -0.1), r"rate_s` must be > 0"),
        (lambda: Periodic("A", 1.0, 0.5, 0.0), r"period_s` must be > 0"),
        (lambda: Constant((), 1.0), "empty"),
        (lambda: Constant(("A", "A"), 1.0), "more than once"),
        (lambda: Constant(("VB1", "VB01"), 1.0), "more than once"),
        (lambda: Constant((1, 2), 1.0), "neuron name"),
        (lambda: Sampled("A", np.zeros((3, 2)), 0.1), r"shape \(T, 1\)"),
        (lambda: Sampled("A", np.array([[0.0], [np.nan]]), 0.1), "non-finite"),
        (lambda: Sampled("A", np.zeros((3, 1)), 0.0), r"dt_s` must be > 0"),
        (lambda: Combined([]), "at least one"),
        (lambda: Combined([1.0]), "must be stimulation protocols"),
    ],
)
def test_bad_parameters_raise(make, match):
    with pytest.raises(ModwormError, match=match):
        make()


def test_construct_inside_jit():
    f = jax.jit(
        lambda a: Constant("A", a).current_pA(0.0) + Pulse("A", a, 0.0, 1.0).current_pA(0.5)
    )
    np.testing.assert_allclose(f(2.0), [4.0])
