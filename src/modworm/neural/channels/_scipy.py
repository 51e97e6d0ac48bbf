"""Reference solution of one isolated channel neuron with SciPy (Radau, tight tolerances).

The same ODEs as the network integrator solves for a neuron without connections::

    C dV/dt = -Σ I_ch(V, gates) + I_ext(t),      d gates/dt = channel.derivative(V, gates)

used by the tests and docs/channels.md to measure the integrator's accuracy.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np

from modworm.neural.channels._base import Membrane

__all__ = ["scipy_membrane"]


def scipy_membrane(
    membrane: Membrane,
    I_ext_pA: Callable[[float], float],
    t_s: np.ndarray,
    V0_mV: float | None = None,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_step_s: float = np.inf,
) -> dict[str, np.ndarray]:
    """Voltage (and flattened gates) of an isolated neuron on the times ``t_s``.

    ``V0_mV`` defaults to the membrane's resting voltage; the gates start at their
    steady state there (docs/channels.md). ``I_ext_pA(t)`` is the injected current.
    Returns ``{"V": (T,), "gates": (T, m)}``.
    """
    from scipy.integrate import solve_ivp

    C = float(membrane.capacitance_nF)
    V0 = float(membrane.resting_voltage_mV()) if V0_mV is None else float(V0_mV)
    g0 = membrane.steady_state(jnp.asarray([V0]))
    flat0, unravel = jax.flatten_util.ravel_pytree(g0)

    @jax.jit
    def rhs(y, I):
        V = y[:1]
        gates = unravel(y[1:])
        dV = (-membrane.current_pA(V, gates) + I) / C
        dg, _ = jax.flatten_util.ravel_pytree(membrane.derivative(V, gates))
        return jnp.concatenate([dV, dg])

    jac = jax.jit(jax.jacfwd(rhs))
    y0 = np.concatenate([[V0], np.asarray(flat0)])
    sol = solve_ivp(
        lambda t, y: np.asarray(rhs(jnp.asarray(y), I_ext_pA(t))),
        (float(t_s[0]), float(t_s[-1])),
        y0,
        method="Radau",
        t_eval=t_s,
        rtol=rtol,
        atol=atol,
        jac=lambda t, y: np.asarray(jac(jnp.asarray(y), I_ext_pA(t))),
        max_step=max_step_s,
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return {"V": sol.y[0], "gates": sol.y[1:].T}
