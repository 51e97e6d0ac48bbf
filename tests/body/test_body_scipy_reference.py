"""The SciPy oracle integrates the same equations, interval by interval."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.body import Body, initial_state, rhs, scipy_solve_body


def test_scipy_oracle_shapes_and_work():
    forces = np.full((3, 48), 2000.0)
    sol = scipy_solve_body(
        Body(), initial_state(), forces, 0.01, rtol=1e-6, atol=1e-6, method="RK45"
    )
    assert sol.y.shape == (4, 52) and sol.nfev.shape == (3,)
    np.testing.assert_allclose(sol.t_s, [0.0, 0.01, 0.02, 0.03])
    assert np.all(sol.nfev > 50)  # explicit solvers are stability-limited on this rod


def test_scipy_oracle_holds_forces_constant_per_interval():
    # one interval with a force, one without: the second interval's start state is
    # the first's end state and the derivative there uses the new (zero) force
    forces = np.zeros((2, 48))
    forces[0, :12] = 3000.0
    sol = scipy_solve_body(Body(), initial_state(), forces, 0.01)
    again = scipy_solve_body(Body(), sol.y[1], forces[1:], 0.01)
    np.testing.assert_allclose(again.y[1], sol.y[2], rtol=1e-7, atol=1e-7)
    d = np.asarray(rhs(Body(), sol.y[1], forces[1]))
    assert np.all(np.isfinite(d))


def test_scipy_oracle_rejects_bad_input():
    with pytest.raises(ModwormError, match=r"forces_on_grid=\.\.\.\)` must have shape"):
        scipy_solve_body(Body(), initial_state(), np.zeros((3, 24)), 0.01)
    with pytest.raises(ModwormError, match=r"y0=\.\.\.\)` must have shape \(52,\)"):
        scipy_solve_body(Body(), np.zeros(3), np.zeros((3, 48)), 0.01)
    with pytest.raises(ModwormError, match=r"dt_s=\.\.\.\)` must be > 0"):
        scipy_solve_body(Body(), initial_state(), np.zeros((3, 48)), 0.0)
