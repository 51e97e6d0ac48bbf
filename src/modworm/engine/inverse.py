"""Inverse integration (docs/equations.md §7, Fig. 2–3): drive the worm with an external
travelling force wave, through its nervous system or on its body directly."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import jax.numpy as jnp
import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.engine._grid import time_grid
from modworm.engine.body_only import simulate_body
from modworm.engine.closed_loop import simulate_model
from modworm.feedback import WaveDirection, forces_to_voltage, travelling_wave_forces

if TYPE_CHECKING:
    from modworm.model import WormModel

__all__ = ["WaveTarget", "inverse_integration"]

#: Where the wave acts: through the nervous system (``M⁺ E``) or on the body directly.
WaveTarget = Literal["nervous_system", "body"]


def inverse_integration(
    model: WormModel,
    *,
    duration_s: float,
    dt_s: float = 0.01,
    direction: WaveDirection = "forward",
    period_s: float = 2.0,
    wavelength_body: float = 1.0,
    amplitude: float | None = None,
    turn_bias: float = 0.0,
    on: WaveTarget = "nervous_system",
    **simulate_kwargs: Any,
) -> xr.Dataset:
    """Drive the worm with an external travelling force wave (docs/equations.md §7, Fig. 2–3).

    ``on="nervous_system"``: the wave forces ``E(t)`` (dorsal/ventral, 48) are turned into
    muscle inputs (inverse of the activation, :meth:`StaticMuscles.inputs_from_forces`),
    split left/right (Eqs. 22–23) and into voltages ``V_E = M⁺ E`` that are superposed
    on the nervous system; the resulting neural activity drives the body through the
    muscles. ``on="body"``: the same forces act on the body directly (no nervous
    system), the comparison of Fig. 2. Other keyword arguments go to
    :func:`simulate_model` (e.g. ``stimulus``, ``seed``). ``direction``: ``"forward"``
    (head → tail) or ``"backward"`` (:data:`~modworm.feedback.WaveDirection`).
    """
    t = time_grid(duration_s, dt_s)
    kw = {} if amplitude is None else {"amplitude": amplitude}
    E = np.asarray(
        travelling_wave_forces(
            t,
            direction=direction,
            period_s=period_s,
            wavelength_body=wavelength_body,
            turn_bias=turn_bias,
            **kw,
        )
    )
    if on == "body":
        return simulate_body(model.body, E, dt_s=dt_s, body0=simulate_kwargs.get("body0"))
    if on != "nervous_system":
        raise ModwormError(f"on must be 'nervous_system' or 'body'; got {on!r}.")
    inputs = np.asarray(model.muscles.inputs_from_forces(jnp.asarray(E)))
    V_E = np.asarray(forces_to_voltage(model.muscle_map, inputs))
    ds = simulate_model(
        model, duration_s=duration_s, dt_s=dt_s, external_voltage_mV=V_E, **simulate_kwargs
    )
    ds.attrs["inverse_integration"] = (
        f"{direction} wave, period {period_s} s, wavelength {wavelength_body} body lengths"
    )
    return ds
