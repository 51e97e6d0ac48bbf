"""Messages that misled (issue 15, §3): each refusal exits 2 with no traceback, says
what is wrong and how to fix it, and leaves nothing behind; following the advice works."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
import xarray as xr

from modworm.cli import main

BIG_SEED = "99999999999999999999"  # > 2**63: beyond TOML's 64-bit integers


def _refused(argv, capsys, *words):
    """Run the command line in this process: rc 2, no traceback, the message's words."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, f"{w!r} not in {err!r}"
    return err


# --------------------------------------------------------------------------- files
def test_a_text_file_given_as_connectome_is_named_not_a_numpy_file(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("hello, this is not an archive\n")
    err = _refused(
        ["simulate", "neural", "--connectome", bad, "--duration", "0.1", "--quiet",
         "--out", tmp_path / "x.nc"], capsys,
        "is not a NumPy .npz file", "a text file starting with 'hello", "(set by --connectome)",
    )  # fmt: skip
    assert "pickle" not in err
    assert not (tmp_path / "x.nc").exists()


# --------------------------------------------------------------------------- fit budget
@pytest.mark.parametrize(
    ("method", "words"),
    [
        ("ga", ["does not cover the first generation", "17 members", "34 worm-s",
                "--budget 34 or more"]),
        ("gradient", ["does not cover one step", "2 worm-s", "--budget 2 or more"]),
    ],
)  # fmt: skip
def test_fit_budget_below_the_first_generation_gives_the_minimum_and_no_store(
    method, words, tmp_path, capsys
):
    store = tmp_path / "store"
    _refused(["fit", method, "riv-turns", "--loss", "speed", "--budget", "1",
              "--store", store], capsys, *words)  # fmt: skip
    assert not store.exists()  # no folder, no meta.json


# --------------------------------------------------------------------------- dt
def _listed_steps(err: str) -> list[float]:
    m = re.search(r"e\.g\. ([0-9., or]+) s \(the default", err)
    assert m, err
    return [float(x) for x in re.split(r", | or ", m.group(1))]


def test_a_grid_step_the_body_cannot_take_names_the_steps_that_work(tmp_path, capsys):
    err = _refused(
        ["run", "--dt", "0.5", "--duration", "0.8", "--quiet", "--out", tmp_path / "x.nc"],
        capsys, "dt_s = 0.5 s is too long a grid step", "at most 0.01 s", "16 substeps",
        "(set by --dt)",
    )  # fmt: skip
    assert "Use delay_s = 0.5 or 1 s" not in err  # the old advice, which blew up
    steps = _listed_steps(err)
    assert steps[0] == 0.01 and len(steps) == 5
    from modworm.engine._grid import time_grid
    from modworm.feedback import ProprioceptiveFeedback

    for dt in steps:  # each divides the delay (0.6 s) and the run, and the body takes it
        assert dt <= 0.01
        ProprioceptiveFeedback().validate(0.8, dt)
        time_grid(0.8, dt)


def test_a_delay_that_is_not_whole_steps_lists_accepted_steps(tmp_path, capsys):
    err = _refused(
        ["run", "--dt", "0.007", "--duration", "1.4", "--quiet", "--out", tmp_path / "x.nc"],
        capsys, "delay_s = 0.6 s is not a whole number of grid steps", "at most 0.01 s",
        "dt_s = 0.2 s / k for a whole k >= 20", "use delay_s = 0.595 or 0.602 s",
    )  # fmt: skip
    assert _listed_steps(err) == [0.01, 0.008, 0.005, 0.004, 0.0025]


def test_following_the_grid_step_advice_runs(tmp_path, capsys):
    err = _refused(["run", "--dt", "0.5", "--duration", "0.8", "--quiet",
                    "--out", tmp_path / "x.nc"], capsys)  # fmt: skip
    dt = _listed_steps(err)[1]  # the largest step other than the default
    out = tmp_path / "ok.nc"
    rc = main(["run", "--dt", str(dt), "--duration", "0.8", "--quiet", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    from modworm.engine import load_dataset

    ds = load_dataset(out)
    assert ds.attrs["status"] == "success" and np.isfinite(ds["x"].values).all()


def test_accepted_grid_steps():
    from modworm.feedback import ProprioceptiveFeedback
    from modworm.feedback._proprioception import accepted_grid_steps

    assert accepted_grid_steps([0.6], 0.01) == (0.6, 60, [0.01, 0.008, 0.0075, 0.006, 0.005])
    assert accepted_grid_steps([0.6, 14.0], 0.01)[:2] == (0.2, 20)
    assert accepted_grid_steps([], 0.01)[2][0] == 0.01  # no delay: any step up to the max
    with pytest.raises(ValueError, match=r"0\.6 or 0\.61"):
        ProprioceptiveFeedback(delay_s=0.605).steps(0.01)  # the nearest delays still given


# --------------------------------------------------------------------------- analyze
def test_analyze_a_neural_result_says_it_has_no_body_and_what_makes_one(tmp_path, capsys):
    from modworm.engine import save_dataset

    t = np.arange(50) * 0.01
    ds = xr.Dataset(
        {"V": (("time", "neuron"), np.zeros((50, 3))), "stimulus": (("time", "neuron"),
                                                                     np.zeros((50, 3)))},
        coords={"time": ("time", t, {"units": "s"}), "neuron": ["A", "B", "C"]},
        attrs={"kind": "neural"},
    )  # fmt: skip
    f = save_dataset(ds, tmp_path / "n.nc")
    for kind, missing in (("turns", "x, y"), ("eigenworms", "phi"), ("forces", "muscle_force")):
        err = _refused(
            ["analyze", kind, f], capsys, f"analyze {kind}: this result has no body",
            "a neural run", f"no {missing}", "modworm run", "modworm scenario run",
        )  # fmt: skip
        assert "Pass arrays" not in err


# --------------------------------------------------------------------------- variations
def test_variations_compare_names_a_misspelt_variation_before_the_missing_out(capsys):
    err = _refused(
        ["variations", "compare", "static-synapse"],
        capsys,
        "unknown variation 'static-synapse'",
        "did you mean 'static-synapses'",
    )
    assert "--out" not in err
    _refused(["variations", "compare", "static-synapses"], capsys, "needs --out DIR")


# --------------------------------------------------------------------------- scheduler
@pytest.mark.parametrize(
    "argv",
    [
        ["survey", "ablation", "riv-turns", "--targets", "AVA", "--duration", "1", "--quiet"],
        ["fit", "ga", "riv-turns", "--loss", "speed", "--budget", "40"],
    ],
)
@pytest.mark.parametrize("address", ["notaurl", "tcp://head", "http://head:8786"])
def test_a_bad_scheduler_address_gives_the_form(argv, address, tmp_path, capsys):
    store = tmp_path / "store"
    err = _refused([*argv, "--store", store, "--scheduler", address], capsys,
                   f"--scheduler {address!r}", "tcp://HOST:PORT", "8786")  # fmt: skip
    assert "missing port number" not in err
    assert not store.exists()


def test_scheduler_addresses_that_dask_takes_pass():
    from modworm.surveys.backends import check_scheduler_address

    for a in ("tcp://127.0.0.1:8786", "head:8786", "tls://h.example.org:8786",
              "tcp://[::1]:8786", "inproc://10.0.0.1/123/1"):  # fmt: skip
        check_scheduler_address(a)


# --------------------------------------------------------------------------- seeds
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["run", "--duration", "1", "--quiet", "--out", "{tmp}/x.nc"], ["(set by --seed)"]),
        (["simulate", "neural", "--duration", "0.1", "--quiet", "--out", "{tmp}/x.nc"], []),
        (["ensemble", "riv-turns", "--n", "2", "--duration", "1", "--quiet",
          "--out", "{tmp}/x.nc"], []),
        (["survey", "noise", "riv-turns", "--n", "1", "--duration", "1", "--quiet",
          "--store", "{tmp}/s"], []),
        (["fit", "ga", "riv-turns", "--loss", "speed", "--budget", "40",
          "--store", "{tmp}/s"], ["fit: --seed"]),
    ],
)  # fmt: skip
@pytest.mark.parametrize("seed", [BIG_SEED, "-1"])
def test_seeds_outside_64_bits_are_refused(argv, words, seed, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    _refused([*argv, "--seed", seed], capsys, "2**63", *words)
    assert list(tmp_path.iterdir()) == []  # no result, no store


def test_fit_target_alpha_seed_is_checked_too(tmp_path, capsys):
    _refused(["fit", "ga", "riv-turns", "--loss", "speed", "--budget", "40",
              "--target-alpha-seed", BIG_SEED, "--store", tmp_path / "s"], capsys,
             "--target-alpha-seed", "2**63")  # fmt: skip


def test_a_spec_file_seed_outside_64_bits_is_refused(tmp_path, capsys):
    spec = tmp_path / "big.toml"
    spec.write_text(f"duration_s = 1.0\nseeds = [{BIG_SEED}]\n")
    _refused(["run", spec, "--quiet", "--out", tmp_path / "x.nc"], capsys,
             "`seeds[0]`", ">= 0 and < 2**63")  # fmt: skip
    from modworm.experiments import RunSpec

    assert RunSpec.from_dict({"seeds": [2**63 - 1]}).seeds == (2**63 - 1,)
    with pytest.raises(ValueError, match=r"2\*\*63"):
        RunSpec.from_dict({"seeds": [2**63]})


# --------------------------------------------------------------------------- workers
@pytest.mark.parametrize("workers", ["0", "-2"])
def test_workers_below_one_are_refused(workers, tmp_path, capsys):
    _refused(["survey", "noise", "riv-turns", "--n", "1", "--duration", "1", "--quiet",
              "--store", tmp_path / "s", "--workers", workers], capsys,
             "--workers must be a whole number >= 1", f"got {workers}")  # fmt: skip
    assert not (tmp_path / "s").exists()


# --------------------------------------------------------------------------- progress
def test_progress_says_compiling_then_an_eta_from_the_simulation_speed(monkeypatch):
    import modworm._progress as pm

    clock = [100.0]
    monkeypatch.setattr(pm.time, "perf_counter", lambda: clock[0])
    buf = io.StringIO()
    p = pm.TextProgress("neural", stream=buf)
    assert buf.getvalue() == ""  # nothing before the run's inputs are checked
    p(0.0, 14.0)  # the engine's call just before compiling
    assert buf.getvalue() == "\rneural  compiling…"
    clock[0] += 30.0  # compiling and the first chunk: 30 s for 1 s of 14
    p(1.0, 14.0)
    first = buf.getvalue().rsplit("\r", 1)[1]
    assert "1.0/14.0 s" in first and "elapsed 30.0 s" in first and "eta …" in first
    clock[0] += 2.0  # then 1 s of simulated time per 2 s
    p(2.0, 14.0)
    assert "eta 24 s" in buf.getvalue().rsplit("\r", 1)[1]  # 12 s left × 2, not × 30
    clock[0] += 24.0
    p(14.0, 14.0)
    assert buf.getvalue().endswith("\n") and "done" in buf.getvalue().rsplit("\r", 1)[1]
    # counts (frames, runs) are not compiled: no notice, the first update is the start
    buf = io.StringIO()
    pm.TextProgress("frames", stream=buf, unit="frames")(0, 10)
    assert "compiling" not in buf.getvalue()


def test_end_line_finishes_an_open_progress_line_once(monkeypatch):
    import modworm._progress as pm

    buf = io.StringIO()
    p = pm.TextProgress("neural", stream=buf)
    p(1.0, 14.0)
    pm.end_line()
    assert buf.getvalue().endswith("\n")
    n = len(buf.getvalue())
    pm.end_line()
    p.end_line()
    assert len(buf.getvalue()) == n  # nothing more: the line is closed
    quiet = io.StringIO()
    pm.TextProgress("neural", stream=quiet, enabled=False)(1.0, 14.0)
    pm.end_line()
    assert quiet.getvalue() == ""


def test_an_error_after_progress_starts_on_its_own_line(monkeypatch, capsys):
    import sys

    import modworm.cli.neurons as neurons_command
    from modworm._errors import ModwormError
    from modworm._progress import TextProgress

    def failing(args):
        p = TextProgress("neural", stream=sys.stderr)
        p(1.0, 14.0)
        raise ModwormError("something went wrong")

    monkeypatch.setattr(neurons_command, "run", failing)
    assert main(["neurons"]) == 2
    err = capsys.readouterr().err
    assert "eta …\nmodworm: error: something went wrong" in err.replace(" \n", "\n")
