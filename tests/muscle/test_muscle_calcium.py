"""CalciumMuscles (paper Eqs. 17–19): rest, fixed point, exactness, link to the static module."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.anatomy import MUSCLE_NAMES
from modworm.muscle import CalciumMuscles, CalciumState, MuscleMap, StaticMuscles

ROW = {m: i for i, m in enumerate(MUSCLE_NAMES)}


def _map():
    w = np.zeros((96, 2))  # VB01 excites dorsal 1 (both sides) and ventral 3; DD01 inhibits
    w[ROW["MDL01"], 0] = 0.02
    w[ROW["MDR01"], 0] = 0.01
    w[ROW["MVL03"], 0] = 0.05
    w[ROW["MDL01"], 1] = -0.02
    return MuscleMap(("VB01", "DD01"), MUSCLE_NAMES, w)


def _run(mod, dV, n_steps, dt_s, state=None):
    def body(s, _):
        return mod.step(s, dV, dt_s)

    s0 = mod.init_state() if state is None else state
    return jax.lax.scan(body, s0, None, length=n_steps)


def test_rest_stays_at_rest():
    m = CalciumMuscles(_map())
    s, F = _run(m, jnp.zeros(2), 100, 0.01)
    assert np.all(np.asarray(s.stacked()) == 0) and np.all(np.asarray(F) == 0)
    a0 = CalciumMuscles(_map(), a0_dimless=0.1)
    assert np.allclose(a0.forces(a0.init_state()), 600.0)


def test_fixed_point_and_static_limit():
    """For constant ΔV the state converges to the analytic fixed point, F to the static F."""
    m = CalciumMuscles(_map())
    dV = jnp.array([1.0, 0.5])
    c = m.side_input(dV)
    fixed = m.steady_state(c)
    s, F = _run(m, dV, 200, 1.0)  # 200 s >> slowest time constant (3 s); the step is exact
    np.testing.assert_allclose(s.stacked(), fixed.stacked(), rtol=1e-9, atol=1e-12)
    c1, c2, c3, c4, c5, c6 = m.coefficients
    np.testing.assert_allclose(fixed.eta, c6 * c3 / (c5 * c2) * 6.0 * c)
    static = StaticMuscles(_map()).forces((), dV)
    np.testing.assert_allclose(F[-1], static, rtol=1e-9)
    # the fixed point is a fixed point of the exact step
    s2, _ = m.step(fixed, dV, 0.37)
    np.testing.assert_allclose(s2.stacked(), fixed.stacked(), rtol=1e-12, atol=1e-14)


def test_step_response_converges_monotonically_in_the_end():
    m = CalciumMuscles(_map())
    _, F = _run(m, jnp.array([1.0, 0.0]), 2000, 0.05)  # 100 s
    F = np.asarray(F[:, 0])
    target = float(StaticMuscles(_map()).forces((), jnp.array([1.0, 0.0]))[0])
    err = np.abs(F - target)
    assert err[0] == pytest.approx(target)
    assert err[-1] < 1e-6 * target
    assert np.all(np.diff(err[1000:]) <= 1e-12)


def _rk4(K, b, x, z0, t_end, n):
    h = t_end / n
    z = np.array(z0, dtype=float)

    def f(z):
        return K @ z + b * x

    for _ in range(n):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


def test_exact_step_equals_fine_rk4():
    m = CalciumMuscles(_map())
    K, b = (np.asarray(a) for a in m.system_matrices())
    z0 = np.array([0.3, -1.0, 0.2, 0.5])
    x = 0.7
    Phi, Gamma = (np.asarray(a) for a in m.discretize(0.5))
    exact = Phi @ z0 + Gamma * x
    ref = _rk4(K, b, x, z0, 0.5, 20000)
    np.testing.assert_allclose(exact, ref, rtol=1e-10, atol=1e-12)


def test_step_size_does_not_matter_for_held_input():
    m = CalciumMuscles(_map())
    dV = jnp.array([1.0, 0.2])
    fine, _ = _run(m, dV, 100, 0.01)
    coarse, _ = m.step(m.init_state(), dV, 1.0)
    np.testing.assert_allclose(fine.stacked(), coarse.stacked(), rtol=1e-10, atol=1e-14)


def test_forces_come_from_the_state_at_the_start_of_the_step():
    m = CalciumMuscles(_map())
    s0 = m.steady_state(jnp.full(48, 0.05))
    s1, F = m.step(s0, jnp.zeros(2), 0.01)
    np.testing.assert_allclose(F, m.forces(s0))
    assert isinstance(s1, CalciumState)


def test_grad_matches_finite_differences():
    m = CalciumMuscles(_map())

    def loss(c1):
        mod = eqx.tree_at(lambda x: x.coefficients, m, jnp.asarray(m.coefficients).at[0].set(c1))
        s, F = _run(mod, jnp.array([1.0, 0.3]), 50, 0.01)
        return jnp.sum(F) + jnp.sum(s.eta)

    c1 = jnp.asarray(60.0)
    g = jax.jit(jax.grad(loss))(c1)
    h = 1e-4
    value = jax.jit(loss)
    fd = (value(c1 + h) - value(c1 - h)) / (2 * h)
    assert float(g) == pytest.approx(float(fd), rel=1e-5)
    # vmap over input amplitudes
    Fs = jax.vmap(lambda a: _run(m, jnp.array([a, 0.0]), 10, 0.01)[1][-1])(jnp.array([0.5, 1.0]))
    assert Fs.shape == (2, 48)


def test_bad_parameters():
    with pytest.raises(ModwormError, match="six numbers"):
        CalciumMuscles(_map(), coefficients=(1.0, 2.0))
    with pytest.raises(ModwormError, match="coefficients must be finite and > 0"):
        CalciumMuscles(_map(), coefficients=(60, 20, 50, 10, -30, 30))
    with pytest.raises(ModwormError, match=r"a0_dimless must be in \[0, 1\)"):
        CalciumMuscles(_map(), a0_dimless=1.5)
    with pytest.raises(ModwormError, match="dt_s"):
        m = CalciumMuscles(_map())
        m.step(m.init_state(), jnp.zeros(2), 0.0)
