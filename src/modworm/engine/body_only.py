"""The body alone (open loop, MODEL.md §5, §7): :func:`simulate_body` drives the body with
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
from modworm.engine.closed_loop import _BODY_LABELS, _check_rows, _default_body_integrator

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
    and for the "wave force on the body directly" comparison (MODEL.md §7).
    """
    ensure_x64()
    from modworm.body import initial_state, midline, segment_points

    F = _check_rows(forces, (np.shape(forces)[0], 48), "forces")
    T = F.shape[0]
    if T < 2:
        raise ModwormError("forces must cover at least two grid steps (T ≥ 2).")
    y0 = np.asarray(initial_state() if body0 is None else body0, float).reshape(-1)
    if y0.shape != (52,):
        raise ModwormError(f"body0 must hold 52 values; got shape {np.shape(body0)}.")
    bint = body_integrator or _default_body_integrator()
    Y = np.asarray(_body_scan(bint, bint.init(body), jnp.asarray(y0), jnp.asarray(F[:-1]), dt_s))
    Y = np.concatenate([y0[None], Y])
    from modworm.engine._chunks import first_nonfinite

    bad = first_nonfinite({"body": Y})
    if bad is not None:
        row = bad[0]
        raise SimulationBlowUpError(
            f"the body became non-finite at t = {row * dt_s:.4f} s in "
            f"{_BODY_LABELS[int(bad[1].split('[')[1].rstrip(']'))]}; reduce the forces or check "
            "the body parameters.",
            time_s=row * dt_s,
            where=bad[1],
            partial=None,
        )
    t = np.arange(T) * dt_s
    x1, y1, phi = Y[:, 0], Y[:, 1], Y[:, 2:26]
    px, py = segment_points(phi, x1, y1)
    mx, my = midline(np.asarray(px), np.asarray(py))
    labels = [f"D{k:02d}" for k in range(1, 25)] + [f"V{k:02d}" for k in range(1, 25)]
    bu = {"units": "body units (segment length 1; body length 20.4)"}
    return xr.Dataset(
        {
            "x": (("time", "segment"), np.asarray(px), bu),
            "y": (("time", "segment"), np.asarray(py), bu),
            "phi": (("time", "segment"), phi, {"units": "rad"}),
            "midline_x": (("time", "midline_point"), np.asarray(mx), bu),
            "midline_y": (("time", "midline_point"), np.asarray(my), bu),
            "muscle_force": (("time", "muscle"), F, {"units": "body force units"}),
            "body_state": (("time", "body_variable"), Y),
        },
        coords={
            "time": ("time", t, {"units": "s"}),
            "segment": np.arange(1, 25),
            "midline_point": np.arange(192),
            "muscle": labels,
            "side": ("muscle", ["dorsal"] * 24 + ["ventral"] * 24),
        },
        attrs={"title": "modworm body driven by given forces"},
    )


def body_forces_from_neural(model: WormModel, neural: xr.Dataset) -> np.ndarray:
    """Muscle forces (T, 48) produced by a recorded neural run (its ΔV = V − Vth)."""
    dV = (neural["V"] - neural["Vth"]).sel(neuron=list(model.nervous_system.neurons)).values
    muscles = model.muscles

    def step(state, d):
        state, f = muscles.step(state, d, float(neural.time[1] - neural.time[0]))
        return state, f

    _, F = jax.lax.scan(step, muscles.init_state(), jnp.asarray(dV))
    return np.asarray(F)
