"""modworm.plot.raster: ΔV raster (paper Fig. 3 style)."""

from __future__ import annotations

import os

import imageio.v3 as iio
import numpy as np
import pytest

from modworm._errors import ModwormError, UnknownNameError
from modworm.plot import raster
from modworm.plot._common import robust_limit
from modworm.plot._raster import _select_rows, _sort_by_group


def _png_shape(path):
    assert path.exists() and path.stat().st_size > 0
    return iio.imread(path).shape


def test_raster_writes_png_of_the_requested_size(neural_ds, tmp_path):
    out = raster(neural_ds, tmp_path / "r.png", figsize=(6, 4), dpi=50)
    assert out == tmp_path / "r.png"
    assert _png_shape(out)[:2] == (200, 300)


def test_raster_subset_window_and_clip(neural_ds, tmp_path):
    out = raster(
        neural_ds,
        str(tmp_path / "r.png"),
        neurons=["N03", "inter"],
        t_min_s=1.0,
        t_max_s=2.5,
        clip_mV=3.0,
        figsize=(5, 3),
        dpi=40,
    )
    assert _png_shape(out)[:2] == (120, 200)


def test_raster_without_groups_and_other_formats(make_neural, tmp_path):
    ds = make_neural(groups=False)
    for suffix in (".pdf", ".svg"):
        out = raster(ds, tmp_path / f"r{suffix}", figsize=(4, 3), dpi=40)
        assert out.stat().st_size > 0


def test_raster_rejects_a_dataset_without_v_and_vth(neural_ds, tmp_path):
    with pytest.raises(ModwormError, match=r"needs the variable\(s\) \['V', 'Vth'\].*'Vth'"):
        raster(neural_ds.drop_vars("Vth"), tmp_path / "r.png")
    with pytest.raises(ModwormError, match="missing"):
        raster(neural_ds[["s"]], tmp_path / "r.png")
    assert not (tmp_path / "r.png").exists()


def test_raster_rejects_bad_input(neural_ds, tmp_path):
    with pytest.raises(ModwormError, match="xarray.Dataset"):
        raster(neural_ds["V"], tmp_path / "r.png")
    with pytest.raises(ModwormError, match="dimensions"):
        raster(neural_ds.assign(Vth=neural_ds["V"].isel(neuron=0)), tmp_path / "r.png")
    with pytest.raises(ModwormError, match=r"\.png"):
        raster(neural_ds, tmp_path / "r.jpeg")
    with pytest.raises(ModwormError, match="t_min_s < t_max_s"):
        raster(neural_ds, tmp_path / "r.png", t_min_s=2.0, t_max_s=1.0)
    with pytest.raises(ModwormError, match="no samples"):
        raster(neural_ds, tmp_path / "r.png", t_min_s=50.0)
    with pytest.raises(ModwormError, match="clip_mV"):
        raster(neural_ds, tmp_path / "r.png", clip_mV=-1)
    with pytest.raises(ModwormError, match="does not exist"):
        raster(neural_ds, tmp_path / "missing" / "r.png")


def test_unknown_neuron_names_suggest_close_ones(neural_ds, tmp_path):
    with pytest.raises(UnknownNameError, match="N03"):
        raster(neural_ds, tmp_path / "r.png", neurons=["N3x"])


def test_rows_are_sorted_by_group_keeping_the_given_order():
    names = ["M1", "S1", "I1", "M2", "S2"]
    groups = ["motor", "sensory", "inter", "motor", "sensory"]
    rows = _sort_by_group(_select_rows(names, groups, None, "t"), groups)
    assert [names[r] for r in rows] == ["S1", "S2", "I1", "M1", "M2"]
    rows = _sort_by_group(_select_rows(names, groups, ["S2", "motor", "S1", "M1"], "t"), groups)
    assert [names[r] for r in rows] == ["S2", "S1", "M1", "M2"]


def test_automatic_colour_limit_ignores_the_first_second():
    t = np.arange(300) * 0.01
    v = np.sin(t)[:, None] * np.ones((1, 4))
    v[t < 1.0] = 5000.0
    lim = robust_limit(v, t, from_s=1.0)
    assert 0.9 < lim <= 1.0
    assert robust_limit(np.zeros((10, 2)), t[:10], from_s=0.0) == 1.0


def test_a_failing_render_leaves_no_file(neural_ds, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    def broken_savefig(self, fname, **kwargs):
        with open(fname, "wb") as f:
            f.write(b"\x89PNG truncated")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        raster(neural_ds, tmp_path / "r.png")
    assert os.listdir(tmp_path) == []
