"""Open-loop modes and inverse integration (docs/equations.md §6, §7)."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError, SimulationBlowUpError
from modworm.stimulus import preset


@pytest.fixture(scope="module")
def public_model():
    from modworm.model import default_model

    return default_model()


def test_body_driven_by_recorded_neural_run_reproduces_the_loop(public_model):
    """Feedback does not depend on the body, so replaying the neural run's forces on the
    body alone must give the closed loop's body exactly (same integrator)."""
    from modworm.engine import body_forces_from_neural, simulate_body, simulate_model

    kw = dict(duration_s=2.0, stimulus=preset("gentle_posterior"), seed=1)
    loop = simulate_model(public_model, **kw)
    neural = simulate_model(public_model, include_body=False, **kw)
    F = body_forces_from_neural(public_model, neural)
    np.testing.assert_allclose(F, loop.muscle_force.values, rtol=1e-10, atol=1e-8)
    body = simulate_body(public_model.body, F)
    np.testing.assert_allclose(body.x.values, loop.x.values, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(body.midline_y.values, loop.midline_y.values, atol=1e-9)


@pytest.mark.parametrize("direction, sign", [("forward", 1), ("backward", -1)])
def test_wave_force_on_the_body_directly_moves_in_its_direction(public_model, direction,
                                                                sign):
    from modworm.analysis import mean_signed_speed
    from modworm.engine import inverse_integration

    ds = inverse_integration(public_model, duration_s=6.0, direction=direction, on="body")
    v = float(mean_signed_speed(ds, t0_s=2.0))
    assert sign * v > 0.05, f"{direction} wave on the body: speed {v:+.3f} BL/s"


@pytest.mark.regression
def test_inverse_integration_forward_wave_drives_forward_crawling(reference_loop):
    """Fig. 2: a forward wave turned into neural input (M⁺ E) drives the body forward."""
    from modworm.analysis import mean_signed_speed
    from modworm.engine import inverse_integration

    model, _ = reference_loop
    ds = inverse_integration(model.replace(feedback=None), duration_s=8.0,
                             direction="forward")
    v = float(mean_signed_speed(ds, t0_s=2.0))
    assert v > 0.1, f"speed {v:+.3f} BL/s"
    assert np.abs(ds.V_E.values).max() > 0


def test_inverse_integration_refuses_unknown_target(public_model):
    from modworm.engine import inverse_integration

    with pytest.raises(ModwormError, match="nervous_system' or 'body"):
        inverse_integration(public_model, duration_s=1.0, on="muscles")


def test_body_blow_up_reports_when_and_where(public_model, tmp_path):
    """Absurd external forces make the rod non-finite: the run stops with the time and
    the body variable, and the partial result is saved."""
    from modworm.engine import simulate_model

    T = 100
    F = np.zeros((T, 48))
    F[50:, :24] = 1e12
    path = tmp_path / "partial.nc"
    with pytest.raises(SimulationBlowUpError) as e:
        simulate_model(public_model.replace(feedback=None), duration_s=1.0,
                       external_forces=F, blowup_path=path)
    assert "body" in e.value.where
    assert 0.5 <= e.value.time_s <= 1.0
    assert path.exists() and e.value.partial.sizes["time"] >= 50
