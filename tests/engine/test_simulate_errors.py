"""``simulate_neural``: refused inputs, blow-ups, reproducibility and result files.

Every refusal is checked through its message (what was expected, what was given);
a blow-up must stop with :class:`SimulationBlowUpError` carrying the time, the place
and the partial result; result files are written atomically and read back with their
units, neuron names and configuration.
"""

from __future__ import annotations

import json
import logging

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

from modworm._errors import ModwormError, SimulationBlowUpError, UnknownNameError
from modworm.engine._grid import random_initial_state, time_grid
from modworm.engine.result import config_of, load_dataset, save_dataset
from modworm.engine.simulate import load_initial_state, simulate_neural
from modworm.stimulus import Constant, Sampled

N = 279


@pytest.fixture(scope="module")
def short_run(base_system):
    """A 0.5 s run with PLM stimulation (seed 4)."""
    return simulate_neural(
        base_system, duration_s=0.5, stimulus={"PLML": 2000.0, "PLMR": 2000.0}, seed=4
    )


# ----------------------------------------------------------------------------- time grid


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"duration_s": 0.0}, r"duration_s must be > 0 seconds; got 0\.0"),
        ({"duration_s": -1.0}, r"duration_s must be > 0 seconds; got -1\.0"),
        ({"duration_s": float("nan")}, r"duration_s must be a finite number of seconds; got nan"),
        ({"duration_s": float("inf")}, r"duration_s must be a finite number of seconds; got inf"),
        ({"duration_s": "1"}, r"duration_s must be a finite number of seconds; got '1'"),
        ({"dt_s": 0.0}, r"dt_s must be > 0 seconds; got 0\.0"),
        ({"dt_s": -0.01}, r"dt_s must be > 0 seconds; got -0\.01"),
        ({"dt_s": float("nan")}, r"dt_s must be a finite number of seconds; got nan"),
        (
            {"duration_s": 1.005},
            r"duration_s = 1\.005 s is not a whole number of grid steps dt_s = 0\.01 s "
            r"\(100\.5000 steps\); choose e\.g\. duration_s = 1",
        ),
        ({"duration_s": 0.3, "dt_s": 0.07}, r"not a whole number of grid steps"),
        ({"duration_s": 0.01}, r"shorter than two grid steps"),
    ],
)
def test_bad_duration_or_step_is_refused(base_system, kw, match):
    args = {"duration_s": 0.5, **kw}
    with pytest.raises(ModwormError, match=match):
        simulate_neural(base_system, **args)


def test_time_grid_accepts_whole_steps_despite_rounding():
    t = time_grid(0.3, 0.1)  # 0.3 / 0.1 = 2.9999999999999996
    np.testing.assert_allclose(t, [0.0, 0.1, 0.2])
    assert len(time_grid(5.0, 0.01)) == 500


def test_numpy_integer_duration_is_accepted():
    assert len(time_grid(np.int64(1), 0.01)) == 100


# ----------------------------------------------------------------------------- stimulus


