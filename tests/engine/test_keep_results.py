"""Nothing a user asked for is lost: interrupts keep what was computed, ``save_every``
decimates exactly, impossible sizes are refused before anything is allocated, and a
result that cannot be written where asked is written elsewhere.

Comparisons here are between runs of this package in the same process (same programs,
same inputs): they are exact, since decimation only selects rows of the same
computation.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from modworm._errors import ModwormError, SimulationInterrupted, Terminated
from modworm.engine._chunks import Interrupted, run_in_chunks, run_with_startup
from modworm.engine._memory import check_memory, check_save_every, run_memory_bytes
from modworm.engine.result import load_dataset


# ------------------------------------------------------------------ chunk loop, interrupts
def _counting_chunk(stop_at=None, exc=KeyboardInterrupt):
    calls = {"n": 0}

    def chunk(carry, start):
        calls["n"] += 1
        if stop_at is not None and calls["n"] == stop_at:
            raise exc()
        rows = np.arange(start, start + 4, dtype=float)[:, None] + 1  # grid step numbers
        return carry + 4, {"a": rows, "lag": rows - 1}

    return chunk


def test_interrupt_keeps_completed_chunks():
    chunk = _counting_chunk(stop_at=3)
    carry, out, failure = run_in_chunks(chunk, 0, 20, 4, lambda s, n: s, dt_s=0.5)
    assert out["a"][:, 0].tolist() == [1, 2, 3, 4, 5, 6, 7, 8]  # two whole chunks
    assert failure[0] == 8 and isinstance(failure[1], Interrupted)
    assert isinstance(failure[1].exc, KeyboardInterrupt) and failure[1] == "interrupted"


def test_sigterm_is_an_interrupt_too():
    chunk = _counting_chunk(stop_at=2, exc=Terminated)
    _, out, failure = run_in_chunks(chunk, 0, 20, 4, lambda s, n: s, dt_s=0.5)
    assert isinstance(failure[1].exc, Terminated) and out["a"].shape == (4, 1)


def test_interrupt_in_progress_callback_of_startup_is_kept():
    def progress(done, total):
        if done > 0:  # progress(0, total) comes before the first chunk (compiling…)
            raise KeyboardInterrupt

    def fine(carry, start, length):
        return 0, {"a": np.arange(start + 1, start + length + 1, dtype=float)[:, None]}

    out, failure = run_with_startup(
        fine, fine, lambda: 0, lambda c, o: 0, n_steps=20, n_startup=5, chunk_len=5,
        dt_s=0.1, progress=progress, first={"a": np.zeros((1, 1))},
    )  # fmt: skip
    assert out["a"][:, 0].tolist() == [0, 1, 2, 3, 4, 5]
    assert failure[0] == 5 and isinstance(failure[1], Interrupted)


@pytest.mark.parametrize("every", [1, 3, 4, 7])
def test_save_every_selects_multiples_of_k(every):
    """Row j of a chunk is grid step first + j; ``lagged`` rows are one step earlier."""
    chunk = _counting_chunk()
    _, out, _ = run_in_chunks(
        chunk, 0, 21, 4, lambda s, n: s, dt_s=0.1, save_every=every, lagged=frozenset({"lag"})
    )
    steps = out["a"][:, 0]
    assert steps.tolist() == [s for s in range(1, 22) if s % every == 0]
    assert out["lag"][:, 0].tolist() == [s for s in range(0, 21) if s % every == 0]


@pytest.mark.parametrize("bad", [0, -2, 1.5, "3", True])
def test_save_every_refuses_non_positive_or_non_integers(bad):
    with pytest.raises(ModwormError, match="save_every must be a whole number >= 1"):
        check_save_every(bad)


# ------------------------------------------------------------------------ neural engine
def test_neural_save_every_is_the_full_run_decimated(default_system):
    from modworm.engine import simulate_neural

    kw = dict(duration_s=0.5, stimulus={"PLML": 2000.0, "PLMR": 2000.0}, seed=2)
    full = simulate_neural(default_system, **kw)
    dec = simulate_neural(default_system, save_every=7, **kw)
    np.testing.assert_array_equal(dec.time.values, full.time.values[::7])
    for v in ("V", "s", "Vth", "stimulus"):
        np.testing.assert_array_equal(dec[v].values, full[v].values[::7])


def test_neural_interrupt_saves_partial_result(default_system, tmp_path):
    from modworm.engine import simulate_neural

    seen = []

    def progress(done, total):
        seen.append(done)
        if done >= 0.5:
            raise KeyboardInterrupt

    path = tmp_path / "run.partial.nc"
    with pytest.raises(SimulationInterrupted) as info:
        simulate_neural(
            default_system, duration_s=2.0, seed=1, chunk_s=0.25, progress=progress,
            blowup_path=path,
        )  # fmt: skip
    e = info.value
    assert isinstance(e, KeyboardInterrupt) and e.signal_name == "SIGINT"
    assert e.saved_to == path and path.exists()
    ds = load_dataset(path)
    assert ds.attrs["status"].startswith("interrupted (Ctrl-C) at t = ")
    # every chunk completed before the signal is kept: up to the last progress call
    assert float(ds.time[-1]) == pytest.approx(seen[-1], abs=1e-12)
    assert e.time_s == pytest.approx(seen[-1], abs=1e-12)
    full = simulate_neural(default_system, duration_s=2.0, seed=1, chunk_s=0.25)
    n = ds.sizes["time"]
    np.testing.assert_array_equal(ds.V.values, full.V.values[:n])


# ------------------------------------------------------------------------ closed loop
def test_closed_loop_save_every_is_the_full_run_decimated():
    from modworm.engine import simulate_model
    from modworm.model import default_model

    model = default_model()
    kw = dict(duration_s=0.8, stimulus={"AVBL": 1300.0, "AVBR": 1300.0}, seed=3)
    full = simulate_model(model, **kw)
    dec = simulate_model(model, save_every=4, **kw)
    np.testing.assert_array_equal(dec.time.values, full.time.values[::4])
    for v in ("V", "s", "Vth", "muscle_force", "V_E", "body_state", "x", "y", "phi"):
        np.testing.assert_array_equal(dec[v].values, full[v].values[::4], err_msg=v)
    assert dec.attrs["status"] == "success"


# ------------------------------------------------------------------------- memory
def test_memory_estimate_counts_grids():
    T, n = 1001, 279
    inputs, outputs = run_memory_bytes(T, n, kind="neural")
    assert inputs == T * n * 8  # the stimulus grid
    assert outputs == T * 7 * n * 8  # V, s, Vth gathered + joined, and I_ext
    _, dec = run_memory_bytes(T, n, kind="neural", save_every=10)
    assert dec == 101 * 7 * n * 8  # steps 0, 10, …, 1000
    _, loop = run_memory_bytes(T, n, kind="closed-loop")
    assert loop > outputs


def test_impossible_run_refused_with_estimate_and_fixes():
    with pytest.raises(ModwormError) as info:
        check_memory(1e6, 1e-6, 279, kind="closed-loop", available=16 * 2**30)
    msg = str(info.value)
    assert "PiB" in msg and "1,000,000,000,000 grid steps" in msg
    assert "shorter run" in msg and "--duration" in msg
    # inputs alone exceed memory: decimation cannot help, so it is not offered
    assert "--save-every" not in msg


def test_save_every_offered_when_it_fits():
    with pytest.raises(ModwormError, match=r"--save-every \d+") as info:
        check_memory(2e4, 0.01, 279, kind="neural", available=8 * 2**30)
    k = int(re.search(r"--save-every (\d+)", str(info.value)).group(1))
    avail = int(0.9 * 8 * 2**30)
    inputs, outputs = run_memory_bytes(2_000_000, 279, kind="neural", save_every=k)
    assert inputs + outputs <= avail  # the advice works
    check_memory(2e4, 0.01, 279, kind="neural", save_every=k, available=8 * 2**30)


def test_engine_refuses_before_allocating(default_system, monkeypatch):
    from modworm.engine import _memory, simulate_neural

    monkeypatch.setattr(_memory, "available_memory_bytes", lambda: 10 * 2**20)
    with pytest.raises(ModwormError, match="needs about .* of memory"):
        simulate_neural(default_system, duration_s=100.0)


# ------------------------------------------------------------------------ fallback write
def test_result_written_elsewhere_when_target_fails(tmp_path, monkeypatch):
    import xarray as xr

    from modworm.engine import result

    ds = xr.Dataset({"a": ("time", np.arange(3.0))}, coords={"time": np.arange(3.0)})
    real = result.save_dataset
    target = tmp_path / "gone" / "r.nc"

    def flaky(d, path):
        if str(path).startswith(str(tmp_path / "gone")):
            raise PermissionError(13, "Permission denied")
        return real(d, path)

    monkeypatch.setattr(result, "save_dataset", flaky)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    where, why = result.save_with_fallback(ds, target)
    assert where == work / "r.nc" and "Permission denied" in why
    np.testing.assert_array_equal(load_dataset(where).a.values, ds.a.values)
