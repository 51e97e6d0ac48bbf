"""Parity of the body with the reference closed-loop run driven by its recorded forces.

``run_closed_loop_gentle_posterior_14s.npz`` is a tight solve (Dormand–Prince,
rtol 1e-8, atol 1e-6). Its ``muscle_force[k]`` acts over ``[t_k, t_{k+1}]`` (a tight
SciPy solve from ``body0`` reproduces the first steps to 1e-6 rad with that alignment,
and is 0.2 rad off with ``muscle_force[k + 1]``). Replaying the forces open loop from
``body0`` must stay within the README's tolerances after the first second:
smoothed φ ≤ 15 %, centre of mass ≤ 0.25 body lengths, speed over 7–14 s ≤ 10 %.
The raw angles carry a 50–800 Hz elastic buzz whose phase is chaotic (two tight
solves differing by 1e-9 rad in ``body0`` differ by ~13 % raw, ~5 % smoothed).
"""

from __future__ import annotations

import numpy as np
import pytest

from modworm.body import Body, scipy_solve_body, segment_points, solve_body, state_from_body0

pytestmark = pytest.mark.regression


@pytest.fixture(scope="module")
def replay(posterior_run):
    r = posterior_run
    sol = solve_body(Body(), state_from_body0(r["body0"]), r["muscle_force"][:-1], 0.01)
    return sol


def test_force_rows_act_over_the_following_interval(posterior_run):
    r = posterior_run
    y0 = r["body0"]
    ok = scipy_solve_body(Body(), y0, r["muscle_force"][:5], 0.01, rtol=1e-8, atol=1e-6)
    err_ok = np.abs(ok.y[:, 2:26] - r["phi"][:6]).max()
    assert err_ok < 5e-6, f"tight SciPy replay {err_ok:.2e} rad off the reference"
    shifted = scipy_solve_body(Body(), y0, r["muscle_force"][1:2], 0.01, rtol=1e-8, atol=1e-6)
    assert np.abs(shifted.y[1, 2:26] - r["phi"][1]).max() > 1e-2
    np.testing.assert_allclose(ok.y[:, 0], r["x1"][:6], atol=5e-6)
    np.testing.assert_allclose(ok.y[:, 1], r["y1"][:6], atol=5e-6)


def test_fast_integrator_first_steps_close_to_reference(posterior_run, replay):
    r = posterior_run
    err = np.abs(replay.phi[:11] - r["phi"][:11]).max()
    assert err < 0.05, f"raw angles {err:.3f} rad off over the first 0.1 s"


def test_parity_with_reference_run(posterior_run, replay, metrics):
    r = posterior_run
    t = r["t"]
    assert replay.y.shape == (1400, 52) and replay.first_nonfinite is None
    phi_rel = metrics.smoothed_phi_relrms(replay.phi, r["phi"], t)
    x, y = segment_points(replay.phi, replay.x1, replay.y1)
    com = metrics.com_max_distance_bl(x, y, r["x"], r["y"], t)
    v = metrics.signed_speed_bl_s(x, y, t, 7.0, 14.0)
    v_ref = metrics.signed_speed_bl_s(r["x"], r["y"], t, 7.0, 14.0)
    v_rel = abs(v - v_ref) / abs(v_ref)
    summary = (
        f"smoothed phi {phi_rel:.1%} (<= 15%), centre of mass {com:.3f} BL (<= 0.25), "
        f"speed 7-14 s {v:.4f} vs {v_ref:.4f} BL/s ({v_rel:.1%}, <= 10%)"
    )
    assert phi_rel <= 0.15, summary
    assert com <= 0.25, summary
    assert v_rel <= 0.10, summary
    # behaviour of the reference: forward locomotion at about +0.28 BL/s over 2-14 s
    assert metrics.signed_speed_bl_s(r["x"], r["y"], t, 2.0, 14.0) == pytest.approx(0.28, abs=0.01)
    assert metrics.signed_speed_bl_s(x, y, t, 2.0, 14.0) == pytest.approx(0.28, abs=0.02)


def test_midline_of_replay_has_reference_shape(posterior_run, replay):
    from modworm.body import midline

    x, y = segment_points(replay.phi, replay.x1, replay.y1)
    mx, my = midline(x, y)
    assert mx.shape == posterior_run["midline_x"].shape
    # the smoothed midline follows the reference one within the centre-of-mass tolerance
    d = np.hypot(mx - posterior_run["midline_x"], my - posterior_run["midline_y"])
    assert np.median(d[100:]) < 0.25 * 20.4
