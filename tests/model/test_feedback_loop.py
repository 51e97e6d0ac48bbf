"""The loop without the body: feedback timing, parity of ΔV and forces, errors."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.stimulus import preset


def rel_rms(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


@pytest.mark.regression
def test_feedback_loop_matches_reference_neural_and_forces(reference_loop):
    """Nervous system + muscles + delayed feedback (the body does not enter the reference
    feedback) against the tight reference closed loop, over 14 s after the first second:
    tolerances of ../shared/reference/README.md (ΔV 3%, forces 10%)."""
    from modworm.engine import simulate_model

    model, ref = reference_loop
    ds = simulate_model(
        model,
        duration_s=14.0,
        stimulus=preset("gentle_posterior"),
        V0=ref["V0"],
        s0=ref["s0"],
        include_body=False,
    )
    dV = (ds.V - ds.Vth).values
    dV_ref = ref["V"] - ref["Vth"]
    e_v = rel_rms(dV[100:], dV_ref[100:])
    e_f = rel_rms(ds.muscle_force.values[100:], ref["muscle_force"][100:])
    assert e_v <= 0.03, f"ΔV relative rms {100 * e_v:.3f}% > 3%"
    assert e_f <= 0.10, f"muscle forces relative rms {100 * e_f:.2f}% > 10%"


def test_feedback_voltage_is_delayed_projection():
    """V_E(t_k) = α M⁺ M ΔV(t_k − t_d) from the start step on, zero before
    (docs/equations.md §6)."""
    from modworm.body import Body
    from modworm.data import load_connectome
    from modworm.engine import simulate_model
    from modworm.feedback import ProprioceptiveFeedback
    from modworm.model import WormModel
    from modworm.muscle import MuscleMap, StaticMuscles
    from modworm.neural import NervousSystem

    system = NervousSystem.from_connectome(load_connectome("varshney2011"))
    mm = MuscleMap.public().reorder(system.neurons)
    fb = ProprioceptiveFeedback(mm, gain=0.7, delay_s=0.3, start_s=0.55)
    model = WormModel(
        nervous_system=system, muscle_map=mm, muscles=StaticMuscles(mm), body=Body(), feedback=fb
    )
    ds = simulate_model(
        model, duration_s=1.5, stimulus=preset("gentle_posterior"), include_body=False
    )
    dV = (ds.V - ds.Vth).values
    VE = ds.V_E.values
    P = np.asarray(fb.operator(mm))
    assert np.all(VE[:55] == 0.0)
    for k in (55, 80, 120, 148):
        np.testing.assert_allclose(VE[k], P @ dV[k - 30], rtol=1e-9, atol=1e-9)
    assert np.abs(VE[55:]).max() > 0


def test_feedback_delay_longer_than_run_is_refused():
    from modworm.engine import simulate_model
    from modworm.model import default_model

    model = default_model()
    model = model.replace(feedback=type(model.feedback)(model.muscle_map, delay_s=5.0))
    with pytest.raises(ModwormError, match="delay"):
        simulate_model(model, duration_s=2.0, include_body=False)


def test_bad_body_state_and_external_inputs_are_refused():
    from modworm.engine import simulate_model
    from modworm.model import default_model

    model = default_model(feedback=False)
    with pytest.raises(ModwormError, match="52 values"):
        simulate_model(model, duration_s=0.1, body0=np.zeros(50))
    with pytest.raises(ModwormError, match=r"\(10, 279\)"):
        simulate_model(model, duration_s=0.1, external_voltage_mV=np.zeros((9, 279)))
    with pytest.raises(ModwormError, match=r"\(10, 48\)"):
        simulate_model(model, duration_s=0.1, external_forces=np.zeros((10, 24)))
    with pytest.raises(ModwormError, match="non-finite"):
        simulate_model(model, duration_s=0.1, body0=np.full(52, np.nan))
