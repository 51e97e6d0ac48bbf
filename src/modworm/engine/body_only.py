"""The body alone (open loop, docs/equations.md §5, §7): :func:`simulate_body` drives the body with
given muscle forces; :func:`body_forces_from_neural` gives the forces of a recorded
neural run."""

from __future__ import annotations

from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from modworm._errors import ModwormError, SimulationBlowUpError
from modworm._jax import ensure_x64, single_threaded_blas
from modworm.engine._chunks import first_nonfinite
from modworm.engine._plan import body_label, check_rows, default_body_integrator, initial_body
from modworm.engine.result import body_dataset

if TYPE_CHECKING:
    from modworm.model import WormModel

__all__ = ["body_forces_from_neural", "simulate_body"]


@eqx.filter_jit
def _body_scan(bint, bstate, y0, forces, dt_s):
    def step(y, f):
        y, _ = bint.step(bstate, y, f, dt_s)
        return y, y

    return jax.lax.scan(step, y0, forces)[1]


@single_threaded_blas
def simulate_body(
    body,
    forces: np.ndarray,
    *,
    dt_s: float = 0.01,
    body0: np.ndarray | None = None,
    body_integrator=None,
) -> xr.Dataset:
    """Drive the body alone with muscle forces on the grid (open loop).

    ``forces`` (T, 48), dorsal then ventral; row k is held over ``[t_k, t_{k+1}]``.
    Used for a body driven by a recorded neural run (see :func:`body_forces_from_neural`)
    and for the "wave force on the body directly" comparison (docs/equations.md §7).
    """
    ensure_x64()
    F = check_rows(forces, (np.shape(forces)[0], 48), "forces")
    T = F.shape[0]
    if T < 2:
        raise ModwormError("forces must cover at least two grid steps (T ≥ 2).")
    y0 = initial_body(body0)
    bint = body_integrator or default_body_integrator()
    Y = np.asarray(_body_scan(bint, bint.init(body), jnp.asarray(y0), jnp.asarray(F[:-1]), dt_s))
    Y = np.concatenate([y0[None], Y])
    bad = first_nonfinite({"body": Y})
    if bad is not None:
        row = bad[0]
        raise SimulationBlowUpError(
            f"the body became non-finite at t = {row * dt_s:.4f} s in "
            f"{body_label(int(bad[1].split('[')[1].rstrip(']')))}; reduce the forces or check "
            "the body parameters.",
            time_s=row * dt_s,
            where=bad[1],
            partial=None,
        )
    return body_dataset(np.arange(T) * dt_s, Y, F)


def body_forces_from_neural(model: WormModel, neural: xr.Dataset) -> np.ndarray:
    """Muscle forces (T, 48) produced by a recorded neural run (its ΔV = V − Vth)."""
    dV = (neural["V"] - neural["Vth"]).sel(neuron=list(model.nervous_system.neurons)).values
    muscles = model.muscles

    def step(state, d):
        state, f = muscles.step(state, d, float(neural.time[1] - neural.time[0]))
        return state, f

    _, F = jax.lax.scan(step, muscles.init_state(), jnp.asarray(dV))
    return np.asarray(F)
