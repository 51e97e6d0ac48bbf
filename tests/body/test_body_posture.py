"""Initial posture, body points and midline against the reference conventions (MODEL.md §5)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.body import (
    Body,
    initial_posture,
    initial_state,
    midline,
    segment_points,
    state_from_body0,
)


def test_initial_state_is_reference_body0(posterior_run):
    np.testing.assert_array_equal(initial_state(Body()), posterior_run["body0"])
    np.testing.assert_array_equal(state_from_body0(posterior_run["body0"]), posterior_run["body0"])


def test_initial_posture_offset_and_orientation():
    x1, y1, phi = initial_posture()
    x1b, y1b, phib = initial_posture(offset_bu=(2.0, -1.0), orientation_rad=0.5)
    assert (x1b - x1, y1b - y1) == (2.0, -1.0)
    np.testing.assert_allclose(phib - phi, 0.5)
    # rotating the angles rotates the body about the first segment's position
    xa, ya = segment_points(phi, x1, y1)
    xb, yb = segment_points(phib, x1b, y1b)
    c, s = np.cos(0.5), np.sin(0.5)
    np.testing.assert_allclose(xb - 2.0, c * xa - s * ya, atol=1e-12)
    np.testing.assert_allclose(yb + 1.0, s * xa + c * ya, atol=1e-12)
    y = initial_state(offset_bu=(2.0, -1.0), orientation_rad=0.5)
    assert y[0] == 2.0 and y[1] == -1.0 and np.all(y[26:] == 0)


def test_segment_points_match_reference_arrays(posterior_run):
    r = posterior_run
    x, y = segment_points(r["phi"], r["x1"], r["y1"])
    np.testing.assert_allclose(x, r["x"], atol=1e-12)
    np.testing.assert_allclose(y, r["y"], atol=1e-12)
    # JAX in, JAX out, same numbers
    xj, yj = segment_points(
        jnp.asarray(r["phi"][5]), jnp.asarray(r["x1"][5]), jnp.asarray(r["y1"][5])
    )
    np.testing.assert_allclose(np.asarray(xj), r["x"][5], atol=1e-12)


def test_segment_points_reference_quirk_at_tail():
    # X_21 - X_20 uses h_21 (0.1) for both halves: point 21 - point 20 = 0.55 cos φ_20
    phi = np.zeros(24)
    x, _ = segment_points(phi, 0.0, 0.0)
    assert x[0] == pytest.approx(-0.5)
    assert x[20] - x[19] == pytest.approx(0.55)
    assert x[21] - x[20] == pytest.approx(0.1)


def test_midline_matches_reference_arrays(posterior_run):
    r = posterior_run
    mx, my = midline(r["x"], r["y"])
    assert mx.shape == (1400, 192)
    # the reference stores float32
    np.testing.assert_allclose(mx, r["midline_x"], atol=2e-5)
    np.testing.assert_allclose(my, r["midline_y"], atol=2e-5)
    # other SciPy boundary modes do not reproduce the reference
    from scipy.ndimage import gaussian_filter1d

    raw_x, _ = midline(r["x"], r["y"], sigma_samples=0)
    nearest = gaussian_filter1d(raw_x, 5, axis=0, mode="nearest")
    assert np.abs(nearest - r["midline_x"]).max() > 1e-2


def test_midline_interpolation_extrapolates_past_last_point():
    x = np.tile(np.arange(24.0), (3, 1))
    mx, _ = midline(x, np.zeros_like(x), sigma_samples=0)
    np.testing.assert_allclose(mx[0], np.linspace(0, 24, 192), atol=1e-12)


def test_bad_posture_inputs_raise():
    with pytest.raises(ModwormError, match=r"`body0` must have 52 values"):
        state_from_body0(np.zeros(50))
    with pytest.raises(ModwormError, match=r"`body0` must be finite"):
        state_from_body0(np.full(52, np.nan))
    with pytest.raises(ModwormError, match=r"offset_bu=\.\.\.\)` must be a pair"):
        initial_posture(offset_bu=(1.0, 2.0, 3.0))
    with pytest.raises(ModwormError, match=r"orientation_rad=\.\.\.\)` must be finite"):
        initial_posture(orientation_rad=float("nan"))
    with pytest.raises(ModwormError, match=r"24 angles on its last axis"):
        segment_points(np.zeros(23), 0.0, 0.0)
    with pytest.raises(ModwormError, match=r"needs two arrays"):
        midline(np.zeros(24), np.zeros(24))
