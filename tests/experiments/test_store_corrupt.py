"""Damaged files of a survey store (issue 15, §2): a damaged row, trace or manifest is
moved aside into ``STORE/damaged/`` with its bytes, named in a message, and a resumed
survey reruns what it held; ``modworm results summarize`` reports it and summarizes the
rest. Fake rows for each kind of damage (no simulation), then 1 s runs: the rerun rows
and traces equal the undamaged ones bit for bit (same process, spec and seed), and the
command line does the same without a traceback."""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from modworm._errors import ModwormError
from modworm.cli import main
from modworm.experiments import scenario
from modworm.surveys import ResultStore, StoreError, ablation_survey, run_survey, summarize

BASE = scenario("gentle-posterior").with_overrides({"duration_s": 1.0})
#: The command line of the same survey as :func:`_real_survey` (same fingerprint).
CLI_SURVEY = ["survey", "ablation", "gentle-posterior", "--targets", "AVA", "--duration", "1",
              "--seed", "2"]  # fmt: skip
LOGGER = "modworm.surveys.store"


@pytest.fixture(scope="module")
def survey():
    """Control and AVA ablated (two variants)."""
    return ablation_survey(BASE, targets="AVA", seed=2, name="gentle-posterior")


def _fake_row(v, **metrics) -> dict:
    row = {"variant_id": v.id, "label": v.label, "kind": v.kind, "group": v.group,
           "ablated": ",".join(v.ablated), "noise_trial": -1, "seed": 0, "status": "ok",
           "error": "", "wall_s": 0.1, "mean_speed_bl_s": 0.1, "mean_speed_um_s": 100.0,
           "direction": "forward", "distance_bl": 0.1, "net_displacement_bl": 0.1,
           "t0_s": 2.0, "t1_s": 6.0}  # fmt: skip
    row.update(metrics)
    return row


def _dataset():
    import xarray as xr

    return xr.Dataset(
        {"x": (("time", "segment"), np.arange(12.0).reshape(3, 4))},
        coords={"time": [0.0, 0.01, 0.02]},
        attrs={"status": "success"},
    )


def _fake_store(path, survey, traces_format=None, command="") -> None:
    with ResultStore.open(path, survey, command=command) as st:
        st.record_variants(survey.variants)
        for i, v in enumerate(survey.variants):
            ds = _dataset() if traces_format else None
            st.write(_fake_row(v, mean_speed_bl_s=0.1 + i), ds,
                     traces_format=traces_format or "netcdf")  # fmt: skip


def _parquet_bytes(table, tmp_path) -> bytes:
    f = tmp_path / "other.parquet"
    pq.write_table(table, f)
    return f.read_bytes()


