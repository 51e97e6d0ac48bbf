"""modworm.plot: kymograph, muscle raster and trajectory."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.plot import kymograph, muscle_raster, trajectory
from modworm.plot._kymograph import joint_curvature
from modworm.plot._trajectory import centre_of_mass


@pytest.mark.parametrize("plot", [kymograph, muscle_raster, trajectory])
def test_each_plot_writes_a_png_of_the_requested_size(plot, closed_ds, tmp_path):
    out = plot(closed_ds, tmp_path / f"{plot.__name__}.png", figsize=(5, 4), dpi=60)
    assert out == tmp_path / f"{plot.__name__}.png"
    assert out.stat().st_size > 0
    assert iio.imread(out).shape[:2] == (240, 300)


@pytest.mark.parametrize(
    ("plot", "var"), [(kymograph, "phi"), (muscle_raster, "muscle_force"), (trajectory, "x")]
)
def test_each_plot_names_the_missing_variable(plot, var, neural_ds, tmp_path):
    with pytest.raises(ModwormError, match=var):
        plot(neural_ds, tmp_path / "p.png")
    assert not (tmp_path / "p.png").exists()


def test_options(closed_ds, tmp_path):
    kymograph(closed_ds, tmp_path / "k.png", smooth_s=0.0, clip_rad=0.5, t_min_s=0.5)
    muscle_raster(closed_ds, tmp_path / "m.png", force_max=3000.0, t_max_s=1.0)
    trajectory(closed_ds, tmp_path / "t.png", units="mm", n_postures=0)
    with pytest.raises(ModwormError, match="units"):
        trajectory(closed_ds, tmp_path / "t.png", units="furlongs")
    with pytest.raises(ModwormError, match="smooth_s"):
        kymograph(closed_ds, tmp_path / "k.png", smooth_s=-1.0)


def test_trajectory_falls_back_to_the_segment_points(closed_ds, tmp_path):
    out = trajectory(closed_ds.drop_vars(["midline_x", "midline_y"]), tmp_path / "t.png")
    assert out.stat().st_size > 0


def test_trajectory_with_the_midline_only_and_partly_non_finite(closed_ds, tmp_path):
    ds = closed_ds.drop_vars(["x", "y"])
    ds["midline_x"][-20:] = np.nan
    assert trajectory(ds, tmp_path / "t.png").stat().st_size > 0


def test_muscle_sides_come_from_labels_without_a_side_coordinate(closed_ds, tmp_path):
    ds = closed_ds.drop_vars("side")
    assert muscle_raster(ds, tmp_path / "m.png").exists()
    ds = ds.assign_coords(muscle=[f"M{i}" for i in range(48)])
    with pytest.raises(ModwormError, match="dorsal"):
        muscle_raster(ds, tmp_path / "m2.png")


def test_joint_curvature_wraps_across_pi():
    phi = np.array([[np.pi - 0.1, -np.pi + 0.1, -np.pi + 0.3]])
    np.testing.assert_allclose(joint_curvature(phi), [[0.2, 0.2]], atol=1e-12)


def test_centre_of_mass_is_the_mean_of_the_points():
    x = np.array([[0.0, 2.0, 4.0]])
    y = np.array([[1.0, 1.0, 4.0]])
    cx, cy = centre_of_mass(x, y)
    assert cx[0] == 2.0 and cy[0] == 2.0
