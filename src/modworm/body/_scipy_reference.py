"""SciPy reference solver for the body: the test oracle (docs/equations.md §5, §6).

Integrates the same right-hand side as :func:`modworm.body.rhs` (its jitted JAX
form) with :func:`scipy.integrate.solve_ivp`, one coupling interval at a time with
the muscle forces held constant on each interval, exactly as the reference
implementation's closed loop advances its body (docs/equations.md §6). Slow (hundreds of
right-hand-side evaluations per 10 ms step) and not differentiable: use it to check
the fast integrators, not for production runs.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import jax
import numpy as np

from modworm._errors import ModwormError, SimulationBlowUpError
from modworm._jax import ensure_x64
from modworm.body._dynamics import STATE_SIZE, rhs_from_operators
from modworm.body._operators import rod_operators
from modworm.body._params import Body
from modworm.body._solve import _check_state_and_forces

__all__ = ["ScipyBodySolution", "scipy_solve_body"]

_METHODS = ("RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23")


@dataclasses.dataclass(frozen=True)
class ScipyBodySolution:
    """Result of :func:`scipy_solve_body`.

    Attributes
    ----------
    y:
        States on the grid, shape ``(n_steps + 1, 52)``; ``y[0]`` is the initial state
        and ``y[k + 1]`` the state after the interval driven by ``forces_on_grid[k]``.
    nfev:
        Right-hand-side evaluations per interval, shape ``(n_steps,)``.
    t_s:
        Grid times (s), shape ``(n_steps + 1,)``.
    """

    y: np.ndarray
    nfev: np.ndarray
    t_s: np.ndarray


def scipy_solve_body(
    body: Body,
    y0,
    forces_on_grid,
    dt_s: float,
    rtol: float = 1e-8,
    atol: float = 1e-6,
    method: Literal["RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = "DOP853",
) -> ScipyBodySolution:
    """Integrate the body over a grid with SciPy, forces constant on each interval.

    Parameters
    ----------
    body:
        The body model.
    y0:
        Initial state (52).
    forces_on_grid:
        Muscle forces, shape ``(n_steps, 48)`` (dorsal 24 then ventral 24); row ``k``
        is applied over ``[t_k, t_k + dt_s]`` (as ``muscle_force`` in the reference
        files).
    dt_s:
        Grid step (s), e.g. 0.01.
    rtol, atol:
        SciPy tolerances. Defaults are those of the tight reference run (rtol 1e-8,
        atol 1e-6); the reference implementation's default is rtol 2.5e-6, atol 1e-3.
    method:
        A :func:`scipy.integrate.solve_ivp` method (the reference uses Dormand–Prince:
        ``"RK45"`` or ``"DOP853"``).

    Returns
    -------
    ScipyBodySolution
        States on the grid and the work per interval.

    Raises
    ------
    SimulationBlowUpError
        If SciPy fails or the state becomes non-finite; ``time_s`` is the start of the
        failing interval.
    """
    ensure_x64()
    if method not in _METHODS:
        raise ModwormError(
            f"`scipy_solve_body(method=...)` must be one of {_METHODS}; got {method!r}."
        )
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise ModwormError(f"`scipy_solve_body(dt_s=...)` must be > 0; got {dt_s!r}.")
    y, forces = _check_state_and_forces("scipy_solve_body", y0, forces_on_grid)
    from scipy.integrate import solve_ivp

    ops = rod_operators(body)
    f = jax.jit(lambda yy, ff: rhs_from_operators(ops, yy, ff))
    out = np.empty((forces.shape[0] + 1, STATE_SIZE))
    nfev = np.zeros(forces.shape[0], dtype=np.int64)
    out[0] = y
    for k, fk in enumerate(forces):
        fk_j = jax.numpy.asarray(fk)

        def fun(_t, yy, fk_j=fk_j):
            return np.asarray(f(yy, fk_j))

        sol = solve_ivp(fun, (0.0, dt_s), y, method=method, rtol=rtol, atol=atol)
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            raise SimulationBlowUpError(
                f"scipy_solve_body: {method} failed on interval {k} "
                f"(t = {k * dt_s:.4g} s): {sol.message}. Check the forces for absurd "
                "values, or try a smaller dt_s.",
                time_s=k * dt_s,
                where="body",
            )
        y = sol.y[:, -1]
        out[k + 1] = y
        nfev[k] = sol.nfev
    t = np.arange(forces.shape[0] + 1) * dt_s
    return ScipyBodySolution(y=out, nfev=nfev, t_s=t)
