"""Initial posture, body points and midline against the reference conventions
(docs/equations.md §5)."""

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

#: |ours - reference| for the initial angles φ_k = arcsin(sin x_{k+1} - sin x_k),
#: x_k = linspace(0, 2π, 25), both evaluated in float64 but by different NumPy releases
#: (1 ulp apart with numpy 2.4.6). With u = 2^-53 (unit roundoff), per evaluation, against
#: exact arithmetic on the same double 2π:
#:   x_k: two roundings (2π/24, then k·step), each ≤ u·x_k ≤ 2π·u  → |δx| ≤ 4π·u ≈ 12.6u
#:   sin: ≤ 1 ulp (NumPy's accuracy tests, umath-validation-set-sin.csv: float64 1 ulp),
#:        ≤ u for |sin| < 1, plus |cos|·|δx| ≤ 12.6u                   → ≤ 13.6u
#:   the difference of two sines (2 × 13.6u) and its rounding (≤ u/4, |d| ≤ 0.27) → ≤ 27.5u
#:   arcsin: slope ≤ 1/sqrt(1 - 0.262²) = 1.04 (→ 28.6u), plus 1 ulp of |φ| ≤ 0.262
#:        (arcsin is also 1 ulp in those tests; u/2 here)                → ≤ 29.1u
#: and two independent evaluations (ours now, the reference's then): ≤ 58.2u < 64u = 2^-47
#: ≈ 7.1e-15 rad (the observed difference: 2.8e-17 = 0.25u at 0.16 rad). x1, y1 (0 + 0,
#: sin 0) and the 26 velocities (0) are exact in any release.
POSTURE_ATOL = 64 * 2.0**-53


def test_initial_state_is_reference_body0(posterior_run):
    body0 = posterior_run["body0"]
    ours = initial_state(Body())
    np.testing.assert_allclose(ours, body0, rtol=0, atol=POSTURE_ATOL)
    assert ours[0] == body0[0] == 0 and ours[1] == body0[1] == 0
    assert np.all(ours[26:] == 0) and np.all(body0[26:] == 0)
    # a copy of the given array: the package against itself, bit for bit
    np.testing.assert_array_equal(state_from_body0(body0), body0)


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
