"""A SciPy reference of the closed loop (test oracle and benchmark baseline).

The same coupling as :mod:`modworm.engine.loop` (docs/equations.md §6), but each grid step
integrates the nervous system with SciPy's LSODA (``V_E`` held) and the body with an
explicit Runge–Kutta method (forces held), restarting both at every grid point — the
way the reference implementation couples its systems. Right-hand sides are the
model's own jitted JAX functions, so the comparison isolates the integrators.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

from modworm._jax import ensure_x64
from modworm.body import initial_state, rhs
from modworm.engine._grid import random_initial_state, stimulus_grid, time_grid

__all__ = ["scipy_reference_loop"]


def scipy_reference_loop(
    model,
    *,
    duration_s: float,
    dt_s: float = 0.01,
    stimulus=None,
    V0=None,
    s0=None,
    body0=None,
    seed: int = 0,
    neural_rtol: float = 1e-7,
    neural_atol: float = 1e-5,
    body_rtol: float = 2.5e-6,
    body_atol: float = 1e-3,
    body_method: str = "RK45",
    include_body: bool = True,
) -> dict:
    """Closed loop with SciPy solvers; returns arrays on the grid and the wall time.

    Returns
    -------
    dict with ``t``, ``V``, ``s``, ``Vth`` (T, n), ``muscle_force`` (T, 48), ``body``
    (T, 52), ``wall_s``, ``nfev_neural``, ``nfev_body``.
    """
    ensure_x64()

    system = model.nervous_system
    n = system.n
    t = time_grid(duration_s, dt_s)
    T = len(t)
    I = stimulus_grid(stimulus, system.neurons, t)
    if V0 is None or s0 is None:
        V0, s0 = random_initial_state(n, seed)
    y_b = np.asarray(initial_state() if body0 is None else body0, float)
    Vth = np.asarray(system.resting_potential_mV(jnp.asarray(I)))
    fb = model.feedback
    if fb is not None and fb.enabled:
        st = fb.validate(duration_s, dt_s)
        k_start, k_delay = int(st.start_step), int(st.delay_steps)
        P = np.asarray(fb.operator(model.muscle_map))
    else:
        k_start, k_delay, P = T + 1, 0, None

    @jax.jit
    def f_neural(y, I0, I1, Vth0, Vth1, w, V_E):
        Iw = I0 + w * (I1 - I0)
        Vw = Vth0 + w * (Vth1 - Vth0)
        dV, ds = system.derivatives(y[:n], y[n:], Iw, Vw, V_E)
        return jnp.concatenate([dV, ds])

    jac_neural = jax.jit(jax.jacfwd(f_neural))
    f_body = jax.jit(lambda y, F: rhs(model.body, y, F))
    forces_of = jax.jit(lambda dV: model.muscles.forces(model.muscles.init_state(), dV))

    Y = np.empty((T, 2 * n))
    Y[0] = np.concatenate([V0, s0])
    B = np.empty((T, 52))
    B[0] = y_b
    Fm = np.empty((T, 48))
    dV_hist = np.empty((T, n))
    nfev_n = nfev_b = 0
    t0 = time.perf_counter()
    for k in range(T - 1):
        dV = Y[k, :n] - Vth[k]
        dV_hist[k] = dV
        Fm[k] = np.asarray(forces_of(jnp.asarray(dV)))
        V_E = P @ dV_hist[k - k_delay] if (P is not None and k >= k_start) else np.zeros(n)
        args = (I[k], I[k + 1], Vth[k], Vth[k + 1])
        V_Ej = jnp.asarray(V_E)

        def fun(tt, y, k=k, args=args, V_Ej=V_Ej):
            return np.asarray(f_neural(y, *args, (tt - t[k]) / dt_s, V_Ej))

        def jac(tt, y, k=k, args=args, V_Ej=V_Ej):
            return np.asarray(jac_neural(y, *args, (tt - t[k]) / dt_s, V_Ej))

        sol = solve_ivp(
            fun, (t[k], t[k + 1]), Y[k], method="LSODA", rtol=neural_rtol, atol=neural_atol, jac=jac
        )
        Y[k + 1] = sol.y[:, -1]
        nfev_n += sol.nfev
        if include_body:
            Fk = jnp.asarray(Fm[k])
            solb = solve_ivp(
                lambda tt, y, Fk=Fk: np.asarray(f_body(y, Fk)),
                (t[k], t[k + 1]),
                B[k],
                method=body_method,
                rtol=body_rtol,
                atol=body_atol,
            )
            B[k + 1] = solb.y[:, -1]
            nfev_b += solb.nfev
        else:
            B[k + 1] = B[k]
    Fm[-1] = np.asarray(forces_of(jnp.asarray(Y[-1, :n] - Vth[-1])))
    return {
        "t": t,
        "V": Y[:, :n],
        "s": Y[:, n:],
        "Vth": Vth,
        "muscle_force": Fm,
        "body": B,
        "wall_s": time.perf_counter() - t0,
        "nfev_neural": nfev_n,
        "nfev_body": nfev_b,
    }
