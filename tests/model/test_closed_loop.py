"""The closed loop with the body: parity with the reference runs and a SciPy loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from modworm.stimulus import preset

BODY_LENGTH = 20.4


def rel_rms(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def _com(x, y):
    return np.stack([np.mean(x, axis=1), np.mean(y, axis=1)], axis=1)


@pytest.fixture(scope="module")
def posterior_run(reference_loop):
    from modworm.engine import simulate_model

    model, ref = reference_loop
    ds = simulate_model(model, duration_s=14.0, stimulus=preset("gentle_posterior"),
                        V0=ref["V0"], s0=ref["s0"], body0=ref["body0"])
    return ds, ref


@pytest.mark.regression
def test_posterior_touch_parity_with_reference(posterior_run):
    """Tolerances of ../shared/reference/README.md (3× the reference's own solver spread)."""
    from modworm.analysis import mean_signed_speed

    ds, ref = posterior_run
    k = slice(100, None)  # after the first second
    e_v = rel_rms((ds.V - ds.Vth).values[k], (ref["V"] - ref["Vth"])[k])
    e_f = rel_rms(ds.muscle_force.values[k], ref["muscle_force"][k])
    smooth = lambda a: gaussian_filter1d(a, 5, axis=0)  # noqa: E731
    e_phi = rel_rms(smooth(ds.phi.values)[k], smooth(ref["phi"])[k])
    com_err = np.max(np.linalg.norm(_com(ds.x.values, ds.y.values)[k]
                                    - _com(ref["x"], ref["y"])[k], axis=1)) / BODY_LENGTH
    v = float(mean_signed_speed(ds, t0_s=7.0))
    v_ref = float(mean_signed_speed(ref["x"], ref["y"], ref["t"], t0_s=7.0))
    msg = (f"ΔV {100 * e_v:.2f}%, forces {100 * e_f:.2f}%, smoothed φ {100 * e_phi:.2f}%, "
           f"COM {com_err:.3f} BL, speed {v:+.4f} vs {v_ref:+.4f} BL/s")
    assert e_v <= 0.03, msg
    assert e_f <= 0.10, msg
    assert e_phi <= 0.15, msg
    assert com_err <= 0.25, msg
    assert v > 0 and abs(v - v_ref) <= 0.10 * abs(v_ref), msg


@pytest.mark.regression
def test_posterior_touch_crawls_forward_at_reference_speed(posterior_run):
    from modworm.analysis import locomotion_direction, mean_signed_speed

    ds, ref = posterior_run
    v = float(mean_signed_speed(ds, t0_s=2.0))
    assert locomotion_direction(ds, t0_s=2.0) == "forward"
    assert 0.25 <= v <= 0.31, f"speed over 2–14 s {v:+.3f} BL/s, reference +0.28"


@pytest.mark.regression
def test_anterior_touch_crawls_backward(reference_loop, reference_dir, model_order):
    from modworm.analysis import locomotion_direction, mean_signed_speed
    from modworm.engine import simulate_model

    model, _ = reference_loop
    with np.load(reference_dir / "run_closed_loop_gentle_anterior_14s.npz") as z:
        ref = {k: z[k] for k in ("V0", "s0", "body0", "x", "y", "t")}
    ref = model_order(model, ref)
    ds = simulate_model(model, duration_s=14.0, stimulus=preset("gentle_anterior"),
                        V0=ref["V0"], s0=ref["s0"], body0=ref["body0"])
    v = float(mean_signed_speed(ds, t0_s=2.0))
    v_ref = float(mean_signed_speed(ref["x"], ref["y"], ref["t"], t0_s=2.0))
    assert locomotion_direction(ds, t0_s=2.0) == "backward", f"speed {v:+.3f} BL/s"
    assert abs(v - v_ref) <= 0.25 * abs(v_ref), f"speed {v:+.4f} vs reference {v_ref:+.4f}"


@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_loop_matches_scipy_loop_without_feedback():
    """Our loop against SciPy (LSODA rtol 1e-8 / RK45 rtol 1e-8) on the same equations."""
    from modworm.engine import simulate_model
    from modworm.engine.scipy_loop import scipy_reference_loop
    from modworm.model import default_model

    model = default_model(feedback=False)
    kw = dict(duration_s=0.6, stimulus=preset("gentle_posterior"), seed=3)
    ds = simulate_model(model, **kw)
    ref = scipy_reference_loop(model, neural_rtol=1e-8, neural_atol=1e-6, body_rtol=1e-8,
                               body_atol=1e-8, **kw)
    k = slice(30, None)
    e_v = rel_rms((ds.V - ds.Vth).values[k], (ref["V"] - ref["Vth"])[k])
    e_f = rel_rms(ds.muscle_force.values[k], ref["muscle_force"][k])
    # raw angles carry undamped 10–13 Hz elastic jitter whose phase depends on the solver
    # (../shared/reference/README.md): compare them smoothed, and the first point
    phi = gaussian_filter1d(ds.body_state.values[:, 2:26], 5, axis=0)[k]
    phi_ref = gaussian_filter1d(ref["body"][:, 2:26], 5, axis=0)[k]
    e_phi = rel_rms(phi, phi_ref)
    e_x = np.max(np.abs(ds.body_state.values[k, :2] - ref["body"][k, :2])) / BODY_LENGTH
    msg = (f"ΔV {100 * e_v:.3f}%, forces {100 * e_f:.3f}%, smoothed φ {100 * e_phi:.2f}%, "
           f"head point {e_x:.4f} BL")
    assert e_v <= 0.01, msg
    assert e_f <= 0.02, msg
    assert e_phi <= 0.05, msg
    assert e_x <= 0.01, msg
