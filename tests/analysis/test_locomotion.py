"""Centre of mass, signed velocity, heading and turning on bodies with known motion."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from modworm._errors import ModwormError
from modworm.analysis import (
    center_of_mass,
    distance_travelled,
    head_direction,
    heading,
    locomotion_direction,
    mean_signed_speed,
    net_displacement,
    path_length,
    signed_velocity,
    turning_angle,
)

BL = 20.4
H = np.array([1.0] * 20 + [0.1] * 4)  # base-body segment lengths (docs/equations.md §5)


@pytest.mark.parametrize("speed", [0.3 * BL, -0.1 * BL])
def test_signed_velocity_of_travelling_wave(t_grid, speed, wave_body):
    x, y = wave_body(speed, t_grid)
    v = signed_velocity(x, y, t_grid, unit="body_units")
    np.testing.assert_allclose(v, speed, rtol=1e-9, atol=1e-9)
    v_bl = signed_velocity(x, y, t_grid)
    np.testing.assert_allclose(v_bl, speed / BL, rtol=1e-9)
    v_um = signed_velocity(x, y, t_grid, unit="um")
    np.testing.assert_allclose(v_um, speed / BL * 1000.0, rtol=1e-9)
    v_um2 = signed_velocity(x, y, t_grid, unit="um", body_length_um=800.0)
    np.testing.assert_allclose(v_um2, speed / BL * 800.0, rtol=1e-9)
    assert mean_signed_speed(x, y, t_grid, t0_s=2.0, t1_s=14.0) == pytest.approx(speed / BL)
    expected = "forward" if speed > 0 else "backward"
    assert locomotion_direction(x, y, t_grid, t0_s=2.0) == expected


def test_direction_none_below_threshold(t_grid, wave_body):
    x, y = wave_body(0.005 * BL, t_grid)
    assert locomotion_direction(x, y, t_grid) == "none"
    assert locomotion_direction(x, y, t_grid, threshold_body_lengths_per_s=0.001) == "forward"


def test_velocity_any_posterior_point_for_straight_body(t_grid):
    s = np.arange(24.0)
    x = 5.0 * t_grid[:, None] - s[None, :]
    y = np.zeros_like(x) + 3.0
    for j in (1, 5, 12, -1):
        np.testing.assert_allclose(
            signed_velocity(x, y, t_grid, posterior_index=j, unit="body_units"), 5.0
        )


def test_center_of_mass_and_mass_weighting():
    x = np.tile(np.concatenate([np.arange(20.0), 20 + np.arange(4.0)]), (3, 1))
    y = np.zeros_like(x)
    com = center_of_mass(x, y)
    assert com.shape == (3, 2)
    np.testing.assert_allclose(com[:, 0], x[0].mean())
    heavy = center_of_mass(x, y, mass_weighted=True)
    np.testing.assert_allclose(heavy[:, 0], (H * x[0]).sum() / H.sum())
    np.testing.assert_allclose(center_of_mass(x, y, unit="body_lengths"), com / BL)


def test_path_length_and_net_displacement_straight(t_grid, wave_body):
    x, y = wave_body(2.0, t_grid, amp=0.0)
    duration = t_grid[-1] - t_grid[0]
    assert path_length(x, y, unit="body_units") == pytest.approx(2.0 * duration)
    assert distance_travelled is path_length
    assert net_displacement(x, y, unit="body_units") == pytest.approx(2.0 * duration)
    assert net_displacement(x, y, t_grid, t0_s=1.0, t1_s=3.0) == pytest.approx(4.0 / BL)
    assert path_length(x, y, t_grid, t0_s=1.0, t1_s=3.0, unit="um") == pytest.approx(
        4.0 / BL * 1000
    )


def _circle_body(t, omega, radius=10.0, spacing=0.05):
    """Points on a circle arc rotating at ``omega`` (rad/s), head leading."""
    ang = omega * t[:, None] - np.sign(omega) * spacing * np.arange(24)[None, :]
    return radius * np.cos(ang), radius * np.sin(ang)


@pytest.mark.parametrize("omega", [2 * np.pi / 10.0, -2 * np.pi / 10.0])
def test_circle_turning_angle_and_speed(omega):
    t = np.linspace(0.0, 10.0, 1001)  # one full loop
    x, y = _circle_body(t, omega)
    assert turning_angle(x, y) == pytest.approx(np.sign(omega) * 2 * np.pi, rel=1e-9)
    half = turning_angle(x, y, t, t0_s=0.0, t1_s=5.0)
    assert half == pytest.approx(np.sign(omega) * np.pi, rel=1e-9)
    # the centre of mass of the arc turns on a circle of radius R |mean e^{-ik δ}|
    r_c = 10.0 * abs(np.exp(-1j * 0.05 * np.arange(24)).mean())
    # central differences underestimate by sin(ω dt)/(ω dt) ≈ 1 - 7e-6 here
    v = signed_velocity(x, y, t, unit="body_units")
    np.testing.assert_allclose(v, r_c * abs(omega), rtol=1e-5)
    assert net_displacement(x, y, unit="body_units") == pytest.approx(0.0, abs=1e-9)
    assert path_length(x, y, unit="body_units") == pytest.approx(2 * np.pi * r_c, rel=1e-4)


def test_straight_line_heading_constant(t_grid, wave_body):
    for angle in (0.0, 1.0, -2.5, np.pi):
        x, y = wave_body(3.0, t_grid, amp=0.0, angle=angle)
        h = heading(x, y)
        np.testing.assert_allclose(np.cos(h), np.cos(angle), atol=1e-12)
        np.testing.assert_allclose(np.sin(h), np.sin(angle), atol=1e-12)
        assert np.ptp(h) < 1e-12
        assert turning_angle(x, y) == pytest.approx(0.0, abs=1e-12)
        d = head_direction(x, y)
        np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), 1.0)


def test_dataset_input_gives_dataarrays(t_grid, wave_body, result_dataset):
    x, y = wave_body(0.2 * BL, t_grid)
    ds = result_dataset(t_grid, x, y)
    v = signed_velocity(ds)
    assert isinstance(v, xr.DataArray) and v.dims == ("time",)
    assert v.attrs["units"] == "body lengths/s"
    np.testing.assert_allclose(v.values, signed_velocity(x, y, t_grid))
    assert signed_velocity(ds, unit="um").attrs["units"] == "µm/s"
    assert mean_signed_speed(ds, t0_s=2.0) == pytest.approx(0.2)
    assert locomotion_direction(ds) == "forward"
    com = center_of_mass(ds)
    assert com.dims == ("time", "component") and list(com.component.values) == ["x", "y"]
    assert heading(ds).attrs["units"] == "rad"
    assert head_direction(ds).shape == (len(t_grid), 2)
    assert turning_angle(ds, t0_s=1.0, t1_s=2.0) == pytest.approx(0.0, abs=1e-12)
    assert path_length(ds) > 0 and net_displacement(ds) > 0
    assert ds["x"].shape == x.shape  # input untouched


def test_input_errors(t_grid, wave_body, result_dataset):
    x, y = wave_body(1.0, t_grid)
    with pytest.raises(ModwormError, match="shape"):
        signed_velocity(x, y[:, :5], t_grid)
    with pytest.raises(ModwormError, match="t_s"):
        signed_velocity(x, y)
    with pytest.raises(ModwormError, match="t_s"):
        signed_velocity(x, y, t_grid[:-1])
    with pytest.raises(ModwormError, match="increasing"):
        signed_velocity(x, y, t_grid[::-1])
    bad = x.copy()
    bad[5, 3] = np.nan
    with pytest.raises(ModwormError, match="non-finite"):
        signed_velocity(bad, y, t_grid)
    with pytest.raises(ModwormError, match="posterior_index"):
        signed_velocity(x, y, t_grid, posterior_index=0)
    with pytest.raises(ModwormError, match="unit"):
        signed_velocity(x, y, t_grid, unit="mm")  # type: ignore[arg-type]
    with pytest.raises(ModwormError, match="window"):
        mean_signed_speed(x, y, t_grid, t0_s=20.0, t1_s=30.0)
    with pytest.raises(ModwormError, match="no variable 'x'"):
        signed_velocity(xr.Dataset({"a": ("time", t_grid)}, coords={"time": t_grid}))
    with pytest.raises(ModwormError, match="not both"):
        signed_velocity(result_dataset(t_grid, x, y), y)


@pytest.mark.regression
@pytest.mark.parametrize(
    ("name", "expected"),
    [("gentle_posterior", 0.28), ("gentle_anterior", -0.08)],
)
def test_reference_closed_loop_speed(reference_dir, name, expected):
    z = np.load(reference_dir / f"run_closed_loop_{name}_14s.npz", allow_pickle=False)
    v = mean_signed_speed(z["x"], z["y"], z["t"], t0_s=2.0, t1_s=14.0)
    assert v == pytest.approx(expected, abs=0.01), f"{name}: {v:+.4f} body lengths/s"
    assert locomotion_direction(z["x"], z["y"], z["t"], t0_s=2.0) == (
        "forward" if expected > 0 else "backward"
    )
