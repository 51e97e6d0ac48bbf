"""Curvature kymograph, undulation frequency and wavelength on known waves."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from modworm._errors import ModwormError
from modworm.analysis import (
    curvature_kymograph,
    undulation,
    undulation_frequency,
    undulation_wavelength,
)

H = np.array([1.0] * 20 + [0.1] * 4)
CENTRES = np.cumsum(H) - H / 2
BL = 20.4


def travelling_phi(t, f_hz, lam_units, amp=0.4, direction=+1, heading=0.7):
    """Segment angles of a wave travelling head → tail (direction +1) or back."""
    return heading + amp * np.sin(
        2 * np.pi * (CENTRES[None, :] / lam_units - direction * f_hz * t[:, None])
    )


def test_kymograph_constant_bend():
    phi = 0.1 * np.arange(24)[None, :].repeat(5, axis=0) + 1.0
    k = curvature_kymograph(phi)
    assert k.shape == (5, 23)
    np.testing.assert_allclose(k, 0.1)
    kl = curvature_kymograph(phi, per_length=True)
    spacing = 0.5 * (H[:-1] + H[1:])
    np.testing.assert_allclose(kl, np.broadcast_to(0.1 / spacing, kl.shape))
    # angles given modulo 2π give the same bends
    np.testing.assert_allclose(curvature_kymograph(np.mod(phi * 30, 2 * np.pi)), 3.0, atol=1e-12)


def test_kymograph_head_to_tail_order():
    phi = np.zeros((2, 24))
    phi[:, 3:] = 0.5  # bend at joint 3 (between segments 3 and 4, 0-based 2 → 3)
    k = curvature_kymograph(phi)
    assert np.flatnonzero(k[0]).tolist() == [2]


@pytest.mark.parametrize("direction", [+1, -1])
@pytest.mark.parametrize(("f_hz", "lam_bl"), [(0.5, 0.65), (1.3, 1.2), (0.25, 0.4)])
def test_frequency_and_wavelength_recovered(t_grid, direction, f_hz, lam_bl):
    phi = travelling_phi(t_grid, f_hz, lam_bl * BL, direction=direction)
    u = undulation(phi, t_grid)
    assert u.frequency_hz == pytest.approx(f_hz, rel=0.005)
    assert u.wavelength_body_lengths == pytest.approx(lam_bl, rel=0.01)
    assert u.direction == ("head_to_tail" if direction > 0 else "tail_to_head")
    assert u.wave_speed_body_lengths_per_s == pytest.approx(f_hz * lam_bl, rel=0.015)
    assert undulation_frequency(phi, t_grid) == pytest.approx(u.frequency_hz)
    assert undulation_wavelength(phi, t_grid) == pytest.approx(u.wavelength_body_lengths)
    # all 23 joints (tail included) give the same answer on a clean wave
    all_j = undulation(phi, t_grid, joints=range(23))
    assert all_j.wavelength_body_lengths == pytest.approx(lam_bl, rel=0.01)


def test_jitter_noise_and_transient_are_ignored(t_grid):
    rng = np.random.default_rng(1)
    phi = travelling_phi(t_grid, 0.8, 0.7 * BL)
    phi = phi + 0.05 * np.sin(2 * np.pi * 12.0 * t_grid)[:, None] * rng.normal(size=24)
    phi = phi + 0.02 * rng.normal(size=phi.shape)
    phi[t_grid < 1.0] += 2.0 * np.sin(2 * np.pi * 0.15 * t_grid[t_grid < 1.0])[:, None]
    u = undulation(phi, t_grid, discard_s=1.0)
    assert u.frequency_hz == pytest.approx(0.8, rel=0.01)
    assert u.wavelength_body_lengths == pytest.approx(0.7, rel=0.03)


def test_dataset_input(t_grid, wave_body, result_dataset):
    x, y = wave_body(1.0, t_grid)
    phi = travelling_phi(t_grid, 0.6, 12.0)
    ds = result_dataset(t_grid, x, y, phi=phi)
    k = curvature_kymograph(ds)
    assert isinstance(k, xr.DataArray) and k.dims == ("time", "joint")
    assert k.attrs["units"] == "rad" and k.joint.values[0] == 1
    assert curvature_kymograph(ds, per_length=True).attrs["units"] == "rad / body unit"
    assert undulation_frequency(ds) == pytest.approx(0.6, rel=0.005)
    assert undulation_wavelength(ds) == pytest.approx(12.0 / BL, rel=0.01)


def test_errors(t_grid):
    phi = travelling_phi(t_grid, 0.5, 10.0)
    with pytest.raises(ModwormError, match="t_s"):
        undulation(phi)
    with pytest.raises(ModwormError, match="frames remain"):
        undulation(phi, t_grid, discard_s=13.98)
    with pytest.raises(ModwormError, match="regular"):
        undulation(phi, t_grid**1.01)
    with pytest.raises(ModwormError, match="no body wave"):
        undulation(np.zeros_like(phi), t_grid)
    with pytest.raises(ModwormError, match="band_hz"):
        undulation(phi, t_grid, band_hz=(2.0, 1.0))
    with pytest.raises(ModwormError, match="joints"):
        undulation(phi, t_grid, joints=[0, 40])
    with pytest.raises(ModwormError, match="segment_lengths"):
        curvature_kymograph(phi[:, :10], per_length=True)
    with pytest.raises(ModwormError, match="shape"):
        curvature_kymograph(phi[:, 0])
