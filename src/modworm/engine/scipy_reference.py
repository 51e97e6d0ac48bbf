"""Reference solves with SciPy's adaptive BDF, on the same equations (test oracle).

The right-hand side is the nervous system's own :meth:`NervousSystem.derivatives`
(jit-compiled), its Jacobian comes from ``jax.jacfwd``; the external current is
interpolated linearly between grid points (docs/equations.md §3) and the resting potential
``Vth(t)`` follows it. Slow (seconds per simulated second): for tests and benchmarks.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

from modworm._jax import ensure_x64

__all__ = ["scipy_reference_neural"]


def scipy_reference_neural(
    system,
    I_grid_pA: np.ndarray,
    dt_s: float,
    V0_mV: np.ndarray,
    s0: np.ndarray,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-6,
    V_E_grid_mV: np.ndarray | None = None,
    method: str = "BDF",
) -> dict:
    """Integrate the nervous system with SciPy and return values on the grid.

    Parameters
    ----------
    system:
        A :class:`~modworm.neural.NervousSystem`.
    I_grid_pA:
        External current on the grid, shape (T, n); sample k is at time k·dt_s.
    dt_s:
        Grid step (s).
    V0_mV, s0:
        Initial state at t = 0.
    rtol, atol:
        Tolerances of :func:`scipy.integrate.solve_ivp` (tight by default).
    V_E_grid_mV:
        Optional superposed voltage on the grid (held constant over each grid step,
        as the closed loop does); integrated interval by interval when given.

    Returns
    -------
    dict with ``t`` (T,), ``V``, ``s``, ``Vth`` (T, n), ``wall_s``, ``nfev``, ``njev``.
    """
    ensure_x64()
    I_grid = np.asarray(I_grid_pA, dtype=float)
    T, n = I_grid.shape
    t_grid = np.arange(T) * dt_s
    Vth_grid = np.asarray(system.resting_potential_mV(jnp.asarray(I_grid)))

    @jax.jit
    def f(y, I, Vth, V_E):
        dV, ds = system.derivatives(y[:n], y[n:], I, Vth, V_E)
        return jnp.concatenate([dV, ds])

    jac = jax.jit(jax.jacfwd(f))

    def interp(t):
        if T == 1:
            return I_grid[0], Vth_grid[0]
        k = min(int(np.floor(t / dt_s)), T - 2)
        w = (t - k * dt_s) / dt_s
        return (
            I_grid[k] + w * (I_grid[k + 1] - I_grid[k]),
            Vth_grid[k] + w * (Vth_grid[k + 1] - Vth_grid[k]),
        )

    y = np.concatenate([np.asarray(V0_mV, float), np.asarray(s0, float)])
    t0 = time.perf_counter()
    nfev = njev = 0
    if V_E_grid_mV is None:
        zero = jnp.zeros(n)
        sol = solve_ivp(
            lambda t, y: np.asarray(f(y, *interp(t), zero)),
            (0.0, t_grid[-1]),
            y,
            method=method,
            t_eval=t_grid,
            rtol=rtol,
            atol=atol,
            jac=lambda t, y: np.asarray(jac(y, *interp(t), zero)),
        )
        if not sol.success:
            raise RuntimeError(f"SciPy reference solve failed: {sol.message}")
        Y = sol.y.T
        nfev, njev = sol.nfev, sol.njev
    else:
        V_E = np.asarray(V_E_grid_mV, float)
        Y = np.empty((T, 2 * n))
        Y[0] = y
        for k in range(T - 1):
            ve = jnp.asarray(V_E[k])
            sol = solve_ivp(
                lambda t, y, ve=ve: np.asarray(f(y, *interp(t), ve)),
                (t_grid[k], t_grid[k + 1]),
                Y[k],
                method=method,
                rtol=rtol,
                atol=atol,
                jac=lambda t, y, ve=ve: np.asarray(jac(y, *interp(t), ve)),
            )
            Y[k + 1] = sol.y[:, -1]
            nfev += sol.nfev
            njev += sol.njev
    wall = time.perf_counter() - t0
    return {
        "t": t_grid,
        "V": Y[:, :n],
        "s": Y[:, n:],
        "Vth": Vth_grid,
        "wall_s": wall,
        "nfev": nfev,
        "njev": njev,
    }
