"""Placing stimuli in a neuron order; stimulus files."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError, UnknownNameError
from modworm.stimulus import Constant, Sampled, neuron_columns, preset, stimulus_on_grid

NAMES = ["ADAL", "PLML", "PLMR", "VB01", "VB02", "AVM"]
T = np.arange(0, 2.0, 0.01)


def test_on_grid_places_columns():
    s = Constant(("PLMR", "VB1"), [10.0, 20.0]) + Constant("PLMR", 1.0)
    grid = np.asarray(stimulus_on_grid(s, NAMES, T))
    assert grid.shape == (len(T), len(NAMES))
    np.testing.assert_array_equal(grid[:, 2], 11.0)
    np.testing.assert_array_equal(grid[:, 3], 20.0)
    assert np.all(grid[:, [0, 1, 4, 5]] == 0)


def test_on_grid_accepts_numpy_names_and_one_digit_model_names():
    s = Constant("VB02", 5.0)
    names = np.array(["ADAL", "VB1", "VB2"])
    assert neuron_columns(s, names) == (2,)
    np.testing.assert_array_equal(np.asarray(stimulus_on_grid(s, names, T))[:, 2], 5.0)


def test_on_grid_none_is_zero():
    assert np.all(np.asarray(stimulus_on_grid(None, NAMES, T)) == 0)


def test_unknown_neuron_lists_closest():
    with pytest.raises(UnknownNameError, match="PLML"):
        stimulus_on_grid(Constant("PLMX", 1.0), NAMES, T)


def test_bad_grid():
    with pytest.raises(ModwormError, match="1-D"):
        stimulus_on_grid(Constant("PLML", 1.0), NAMES, np.zeros((2, 2)))
    with pytest.raises(ModwormError, match="protocol"):
        stimulus_on_grid("gentle_posterior", NAMES, T)  # type: ignore[arg-type]


def test_sampled_round_trip(tmp_path):
    cur = np.random.default_rng(0).normal(size=(50, 2)) * 100
    s = Sampled(("PLML", "AVM"), cur, 0.01)
    p = tmp_path / "stim.npz"
    s.to_npz(p)
    back = Sampled.from_npz(p, valid_names=NAMES)
    assert back.neurons == ("PLML", "AVM")
    np.testing.assert_allclose(back.current_pA(T[:50]), cur, atol=1e-9)


def _write(path, **arrays):
    np.savez(path, **arrays)
    return path


def test_from_npz_validation(tmp_path):
    good = {"neurons": np.array(["PLML", "PLMR"]), "current": np.zeros((10, 2)), "dt": 0.01}
    cases = [
        ({"current": np.zeros((10, 3))}, r"shape \(T, 2\).*got shape \(10, 3\)"),
        ({"current": np.zeros((2, 10))}, "transposed"),
        ({"current": np.full((10, 2), np.nan)}, "non-finite"),
        ({"current": np.array([[0.0, np.inf]] * 10)}, "non-finite"),
        ({"dt": -0.01}, "positive time step"),
        ({"dt": 0.0}, "positive time step"),
        ({"dt": np.array([0.01, 0.02])}, "one number"),
        ({"neurons": np.array([1, 2])}, "1-D array of names"),
    ]
    for i, (change, match) in enumerate(cases):
        p = _write(tmp_path / f"s{i}.npz", **{**good, **change})
        with pytest.raises(ModwormError, match=match):
            Sampled.from_npz(p)
    p = _write(tmp_path / "missing.npz", neurons=good["neurons"], current=good["current"])
    with pytest.raises(ModwormError, match="lacks the array"):
        Sampled.from_npz(p)
    p = _write(tmp_path / "unknown.npz", **{**good, "neurons": np.array(["PLML", "PLMQ"])})
    with pytest.raises(UnknownNameError, match="PLMQ"):
        Sampled.from_npz(p, valid_names=NAMES)
    p = _write(tmp_path / "pickled.npz", **{**good, "neurons": np.array(["A", None], dtype=object)})
    with pytest.raises(ModwormError, match="pickle"):
        Sampled.from_npz(p)
    with pytest.raises(ModwormError, match="does not exist"):
        Sampled.from_npz(tmp_path / "nope.npz")


def test_preset_as_sampled_file(tmp_path):
    """A preset sampled on a grid and read back reproduces the preset."""
    t = np.arange(0, 14.0, 0.01)
    pre = preset("harsh_anterior")
    s = Sampled(pre.neurons, np.asarray(pre.current_pA(t)), 0.01)
    mid = t[:-1] + 0.005
    err = np.abs(np.asarray(s.current_pA(mid)) - np.asarray(pre.current_pA(mid))).max()
    assert err < 0.01 * 4000, err


def test_on_grid_under_jit_and_vmap():
    import jax
    import jax.numpy as jnp

    base = preset("gentle_posterior")
    f = jax.jit(lambda s: stimulus_on_grid(s, NAMES, T))
    np.testing.assert_allclose(f(base), stimulus_on_grid(base, NAMES, T), rtol=1e-14)
    scales = jnp.array([0.5, 1.0])

    def total(scale):
        s = type(base)(base.neurons, base.amplitude_pA * scale, base.t_off_s, base.rate_s)
        return stimulus_on_grid(s, NAMES, T).sum()

    out = jax.vmap(total)(scales)
    assert float(out[0]) == pytest.approx(float(out[1]) / 2)


def test_import_changes_no_jax_setting():
    import subprocess
    import sys

    code = (
        "import jax; before = jax.config.jax_enable_x64; "
        "import modworm.stimulus, modworm.analysis; "
        "assert jax.config.jax_enable_x64 == before, 'import changed jax_enable_x64'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