def _damage(kind: str, good: bytes, tmp_path, row: dict | None = None) -> bytes:
    """The bytes of a file damaged in the way ``kind`` says."""
    if kind == "truncated":
        return good[: len(good) // 2]
    if kind == "empty":
        return b""
    if kind == "garbage":
        return b"\x00\xffnot what it should be\x89" * 40
    if kind == "other-table":  # valid Parquet, not a row
        return _parquet_bytes(pa.table({"x": [1.0, 2.0]}), tmp_path)
    if kind == "no-status-column":  # valid Parquet, a row without a column it needs
        t = pa.table({k: [v] for k, v in row.items() if k != "status"})
        return _parquet_bytes(t, tmp_path)
    raise AssertionError(kind)


# ------------------------------------------------------------------------------ rows
@pytest.mark.parametrize(
    "kind", ["truncated", "empty", "garbage", "other-table", "no-status-column"]
)
def test_damaged_row_is_moved_aside_and_its_variant_runs_again(tmp_path, survey, kind, caplog):
    store = tmp_path / "st"
    _fake_store(store, survey)
    control, ava = survey.variants
    path = ResultStore(store).row_path(ava.id)
    bad = _damage(kind, path.read_bytes(), tmp_path, _fake_row(ava))
    path.write_bytes(bad)

    st = ResultStore(store)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        rows = st.rows()
    assert set(rows) == {control.id}  # the rest is read
    [d] = st.damaged
    assert (d.kind, d.path, d.variant_id) == ("row", path, ava.id)
    assert d.moved_to == store / "damaged" / "runs" / f"{ava.id}.parquet"
    assert d.moved_to.read_bytes() == bad  # kept, byte for byte
    assert not path.exists()
    assert str(path) in caplog.text and str(d.moved_to) in caplog.text
    assert "'AVA'" in caplog.text and "rerun" in caplog.text
    assert list(summarize(store)["variant"]) == ["control"]

    # resuming: the variant has no row, so it is run (here: written) again
    with ResultStore.open(store, survey) as again:
        assert again.done_ids() == {control.id}
        again.write(_fake_row(ava, mean_speed_bl_s=1.1))
    assert set(ResultStore(store).rows()) == {control.id, ava.id}

    # damaged a second time: moved aside beside the first, which stays as it was
    path.write_bytes(b"")
    st = ResultStore(store, warn=False)
    assert set(st.rows()) == {control.id}
    assert st.damaged[0].moved_to.name == f"{ava.id}.parquet.1"
    assert d.moved_to.read_bytes() == bad


def test_row_under_another_variants_name_is_damaged(tmp_path, survey):
    store = tmp_path / "st"
    _fake_store(store, survey)
    control, ava = survey.variants
    st = ResultStore(store, warn=False)
    shutil.copy(st.row_path(control.id), st.row_path(ava.id))  # the control's row, as AVA's
    assert set(st.rows()) == {control.id}
    assert "variant_id" in st.damaged[0].reason


def test_summarize_cli_reports_damaged_rows_and_still_fails_on_no_rows(tmp_path, survey, capsys):
    store = tmp_path / "st"
    _fake_store(store, survey)
    control, ava = survey.variants
    st = ResultStore(store)
    st.row_path(ava.id).write_bytes(b"PAR1 cut")
    assert main(["results", "summarize", str(store)]) == 0
    out, err = capsys.readouterr()
    assert "1 damaged row file moved aside" in err and f"runs/{ava.id}.parquet" in err
    assert f"damaged/runs/{ava.id}.parquet" in err
    assert "control" in out and "AVA" not in out
    # every row damaged: the report, then the usual error (exit 2)
    st.row_path(control.id).write_bytes(b"")
    assert main(["results", "summarize", str(store)]) == 2
    err = capsys.readouterr().err
    assert "1 damaged row file moved aside" in err and f"{control.id}.parquet" in err
    assert "no finished run yet" in err and "Traceback" not in err


# ------------------------------------------------------------------------------ traces
@pytest.mark.parametrize(
    "fmt, kind",
    [("netcdf", "truncated"), ("netcdf", "empty"), ("netcdf", "garbage"), ("zarr", "garbage")],
)
def test_damaged_trace_moves_its_row_aside_on_resume(tmp_path, survey, fmt, kind, caplog):
    if fmt == "zarr":
        pytest.importorskip("zarr", reason="Zarr traces need the zarr package (test extra)")
    store = tmp_path / "st"
    _fake_store(store, survey, traces_format=fmt)
    control, ava = survey.variants
    st = ResultStore(store)
    trace, row = st.find_trace(control.id), st.row_path(control.id)
    row_bytes = row.read_bytes()
    if fmt == "zarr":  # the group's metadata
        meta = trace / ".zgroup"
        bad = _damage(kind, meta.read_bytes(), tmp_path)
        meta.write_bytes(bad)
    else:
        bad = _damage(kind, trace.read_bytes(), tmp_path)
        trace.write_bytes(bad)

    with caplog.at_level(logging.WARNING, logger=LOGGER):
        again = ResultStore.open(store, survey)
    with again:
        [d] = again.damaged
        assert (d.kind, d.path, d.variant_id) == ("trace", trace, control.id)
        assert d.moved_to == store / "damaged" / "traces" / trace.name
        kept = d.moved_to / ".zgroup" if fmt == "zarr" else d.moved_to
        assert kept.read_bytes() == bad
        assert d.row_moved_to == store / "damaged" / "runs" / row.name
        assert d.row_moved_to.read_bytes() == row_bytes  # the intact row, kept
        assert not trace.exists() and not row.exists()
        assert str(trace) in caplog.text and "rerun" in caplog.text
        assert again.done_ids() == {ava.id}  # so the control runs again
        again.write(_fake_row(control), _dataset(), traces_format=fmt)
        np.testing.assert_array_equal(again.load_trace(control.id).x.values, _dataset().x.values)
    assert set(ResultStore(store).rows()) == {control.id, ava.id}


def test_load_trace_of_a_damaged_trace_says_so_and_moves_it_aside(tmp_path, survey):
    store = tmp_path / "st"
    _fake_store(store, survey, traces_format="netcdf")
    control, ava = survey.variants
    st = ResultStore(store)
    trace = st.find_trace(ava.id)
    bad = trace.read_bytes()[:300]
    trace.write_bytes(bad)
    with pytest.raises(StoreError, match=rf"damaged trace .*{ava.id}\.nc.* rerun") as e:
        st.load_trace(ava.id)
    assert "damaged/traces" in str(e.value)
    assert (store / "damaged" / "traces" / trace.name).read_bytes() == bad
    assert set(st.rows()) == {control.id}  # its row went aside too: a resume reruns it
    assert (store / "damaged" / "runs" / f"{ava.id}.parquet").exists()


def test_zarr_trace_left_by_a_killed_run_is_replaced(tmp_path, survey):
    pytest.importorskip("zarr", reason="Zarr traces need the zarr package (test extra)")
    control = survey.variants[0]
    with ResultStore.open(tmp_path / "st", survey) as st:
        st.write(_fake_row(control), _dataset(), traces_format="zarr")
        st.row_path(control.id).unlink()  # killed after its traces, before its row
        st.write(_fake_row(control), _dataset() * 2, traces_format="zarr")
        assert st.load_trace(control.id).x.values[0, 1] == 2.0
        assert not list(st.traces_dir.glob(".*"))


# ------------------------------------------------------------------------------ manifest
def _manifest_damage(kind: str, good: bytes) -> bytes | None:
    if kind == "missing":
        return None
    if kind == "not-utf8":
        return b"\xff\xfe\x00garbage" * 10
    if kind == "not-an-object":
        return b"[1, 2, 3]\n"
    if kind == "no-fingerprint":
        doc = json.loads(good)
        del doc["fingerprint"]
        return json.dumps(doc).encode()
    return _damage(kind, good, None)


@pytest.mark.parametrize(
    "kind", ["truncated", "empty", "garbage", "not-utf8", "not-an-object", "no-fingerprint",
             "missing"],
)  # fmt: skip
def test_damaged_manifest_is_refused_when_read_and_rebuilt_on_resume(
    tmp_path, survey, kind, capsys, caplog
):
    store = tmp_path / "st"
    cmd = "modworm survey ablation gentle-posterior --targets AVA --seed 2"
    _fake_store(store, survey, command=cmd)
    mp = store / "manifest.json"
    bad = _manifest_damage(kind, mp.read_bytes())
    if bad is None:
        mp.unlink()
    else:
        mp.write_bytes(bad)

    # read alone: refused, naming the file and the fix; nothing is moved
    with pytest.raises(StoreError, match=r"manifest\.json.*Resume the survey with the command"):
        ResultStore(store).manifest  # noqa: B018
    with pytest.raises(ModwormError, match="manifest.json"):
        summarize(store)
    assert main(["results", "summarize", str(store)]) == 2
    err = capsys.readouterr().err
    assert str(mp) in err and "rebuilds it from the 2 row file(s)" in err
    assert "Traceback" not in err
    if kind == "truncated":  # the command is still legible: named
        assert cmd in err
    assert not (store / "damaged").exists()

    # resuming the same survey: rebuilt from the survey and the rows (all its variants)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        st = ResultStore.open(store, survey)
    with st:
        doc = st.manifest
        assert doc["fingerprint"] == survey.fingerprint and doc["resumed"] == 0
        assert doc["rebuilt"]["rows"] == 2
        assert str(mp) in caplog.text and "rebuilt" in caplog.text
        if bad is None:
            assert doc["rebuilt"]["damaged_manifest"] is None and not st.damaged
        else:
            assert doc["rebuilt"]["damaged_manifest"] == "damaged/manifest.json"
            assert (store / "damaged" / "manifest.json").read_bytes() == bad
            [d] = st.damaged
            assert (d.kind, d.path) == ("manifest", mp)
        st.record_variants(survey.variants)
        assert st.done_ids() == {v.id for v in survey.variants}
    assert list(summarize(store)["variant"]) == ["control", "AVA"]


def test_damaged_manifest_with_rows_of_another_survey_is_not_rebuilt(tmp_path, survey):
    store = tmp_path / "st"
    cmd = "modworm survey ablation gentle-posterior --targets AVA --seed 2"
    _fake_store(store, survey, command=cmd)
    mp = store / "manifest.json"
    bad = mp.read_bytes()[:400]
    mp.write_bytes(bad)
    other = ablation_survey(BASE, targets="AVB", seed=2)
    with pytest.raises(StoreError, match=r"1 of the 2 rows .* not variants of this survey") as e:
        ResultStore.open(store, other)
    assert str(mp) in str(e.value) and "cannot be rebuilt safely" in str(e.value)
    assert cmd in str(e.value) and "new --store folder" in str(e.value)
    assert mp.read_bytes() == bad and not (store / "damaged").exists()
    # a manifest of something else is not "damaged": refused as before
    mp.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(StoreError, match="not a modworm survey manifest"):
        ResultStore.open(store, survey)


# ------------------------------------------------------------------------------ real runs
def _same_bits(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return a == b


def _assert_rows_equal(got: dict, want: dict, rel: float = 0.0) -> None:
    """Every column equal (floats bit for bit, or to ``rel``), but the run's own facts."""
    assert got.keys() == want.keys()
    for vid, w in want.items():
        g = got[vid]
        assert g.keys() == w.keys()
        for k, v in w.items():
            if k in ("wall_s", "started_at"):
                continue
            if rel and isinstance(v, float) and math.isfinite(v):
                assert abs(g[k] - v) <= rel * abs(v), (w["label"], k, g[k], v)
            else:
                assert _same_bits(g[k], v), (w["label"], k, g[k], v)


@pytest.fixture(scope="module")
def baseline(tmp_path_factory, survey):
    """The undamaged survey with traces, run in this process."""
    store = tmp_path_factory.mktemp("baseline") / "st"
    report = run_survey(survey, store, traces=True)
    assert (report.ran, report.failed) == (2, 0)
    return store, ResultStore(store).rows()


def _copy(baseline, tmp_path):
    store, rows = baseline
    dst = tmp_path / "st"
    shutil.copytree(store, dst)
    return ResultStore(dst), rows


def test_resume_reruns_damaged_row_and_trace_bit_for_bit(baseline, survey, tmp_path):
    st, want = _copy(baseline, tmp_path)
    control, ava = survey.variants
    ava_row = st.row_path(ava.id)
    cut = ava_row.read_bytes()[:-100]
    ava_row.write_bytes(cut)  # truncated row
    trace = st.find_trace(control.id)
    ctrl_row = st.row_path(control.id).read_bytes()
    trace.write_bytes(trace.read_bytes()[:5000])  # truncated trace
    before = ResultStore(baseline[0]).load_trace(control.id)

    report = run_survey(survey, st.path, traces=True)
    assert (report.total, report.already, report.ran, report.failed) == (2, 0, 2, 0)
    _assert_rows_equal(ResultStore(st.path).rows(), want)  # bit for bit
    after = ResultStore(st.path).load_trace(control.id)
    for name in before.variables:
        np.testing.assert_array_equal(after[name].values, before[name].values)
    damaged = st.path / "damaged"
    assert (damaged / "runs" / ava_row.name).read_bytes() == cut
    assert (damaged / "traces" / trace.name).stat().st_size == 5000
    assert (damaged / "runs" / f"{control.id}.parquet").read_bytes() == ctrl_row
    assert run_survey(survey, st.path).ran == 0  # complete


def test_resume_rebuilds_a_damaged_manifest_and_reruns_an_empty_row(baseline, survey, tmp_path):
    st, want = _copy(baseline, tmp_path)
    ava = survey.variants[1]
    mp = st.path / "manifest.json"
    mp.write_bytes(mp.read_bytes()[:50])
    st.row_path(ava.id).write_bytes(b"")
    report = run_survey(survey, st.path, traces=True)
    assert (report.already, report.ran, report.failed) == (1, 1, 0)
    done = ResultStore(st.path)
    assert [v["id"] for v in done.manifest["variants"]] == [v.id for v in survey.variants]
    assert "rebuilt" in done.manifest
    _assert_rows_equal(done.rows(), want)
    assert (st.path / "damaged" / "runs" / f"{ava.id}.parquet").read_bytes() == b""


# ------------------------------------------------------------------------------ command line
def _cli(*argv, timeout=300):
    env = dict(os.environ)
    env.setdefault("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=false")
    p = subprocess.run([sys.executable, "-m", "modworm.cli", *argv], env=env,
                       capture_output=True, text=True, timeout=timeout)  # fmt: skip
    return p.returncode, p.stdout, p.stderr


@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_cli_summarize_then_resume_a_store_with_a_damaged_row_and_trace(
    baseline, survey, tmp_path
):
    st, want = _copy(baseline, tmp_path)
    control, ava = survey.variants
    row = st.row_path(ava.id)
    cut = row.read_bytes()[: row.stat().st_size // 2]
    row.write_bytes(cut)

    rc, out, err = _cli("results", "summarize", str(st.path))
    assert rc == 0, err
    assert "Traceback" not in out + err
    assert "1 damaged row file moved aside" in err and str(row) in err
    assert out.splitlines()[1].split()[0] == "control" and "AVA" not in out
    assert (st.path / "damaged" / "runs" / row.name).read_bytes() == cut

    trace = st.find_trace(control.id)
    trace.write_bytes(b"")
    rc, out, err = _cli(*CLI_SURVEY, "--store", str(st.path), "--traces", "--quiet")
    assert rc == 0, err
    assert "Traceback" not in out + err
    assert "damaged trace" in err and str(trace) in err
    assert "2 variants, 0 already in the store, 2 run now, 0 failed" in out
    assert (st.path / "damaged" / "traces" / trace.name).read_bytes() == b""
    # another process with other compiler options: the command line compiles with its
    # own XLA flags (fusion emitters off, native while loops; docs/integrator.md), which
    # regroup floating-point operations. Rounding differences of ~1e-16 per step, grown
    # by the loop over 100 steps, measured 5e-11 relative in the 1 s run's speed; 1e-9
    # leaves a factor 20 and is still far below any change a rerun could hide.
    _assert_rows_equal(ResultStore(st.path).rows(), want, rel=1e-9)
    assert ResultStore(st.path).load_trace(control.id).sizes == (
        ResultStore(baseline[0]).load_trace(control.id).sizes
    )