def test_stimulus_array_of_wrong_shape_says_expected_and_got(base_system):
    with pytest.raises(ModwormError, match=r"shape \(T, n\) = \(50, 279\).*got \(50, 278\)"):
        simulate_neural(base_system, duration_s=0.5, stimulus=np.zeros((50, 278)))
    with pytest.raises(ModwormError, match=r"= \(50, 279\).*got \(279, 50\)"):
        simulate_neural(base_system, duration_s=0.5, stimulus=np.zeros((N, 50)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_stimulus_is_refused(base_system, bad):
    I = np.zeros((50, N))
    I[3, 7] = bad
    with pytest.raises(ModwormError, match=r"non-finite values.*first at index \(3, 7\)"):
        simulate_neural(base_system, duration_s=0.5, stimulus=I)
    with pytest.raises(ModwormError, match="finite"):
        simulate_neural(base_system, duration_s=0.5, stimulus={"AVAL": bad})
    cur = np.zeros((50, 1))
    cur[10, 0] = bad
    with pytest.raises(ModwormError, match="finite"):
        simulate_neural(base_system, duration_s=0.5, stimulus=Sampled(("AVAL",), cur, 0.01))


@pytest.mark.parametrize("how", ["dict", "protocol"])
def test_unknown_stimulus_neuron_lists_closest_names(base_system, how):
    stim = {"PLMX": 100.0} if how == "dict" else Constant(("PLMX",), 100.0)
    with pytest.raises(UnknownNameError, match=r"'PLMX'.*did you mean 'PLMR', 'PLML'"):
        simulate_neural(base_system, duration_s=0.5, stimulus=stim)


def test_unknown_stimulus_neuron_with_no_close_name_says_how_to_list_them(base_system):
    with pytest.raises(UnknownNameError) as info:
        simulate_neural(base_system, duration_s=0.5, stimulus={"FOO": 100.0})
    msg = str(info.value)
    assert "no neuron name is close to 'FOO'" in msg and "`modworm neurons`" in msg
    assert "[]" not in msg and "did you mean" not in msg


def test_stimulus_forms_agree(base_system):
    """A dict and the same current as an array on the grid give the same run."""
    t = time_grid(0.3, 0.01)
    I = np.zeros((len(t), N))
    I[:, base_system.index("AVAL")] = 300.0
    runs = [
        simulate_neural(base_system, duration_s=0.3, stimulus=stim, seed=1)
        for stim in ({"AVAL": 300.0}, I)
    ]
    for r in runs[1:]:
        np.testing.assert_array_equal(r["V"].values, runs[0]["V"].values)
    np.testing.assert_array_equal(runs[0]["stimulus"].sel(stimulated_neuron="AVAL"), 300.0)


# ----------------------------------------------------------------------------- initial state


def test_initial_state_of_wrong_shape_is_refused(base_system):
    with pytest.raises(
        ModwormError, match=r"V0 must have one value per neuron, shape \(279,\); got shape \(278,\)"
    ):
        simulate_neural(base_system, duration_s=0.5, V0=np.zeros(278), s0=np.zeros(N))
    with pytest.raises(
        ModwormError, match=r"s0 must have one value per neuron, shape \(279,\); got shape \(280,\)"
    ):
        simulate_neural(base_system, duration_s=0.5, V0=np.zeros(N), s0=np.zeros(280))
    with pytest.raises(ModwormError, match=r"V0 contains non-finite values.*index \(5,\)"):
        V0 = np.zeros(N)
        V0[5] = np.nan
        simulate_neural(base_system, duration_s=0.5, V0=V0, s0=np.zeros(N))


def test_initial_state_error_names_the_shape_given(base_system):
    with pytest.raises(ModwormError, match=r"\(279, 2\)"):
        simulate_neural(base_system, duration_s=0.5, V0=np.zeros(N), s0=np.zeros((N, 2)))


def _state_file(path, names, V0, s0, **extra):
    np.savez(path, neurons=np.array(names, dtype=str), V0=V0, s0=s0, **extra)
    return path


def test_initial_state_file_is_read_by_name(base_system, tmp_path):
    rng = np.random.default_rng(0)
    V0, s0 = rng.normal(size=N), rng.normal(size=N)
    perm = rng.permutation(N)
    names = [base_system.neurons[i] for i in perm]
    names = [nm.replace("VB01", "VB1") for nm in names]  # one-digit spelling in the file
    p = _state_file(
        tmp_path / "init.npz",
        names + ["XTRA"],
        np.append(V0[perm], 1.0),
        np.append(s0[perm], 1.0),
        note=np.array("ignored"),
    )
    V, s = load_initial_state(p, base_system.neurons)
    np.testing.assert_array_equal(V, V0)
    np.testing.assert_array_equal(s, s0)


def test_initial_state_file_errors(base_system, tmp_path):
    names = list(base_system.neurons)
    z = np.zeros(N)
    with pytest.raises(ModwormError, match="does not exist"):
        load_initial_state(tmp_path / "nope.npz", names)
    p = _state_file(tmp_path / "missing.npz", names[2:], z[2:], z[2:])
    with pytest.raises(ModwormError, match=rf"lacks 2 neuron\(s\).*{names[0]}.*{names[1]}"):
        load_initial_state(p, names)
    p = _state_file(tmp_path / "shape.npz", names, z, np.zeros(N - 1))
    with pytest.raises(ModwormError, match=r"one value per neuron, shape \(279,\).*s0 \(278,\)"):
        load_initial_state(p, names)
    p = tmp_path / "no_s0.npz"
    np.savez(p, neurons=np.array(names), V0=z)
    with pytest.raises(ModwormError, match=r"lacks the array\(s\) \['s0'\]"):
        load_initial_state(p, names)
    bad = z.copy()
    bad[3] = np.inf
    p = _state_file(tmp_path / "inf.npz", names, bad, z)
    with pytest.raises(ModwormError, match="non-finite"):
        load_initial_state(p, names)


def test_initial_state_file_with_pickles_is_refused(base_system, tmp_path):
    names = np.array(list(base_system.neurons), dtype=object)  # needs pickling
    p = tmp_path / "pickled.npz"
    np.savez(p, neurons=names, V0=np.zeros(N), s0=np.zeros(N))
    with pytest.raises(ModwormError, match=r"contains Python objects \(pickles\)"):
        load_initial_state(p, base_system.neurons)


# ----------------------------------------------------------------------------- blow-ups


def _blowup_stimulus(system, duration_s, onset_s, neuron="AVAL", amp=1e13):
    t = time_grid(duration_s, 0.01)
    I = np.zeros((len(t), system.n))
    I[:, system.index("PLML")] = 2000.0
    I[t >= onset_s - 1e-9, system.index(neuron)] = amp
    return I, int(np.argmax(t >= onset_s - 1e-9))


@pytest.mark.parametrize("onset_s", [0.1, 1.3])  # in the start-up phase / in the 2nd chunk
def test_blowup_stops_with_time_place_and_partial_result(base_system, onset_s, tmp_path):
    """An isolated neuron driven with 1e13 pA exceeds 1e12 mV at the first step of the drive."""
    system = base_system.ablate(["AVAL"])
    I, k = _blowup_stimulus(system, 2.0, onset_s)
    path = tmp_path / "partial.nc"
    with pytest.raises(SimulationBlowUpError) as info:
        simulate_neural(system, duration_s=2.0, stimulus=I, seed=0, blowup_path=path)
    e = info.value
    assert e.time_s == pytest.approx(onset_s)
    assert e.where == "V[AVAL]"
    assert f"t = {onset_s:.4f} s in V[AVAL]" in str(e)
    part = e.partial
    assert isinstance(part, xr.Dataset)
    assert part.sizes["time"] == k
    assert part["time"].values[-1] == pytest.approx(onset_s - 0.01)
    assert np.all(np.isfinite(part["V"].values)) and np.max(np.abs(part["V"].values)) < 1e12
    assert part.attrs["status"].startswith(f"blew up at t = {onset_s:.4f} s")
    # the partial run is the beginning of the run without the blow-up
    I_ok = I.copy()
    I_ok[:, system.index("AVAL")] = 0.0
    clean = simulate_neural(system, duration_s=round(onset_s + 0.1, 2), stimulus=I_ok[: k + 10])
    np.testing.assert_allclose(part["V"].values, clean["V"].values[:k], rtol=1e-12, atol=1e-12)
    # … and it was saved where asked
    assert e.saved_to == path and str(path) in str(e)
    back = load_dataset(path)
    np.testing.assert_array_equal(back["V"].values, part["V"].values)
    assert back.attrs["status"] == part.attrs["status"]


def test_blowup_without_throw_returns_the_partial_result(base_system, caplog):
    system = base_system.ablate(["AVAL"])
    I, k = _blowup_stimulus(system, 0.5, 0.3)
    with caplog.at_level(logging.WARNING, logger="modworm.engine.simulate"):
        ds = simulate_neural(system, duration_s=0.5, stimulus=I, throw=False)
    assert ds.sizes["time"] == k
    assert ds.attrs["status"] == "blew up at t = 0.3000 s in V[AVAL]"
    assert any("non-finite" in r.getMessage() for r in caplog.records)


def test_overflowing_current_and_nan_weights_blow_up(base_system):
    with pytest.raises(SimulationBlowUpError) as info:
        simulate_neural(base_system, duration_s=0.5, stimulus={"AVAL": 1e300})
    assert info.value.time_s == pytest.approx(0.01)
    assert info.value.partial.sizes["time"] == 1
    assert info.value.where.startswith(("V[", "s[", "Vth["))
    w = base_system.synapse.weights_nS
    broken = eqx.tree_at(lambda s: s.synapse.weights_nS, base_system, w.at[3, 4].set(jnp.nan))
    with pytest.raises(SimulationBlowUpError):
        simulate_neural(broken, duration_s=0.5)


def test_tiny_capacitance_does_not_blow_up(base_system):
    """The scheme is A-stable: C = 1e-12 nF (rates ~1e11 /s) stays finite at h = 5 ms."""
    stiff = eqx.tree_at(
        lambda s: s.capacitance_nF, base_system, base_system.capacitance_nF * 0 + 1e-12
    )
    ds = simulate_neural(stiff, duration_s=0.3, stimulus={"PLML": 2000.0})
    assert ds.attrs["status"] == "success"
    assert np.all(np.isfinite(ds["V"].values))
    # with C → 0 the voltage follows its instantaneous equilibrium: bounded by the inputs
    assert np.max(np.abs(ds["V"].values[5:])) < 1e5


# ----------------------------------------------------------------------------- seeds


def test_runs_are_reproducible_from_a_seed(base_system, short_run):
    again = simulate_neural(
        base_system, duration_s=0.5, stimulus={"PLML": 2000.0, "PLMR": 2000.0}, seed=4
    )
    np.testing.assert_array_equal(again["V"].values, short_run["V"].values)
    np.testing.assert_array_equal(again["s"].values, short_run["s"].values)
    V0, s0 = random_initial_state(N, 4)
    np.testing.assert_array_equal(short_run["V"].values[0], V0)
    np.testing.assert_array_equal(short_run["s"].values[0], s0)
    assert config_of(short_run)["seed"] == 4
    other_V0, other_s0 = random_initial_state(N, 5)
    assert not np.allclose(other_V0, V0) and not np.allclose(other_s0, s0)


def test_random_initial_state_distribution():
    """V(0), s(0) ~ 1e-4 · N(0, 0.94²), independent (docs/equations.md §2)."""
    V0, s0 = random_initial_state(20000, 123)
    for x in (V0, s0):
        assert abs(x.mean()) < 4 * 0.94e-4 / np.sqrt(20000)
        assert x.std() == pytest.approx(0.94e-4, rel=0.03)
    assert abs(np.corrcoef(V0, s0)[0, 1]) < 0.03
    with pytest.raises(ModwormError, match="seed must be a non-negative integer; got -1"):
        random_initial_state(3, -1)


# ----------------------------------------------------------------------------- result files


def test_result_round_trips_with_units_names_and_config(short_run, tmp_path, base_system):
    p = save_dataset(short_run, tmp_path / "run.nc")
    back = load_dataset(p)
    assert list(back["neuron"].values) == list(base_system.neurons)
    t = back["time"].values
    assert t[0] == 0.0 and len(t) == 50
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=1e-12)
    assert back["time"].attrs["units"] == "s"
    units = {k: back[k].attrs["units"] for k in ("V", "s", "Vth", "stimulus")}
    assert units == {"V": "mV", "s": "1", "Vth": "mV", "stimulus": "pA"}
    for k in ("V", "s", "Vth"):
        np.testing.assert_array_equal(back[k].values, short_run[k].values)
        assert back[k].dims == ("time", "neuron")
    assert sorted(back["stimulated_neuron"].values.tolist()) == ["PLML", "PLMR"]
    cfg = config_of(back)
    assert cfg == config_of(short_run) == json.loads(short_run.attrs["config"])
    assert cfg["dt_s"] == 0.01 and cfg["duration_s"] == 0.5 and cfg["seed"] == 4
    assert cfg["system"]["connectome"] == "connectome_varshney_adjusted"
    assert cfg["integrator"]["name"] == "CrankNicolsonStaggered"
    assert back.attrs["status"] == "success"
    assert set(back["group"].values) <= {"sensory", "inter", "motor"}


def test_save_dataset_is_atomic(short_run, tmp_path, monkeypatch):
    final = tmp_path / "run.nc"

    def failing_to_netcdf(self, path, *args, **kwargs):
        with open(path, "wb") as f:
            f.write(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", failing_to_netcdf)
    with pytest.raises(OSError, match="disk full"):
        save_dataset(short_run, final)
    assert list(tmp_path.iterdir()) == []  # neither the final file nor a temporary one

    final.write_bytes(b"previous result")
    with pytest.raises(OSError, match="disk full"):
        save_dataset(short_run, final)
    assert final.read_bytes() == b"previous result"  # an old file survives a failed write
    assert [x.name for x in tmp_path.iterdir()] == ["run.nc"]


def test_result_file_errors(short_run, tmp_path):
    with pytest.raises(ModwormError, match="output folder .* does not exist"):
        save_dataset(short_run, tmp_path / "no" / "run.nc")
    with pytest.raises(ModwormError, match="does not exist"):
        load_dataset(tmp_path / "missing.nc")
    junk = tmp_path / "junk.nc"
    junk.write_bytes(b"not a netcdf file")
    with pytest.raises(ModwormError, match="not a readable modworm NetCDF result"):
        load_dataset(junk)
