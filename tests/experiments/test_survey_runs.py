"""Surveys that simulate (1 s closed-loop runs): a survey killed with SIGTERM resumes to
exactly one row per variant; the process pool and Dask backends give the serial
metrics; ``modworm results summarize`` writes its columns."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from modworm.cli import main
from modworm.experiments import scenario
from modworm.surveys import (
    LocalBackend,
    ProcessPoolBackend,
    ResultStore,
    Survey,
    Variant,
    WeightNoise,
    run_survey,
)

BASE = scenario("gentle-posterior").with_overrides({"duration_s": 1.0})
METRICS = ("mean_speed_bl_s", "distance_bl", "net_displacement_bl", "mean_speed_um_s")


@pytest.fixture(scope="module")
def jax_cache(tmp_path_factory):
    """A persistent compilation cache for the subprocesses and workers of this module
    (they compile the same closed loop: the first fills it, the others read it)."""
    return str(tmp_path_factory.mktemp("jax-cache"))


def _env():
    env = dict(os.environ)
    env.setdefault("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")
    return env


@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_sigterm_mid_survey_then_resume_gives_one_row_per_variant(tmp_path, jax_cache):
    store = tmp_path / "st"
    cmd = [sys.executable, "-m", "modworm.cli", "survey", "ablation", "gentle-posterior",
           "--random-pairs", "5", "--targets", "AVA", "--duration", "1", "--seed", "2",
           "--store", str(store), "--jax-cache", jax_cache, "--quiet"]  # fmt: skip
    p = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    runs = store / "runs"
    while time.monotonic() < deadline and p.poll() is None:
        if runs.is_dir() and len(list(runs.glob("*.parquet"))) >= 2:
            break
        time.sleep(0.05)
    assert p.poll() is None, f"the survey ended before it could be stopped: {p.communicate()}"
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 143, err.decode()  # 128 + SIGTERM
    assert b"terminated (SIGTERM)" in err
    before = {f.name: f.read_bytes() for f in runs.glob("*.parquet")}
    assert 2 <= len(before) < 7, "it must have stopped mid-way (7 variants)"
    assert not list(runs.glob(".*.part"))

    rerun = subprocess.run(cmd, env=_env(), capture_output=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr.decode()
    assert f"7 variants, {len(before)} already in the store" in rerun.stdout.decode()
    st = ResultStore(store)
    ids = [v["id"] for v in st.manifest["variants"]]
    assert len(ids) == len(set(ids)) == 7
    files = sorted(f.stem for f in runs.glob("*.parquet"))
    assert files == sorted(ids)  # exactly one row per variant
    table = st.table()
    assert table.num_rows == 7 and sorted(table.column("variant_id").to_pylist()) == sorted(ids)
    assert set(table.column("status").to_pylist()) == {"ok"}
    for name, data in before.items():  # the rows finished before the kill were kept as they were
        assert (runs / name).read_bytes() == data
    # another survey on this store is refused, naming the way out
    other = [c if c != "1" else "2" for c in cmd]  # --duration 2
    other = subprocess.run(other, env=_env(), capture_output=True, timeout=300)
    assert other.returncode == 2
    assert "holds another survey" in other.stderr.decode()
    assert "differs in the base spec" in other.stderr.decode()


def _survey() -> Survey:
    """Control, an ablation and a noise trial (three code paths), one survey."""
    base = BASE.resolve()
    variants = (
        Variant(base, "control"),
        Variant(base.with_overrides({"model.ablate.neurons": ["AVAL", "AVAR"]}), "AVA",
                kind="targeted", ablated=("AVAL", "AVAR")),  # fmt: skip
        Variant(base, "trial 0", kind="noise", noise=WeightNoise(0.1, 0, 0), group="noise"),
    )
    return Survey("ablation", "test", {"kind": "test", "base_spec": base.to_toml()}, variants)


#: The thread counts of the BLAS libraries (OpenBLAS reads its variable when it loads).
_BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory):
    # BLAS/LAPACK on one thread, as in the workers of both backends below, so that these
    # comparisons are about the backends only, bit for bit (why the thread count changes
    # the bits: test_dask_local_cluster_equals_serial). jaxlib's CPU LAPACK kernels call
    # SciPy's OpenBLAS, which loads with scipy.linalg; threadpoolctl only limits libraries
    # already loaded, so load it first.
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    store = tmp_path_factory.mktemp("serial") / "st"
    with threadpool_limits(limits=1, user_api="blas"):
        report = run_survey(_survey(), store, backend=LocalBackend())
    assert (report.ran, report.failed) == (3, 0)
    rows = ResultStore(store).rows()
    assert len(rows) == 3
    return store, rows


def _same_metrics(a: dict, b: dict, rel: float = 0.0) -> None:
    assert a.keys() == b.keys()
    for vid, ra in a.items():
        rb = b[vid]
        assert (ra["label"], ra["direction"], ra["status"]) == (rb["label"], rb["direction"], "ok")
        for m in METRICS:
            err = abs(rb[m] - ra[m]) / max(abs(ra[m]), 1e-300)
            assert err <= rel, f"{ra['label']} {m}: {rb[m]!r} vs {ra[m]!r} (relative {err:.1e})"


def test_noise_and_ablation_change_the_run(serial_rows):
    _, rows = serial_rows
    speed = {r["label"]: r["mean_speed_bl_s"] for r in rows.values()}
    assert len(set(speed.values())) == 3, speed


@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_process_pool_equals_serial(serial_rows, tmp_path, jax_cache, monkeypatch):
    _, rows = serial_rows
    for var in _BLAS_THREAD_VARS:  # the spawned workers load their BLAS on one thread
        monkeypatch.setenv(var, "1")
    report = run_survey(_survey(), tmp_path / "pool", backend=ProcessPoolBackend(2),
                        jax_cache=jax_cache)  # fmt: skip
    assert (report.ran, report.failed) == (3, 0)
    pool = ResultStore(tmp_path / "pool").rows()
    assert {r["backend"] for r in pool.values()} == {"process-pool"}
    _same_metrics(rows, pool)


@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_dask_local_cluster_equals_serial(serial_rows, tmp_path, jax_cache, monkeypatch):
    distributed = pytest.importorskip("distributed", reason="pip install 'modworm[cluster]'")
    from modworm.surveys import DaskBackend

    _, rows = serial_rows
    for var in _BLAS_THREAD_VARS:  # what the nanny sets in its workers (and leaves here)
        monkeypatch.setenv(var, "1")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        report = run_survey(_survey(), tmp_path / "dask", backend=DaskBackend(client),
                            jax_cache=jax_cache)  # fmt: skip
    assert (report.ran, report.failed) == (3, 0)
    got = ResultStore(tmp_path / "dask").rows()
    assert {r["backend"] for r in got.values()} == {"dask"}
    # Bit for bit. Serial and cluster rows used to differ (2.3e-9 relative in AVA's mean
    # speed with numpy 2.4.6 / jax 0.10.2 on 2 cores, 1.3e-11 before) through the BLAS
    # thread count alone: Dask's nanny starts its workers with OMP/MKL/OPENBLAS_NUM_THREADS
    # =1 (distributed.nanny.pre-spawn-environ), the serial run used OpenBLAS's default of
    # one thread per core, and jaxlib's CPU LAPACK kernels (the engine's inverse, solve and
    # Cholesky) call SciPy's OpenBLAS, whose blocked reductions are ordered by thread
    # count. The 1 s loop amplifies such last-bit differences far beyond a bound derived
    # from float64 rounding (relative weight perturbations of 1e-15..1e-12 move the
    # control's mean speed by 1e-12..1e-10, x100..x2500; the AVA ablation is more
    # sensitive still), so no tolerance is derived: the cause is removed instead, one BLAS
    # thread on both sides (serial_rows). Measured: then serial and cluster rows are equal
    # bit for bit (3 variants, 4 metrics). The package is to run its BLAS on one thread in
    # every process itself (issue 15 §2: OPENBLAS_NUM_THREADS=1 made 1-core and 2-core
    # runs bit-identical); the settings here make this test independent of that.
    _same_metrics(rows, got)


def test_results_summarize_cli_columns(serial_rows, tmp_path, capsys):
    store, rows = serial_rows
    out_csv, out_png = tmp_path / "s.csv", tmp_path / "s.png"
    assert main(["results", "summarize", str(store), "--csv", str(out_csv),
                 "--plot", str(out_png)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert text.splitlines()[0].split()[:2] == ["variant", "mean_speed_bl_s"]
    with open(out_csv, newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["variant"] for r in table] == ["control", "AVA", "trial 0"]
    for col in ("variant", "mean_speed_bl_s", "normalised_velocity", "direction", "distance_bl",
                "status", "variant_id"):  # fmt: skip
        assert col in table[0]
    assert float(table[0]["normalised_velocity"]) == 1.0
    ava = next(r for r in rows.values() if r["label"] == "AVA")
    ctrl = next(r for r in rows.values() if r["label"] == "control")
    assert float(table[1]["normalised_velocity"]) == pytest.approx(
        ava["mean_speed_bl_s"] / abs(ctrl["mean_speed_bl_s"])
    )
    assert out_png.stat().st_size > 1000
    assert main(["results", "summarize", str(tmp_path / "nothing")]) == 2
    assert "not a survey store" in capsys.readouterr().err


def test_line_search_rounds_run_and_resume(tmp_path):
    from modworm.surveys import line_search

    ls = line_search(BASE, "model.muscle.gain_per_mV", low=10.0, high=20.0, points=3, rounds=2)
    first = run_survey(ls, tmp_path / "ls", max_runs=2)  # stopped inside round 0
    assert (first.ran, first.total) == (2, 4)
    done = run_survey(ls, tmp_path / "ls")  # resumes round 0, then runs round 1
    assert done.already == 2 and done.failed == 0 and done.total > 4  # round 1 came
    rows = ResultStore(tmp_path / "ls").rows()
    assert len(rows) == done.total
    st = ResultStore(tmp_path / "ls")
    assert [v["group"] for v in st.manifest["variants"]].count("round 1") == done.total - 4
    gains = [r["vary:model.muscle.gain_per_mV"] for r in rows.values() if r["kind"] != "control"]
    assert {10.0, 15.0, 20.0} <= set(gains) and len(set(gains)) == len(gains)
    assert ls.best(rows) in gains
    assert run_survey(ls, tmp_path / "ls").ran == 0  # finished: nothing more to run
