"""The live closed loop (modworm.engine.live) and what it runs: a live run without changes
is the batch run bit for bit at any chunk length; a spec's [[events]] are a live run's
changes; windowed protocols (stimulus.Windowed, a spec's windows_s) and their checks."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.engine import simulate_model
from modworm.engine.live import LiveLoop, Segment, simulate_segments
from modworm.experiments import RunSpec, run, scenario
from modworm.experiments.build import build
from modworm.stimulus import Constant, Pulse, Windowed, stimulus_on_grid

DURATION_S = 1.45  # start-up (0.2 s), feedback from 1.18 s; chunks that do not divide it


@pytest.fixture(scope="module")
def built():
    spec = scenario("gentle-posterior").with_overrides({"duration_s": DURATION_S}).resolve()
    return spec, build(spec)


@pytest.fixture(scope="module")
def batch(built):
    spec, (model, stimulus, initial) = built
    return simulate_model(model, duration_s=DURATION_S, dt_s=spec.dt_s, stimulus=stimulus,
                          seed=spec.seeds[0], **initial)  # fmt: skip


@pytest.mark.parametrize("chunk_s", [0.03, 0.1])
def test_live_without_changes_is_the_batch_run_bit_for_bit(built, batch, chunk_s):
    spec, (model, stimulus, initial) = built
    live = LiveLoop(model, dt_s=spec.dt_s, stimulus=stimulus, seed=spec.seeds[0],
                    chunk_s=chunk_s, **initial)  # fmt: skip
    T = batch.sizes["time"]
    while live.k < T - 1:
        live.advance(min(live.chunk_len, T - 1 - live.k))
    ds = live.dataset()
    for name in ("V", "body_state", "muscle_force"):
        np.testing.assert_array_equal(ds[name].values, batch[name].values, err_msg=name)


def test_events_are_the_live_run_s_changes(built, tmp_path):
    """A spec whose events ablate AVA at 1.2 s and switch to water with no feedback at
    1.3 s: the runner's result equals LiveLoop with set_model at those steps, and
    differs from the run without events after 1.2 s only."""
    spec, _ = built
    data = spec.to_dict()
    data["events"] = [{"time_s": 1.2, "ablate": ["AVAL", "AVAR"]},
                      {"time_s": 1.3, "fluid": "water", "feedback": False}]  # fmt: skip
    with_events = RunSpec.from_dict(data).resolve()
    got = run(with_events, write=False)
    plain = run(spec, write=False)
    k = int(round(1.2 / spec.dt_s))
    np.testing.assert_array_equal(got["V"].values[: k + 1], plain["V"].values[: k + 1])
    assert not np.array_equal(got["V"].values[k + 2 :], plain["V"].values[k + 2 :])
    # the segments the runner builds are what a live loop with the same changes runs
    from modworm.experiments.build import build_segments, build_stimulus

    segs = build_segments(with_events)
    assert [s.start_step for s in segs] == [0, k, int(round(1.3 / spec.dt_s))]
    assert [s.feedback_on for s in segs] == [True, True, False]
    again = simulate_segments(
        [Segment(s.start_step, s.model, s.feedback_on) for s in segs], duration_s=DURATION_S,
        dt_s=spec.dt_s, stimulus=build_stimulus(with_events, segs[0].model.nervous_system.neurons),
        seed=spec.seeds[0], chunk_s=0.05, **build(with_events).initial,
    )  # fmt: skip
    np.testing.assert_array_equal(again["body_state"].values, got["body_state"].values)


@pytest.mark.parametrize(
    ("events", "message"),
    [
        ([{"time_s": 0.3}], "changes nothing"),
        ([{"time_s": 0.3, "restore": ["AVAL"]}], "which no earlier event ablated"),
        ([{"time_s": 0.4, "fluid": "water"}, {"time_s": 0.3, "fluid": "agar"}], "is not after"),
        ([{"time_s": 0.305, "fluid": "water"}], "grid steps"),
        ([{"ablate": ["AVAL"]}], "time_s"),
    ],
)
def test_bad_events_are_refused_with_the_fix(built, events, message):
    spec, _ = built
    data = spec.to_dict()
    data["events"] = events
    with pytest.raises(ModwormError, match=message):
        run(RunSpec.from_dict(data).resolve(), write=False)


def test_windowed_is_the_protocol_inside_its_windows_only():
    t = np.arange(0, 101) * 0.01
    base = Constant(("PLML", "AVAL"), (100.0, -50.0))
    w = Windowed(base, [[0.1, 0.3], [0.5, 1e9]])
    got = np.asarray(stimulus_on_grid(w, ["AVAL", "PLML"], t))
    on = ((t >= 0.1 - 1e-9) & (t < 0.3 - 1e-9)) | (t >= 0.5 - 1e-9)
    np.testing.assert_array_equal(got[:, 1], np.where(on, 100.0, 0.0))
    np.testing.assert_array_equal(got[:, 0], np.where(on, -50.0, 0.0))
    # the grid times 0.1 and 0.3 computed in floating point fall on the intended side
    assert got[10, 1] == 100.0 and got[30, 1] == 0.0
    # a pulse inside a window: the product of the two
    p = np.asarray(stimulus_on_grid(Windowed(Pulse("PLML", 7.0, 0.2, 0.2), [[0.0, 0.3]]),
                                    ["PLML"], t))  # fmt: skip
    np.testing.assert_array_equal(p[:, 0], np.where((t >= 0.2 - 1e-9) & (t < 0.3 - 1e-9), 7.0, 0.0))


@pytest.mark.parametrize(
    ("windows", "message"),
    [
        ([], "at least one"),
        ([[0.3, 0.1]], "start_s < end_s"),
        ([[0.0, 0.5], [0.4, 0.9]], "starts before window 0"),
        ([[0.0, float("nan")]], "finite"),
        ("soon", "pairs of numbers"),
    ],
)
def test_bad_windows_name_the_window(windows, message):
    with pytest.raises(ModwormError, match=message):
        Windowed(Constant("PLML", 1.0), windows)


def test_moving_a_window_needs_no_new_program():
    """The windows are data, not structure: a live run that ends a current (moves its
    window's end) reuses the compiled stimulus."""
    import jax

    a = Windowed(Constant("PLML", 1.0), [[0.1, 1e9]])
    b = Windowed(Constant("PLML", 1.0), [[0.1, 0.4]])
    assert jax.tree_util.tree_structure(a) == jax.tree_util.tree_structure(b)


def test_spec_windows_s_is_a_windowed_protocol(built):
    spec, _ = built
    data = spec.to_dict()
    data["stimulus"] = [{"protocol": "constant", "neurons": ["PLML"], "amplitude_pA": 5.0,
                         "windows_s": [[0.2, 0.3]]}]  # fmt: skip
    s = RunSpec.from_dict(data).resolve()
    assert s.stimulus[0].windows_s == ((0.2, 0.3),)
    model, stimulus, _ = build(s)
    assert isinstance(stimulus, Windowed)
    assert RunSpec.from_toml_text(s.to_toml()).to_dict() == s.to_dict()
    data["stimulus"][0]["windows_s"] = [[0.3, 0.2]]
    with pytest.raises(ModwormError, match="windows_s"):
        RunSpec.from_dict(data).resolve()


def test_live_loop_refuses_a_stimulus_array(built):
    spec, (model, _, _) = built
    with pytest.raises(ModwormError, match="fixed run length"):
        LiveLoop(model, dt_s=spec.dt_s, stimulus=np.zeros((10, 279)))
