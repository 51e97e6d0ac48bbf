"""ProprioceptiveFeedback (docs/equations.md §6, Eqs. 25, 27, 33): timing, operator, delayed
voltage."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.anatomy import MUSCLE_NAMES
from modworm.feedback import ProprioceptiveFeedback, feedback_projection
from modworm.muscle import MuscleMap


def _map():
    rng = np.random.default_rng(1)
    w = np.zeros((96, 5))
    w[:40] = rng.normal(size=(40, 5)) * (rng.random((40, 5)) < 0.4)
    w[MUSCLE_NAMES.index("MVL24")] = 0.0
    return MuscleMap(("VB01", "VB02", "DD01", "VA01", "AVAL"), MUSCLE_NAMES, w)


def test_steps_round_like_the_reference():
    fb = ProprioceptiveFeedback()
    assert int(1.18 / 0.01) == 117  # the floating-point trap docs/equations.md §6 warns about
    assert fb.steps(0.01) == (118, 60)
    assert fb.steps(0.005) == (236, 120)
    assert ProprioceptiveFeedback(delay_s=0.5, start_s=0.0).steps(0.01) == (0, 50)
    # a start between grid times acts from the next grid time
    assert ProprioceptiveFeedback(start_s=1.185).steps(0.01).start_step == 119


def test_refusals():
    with pytest.raises(ModwormError, match=r"not a whole number of grid steps.*0\.6 or 0\.61"):
        ProprioceptiveFeedback(delay_s=0.605).steps(0.01)
    with pytest.raises(ModwormError, match=r"delay_s must be finite and >= 0"):
        ProprioceptiveFeedback(delay_s=-0.1)
    with pytest.raises(ModwormError, match="start_s"):
        ProprioceptiveFeedback(start_s=float("nan"))
    with pytest.raises(ModwormError, match=r"dt_s must be finite and > 0"):
        ProprioceptiveFeedback().steps(0.0)
    with pytest.raises(ModwormError, match=r"longer than the run \(0\.5 s\)"):
        ProprioceptiveFeedback().validate(0.5, 0.01)
    assert ProprioceptiveFeedback().validate(14.0, 0.01) == (118, 60)
    assert ProprioceptiveFeedback(enabled=False).validate(0.5, 0.01) == (118, 60)
    with pytest.raises(ModwormError, match="enabled"):
        ProprioceptiveFeedback(enabled=1)
    with pytest.raises(ModwormError, match="no muscle map"):
        ProprioceptiveFeedback().operator()


def test_operator_is_scaled_projection():
    m = _map()
    fb = ProprioceptiveFeedback(m, gain=2.0)
    P = m.pinv() @ m.weights
    np.testing.assert_allclose(fb.operator(), 2.0 * P)
    np.testing.assert_allclose(ProprioceptiveFeedback(gain=0.5).operator(m), 0.5 * P)
    np.testing.assert_allclose(feedback_projection(m) @ feedback_projection(m), P, atol=1e-12)
    dV = jnp.array([1.0, -2.0, 0.5, 3.0, 7.0])
    np.testing.assert_allclose(fb.voltage(dV), 2.0 * P @ dV, rtol=1e-12)
    # the muscles see the fed-back voltage exactly as the original one: M V_E = α M ΔV
    np.testing.assert_allclose(m.weights @ fb.voltage(dV), 2.0 * m.weights @ dV, atol=1e-10)
    off = ProprioceptiveFeedback(m, enabled=False)
    assert not np.asarray(off.voltage(dV)).any()


def test_reference_operator(reference_dir):
    m = MuscleMap.from_npz(reference_dir / "muscle_map.npz")
    op = ProprioceptiveFeedback().operator(m)
    assert op.shape == (279, 279)
    np.testing.assert_allclose(op, op.T, atol=1e-12)
    assert round(float(np.trace(op))) == np.linalg.matrix_rank(m.weights)


def test_delayed_voltage_in_a_scan():
    """Feedback first acts at step 118 with ΔV of step 58 (dt = 0.01 s)."""
    m = _map()
    fb = ProprioceptiveFeedback(m)
    dt, T, n = 0.01, 200, 5
    dV = jnp.sin(jnp.arange(T * n, dtype=float).reshape(T, n) * 0.37)

    @jax.jit
    def run(fb, dV):
        def body(buf, inp):
            k, d = inp
            buf = buf.push(d)
            return buf, fb.delayed_voltage(k, buf, dt)

        return jax.lax.scan(body, fb.init_buffer(n, dt), (jnp.arange(T), dV))[1]

    V_E = np.asarray(run(fb, dV))
    P = np.asarray(fb.operator())
    assert not V_E[:118].any()
    np.testing.assert_allclose(V_E[118:], np.asarray(dV[58 : T - 60]) @ P.T, rtol=1e-12, atol=1e-14)
    # gain is a traced leaf: vmap over it
    gains = jnp.array([0.0, 1.0, 2.0])
    many = jax.vmap(lambda g: run(ProprioceptiveFeedback(m, gain=g), dV))(gains)
    np.testing.assert_allclose(many[2], 2 * V_E, rtol=1e-12, atol=1e-14)
