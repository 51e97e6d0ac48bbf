"""scripts/bench_speed_table.py's table logic on made-up timing records (nothing is timed)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_speed_table.py"


@pytest.fixture(scope="module")
def bst():
    spec = importlib.util.spec_from_file_location("bench_speed_table", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def rec(row, tree, wall, *, rc=0, cpu=None, metric=None, sim=None):
    r = {"row": row, "tree": tree, "wall_s": wall, "cpu_s": wall if cpu is None else cpu,
         "rc": rc}  # fmt: skip
    if metric is not None:
        r["metrics"] = metric
    if sim is not None:
        r["sim_wall_s"] = sim
    return r


def test_summary_median_and_best_of_times(bst):
    records = [rec("run1", "after", w) for w in (3.0, 1.0, 2.0, 10.0)]
    records.append(rec("run1", "after", 0.1, rc=1))  # failed: not a value
    s = bst.summary(records, "run1", "after")
    assert s["median"] == pytest.approx(2.5)
    assert s["best"] == 1.0
    assert (s["n"], s["failed"]) == (4, 1)
    assert bst.summary(records, "run1", "before") is None


def test_rates_are_best_at_their_largest(bst):
    records = [rec("loop", "after", 30.0, metric={"x_real_time": x}) for x in (25.0, 31.0, 33.0)]
    s = bst.summary(records, "loop", "after")
    assert (s["median"], s["best"]) == (31.0, 33.0)
    assert bst.judge(records, "loop", "after") == ("≥ 30", True)


def test_wall_targets_and_ratio(bst):
    records = [rec("scenario-list", "before", w) for w in (2.5, 2.6, 2.4)]
    records += [rec("scenario-list", "after", w) for w in (0.2, 0.25, 0.3)]
    records += [rec("run1", "after", w) for w in (2.6, 2.7, 2.8)]
    assert bst.judge(records, "scenario-list", "after") == ("≤ 1 s", True)
    assert bst.judge(records, "run1", "after") == ("≤ 2.5 s", False)
    (run1, row) = bst.table_rows(records)  # in the order of ROWS
    assert row["ratio"] == pytest.approx(0.25 / 2.5)
    assert run1["ratio"] is None  # no before runs
    assert run1["before_cell"] == "not run"


def test_ratio_to_the_base_row_in_the_same_tree_and_cache_state(bst):
    records = [rec("base8", "after", w) for w in (5.0, 6.0, 7.0)]
    records += [rec("channels8", "after", w) for w in (11.0, 12.0, 13.0)]
    records += [rec("static8", "after", w) for w in (12.5, 13.0)]
    records += [rec("base8-cold", "after", 10.0), rec("static8-cold", "after", 19.0)]
    assert bst.judge(records, "channels8", "after") == ("≤ 2× base8", True)  # 12 / 6
    assert bst.judge(records, "static8", "after")[1] is False  # 12.75 / 6
    assert bst.judge(records, "static8-cold", "after")[1] is True  # 19 / 10, cold vs cold
    assert "2.1× base" in bst._cell(records, "static8", "after")
    assert bst.judge(records, "base8", "after") == ("—", None)


def test_cold_runs_have_no_time_target(bst):
    records = [rec("run1-cold", "after", 9.0), rec("run1", "after", 2.0)]
    assert bst.judge(records, "run1-cold", "after") == ("—", None)
    assert bst.judge(records, "run1", "after")[1] is True


def test_markdown_rows_in_order_with_met_column(bst):
    records = [
        rec("neurons", "before", 1.5), rec("neurons", "after", 0.2),
        rec("base8-cold", "before", 12.0), rec("base8-cold", "after", 11.0),
        rec("base8", "before", 6.0, sim=0.4), rec("base8", "after", 5.0, sim=0.35),
        rec("ensemble", "before", 200.0, metric={"worm_s_per_s": 9.0}),
        rec("ensemble", "after", 150.0, metric={"worm_s_per_s": 15.0}),
        rec("validate-quick", "after", 250.0),
    ]  # fmt: skip
    md = bst.markdown(records)
    lines = md.strip().splitlines()
    assert lines[0].startswith("| what |") and lines[1].startswith("|---")
    body = lines[2:]
    assert len(body) == 5
    assert "cold cache" in body[0] and "cache warm" in body[1]
    assert "simulation 0.35 s" in body[1]
    assert "`modworm neurons`" in body[2] and body[2].endswith("| ≤ 1 s | **yes** |")
    assert "15.0 worm-s/s" in body[3] and body[3].endswith("| ≥ 60 | no |")
    assert "| 1.67 |" in body[3]  # 15 / 9
    assert "4 min 10 s" in body[4] and "| not run |" in body[4]


def test_failed_rows_say_so(bst):
    records = [rec("neurons", "before", 1.0, rc=2), rec("neurons", "after", 0.2)]
    (row,) = bst.table_rows(records)
    assert row["before_cell"] == "failed" and row["ratio"] is None


def test_bench_metrics_takes_the_two_process_row(bst, tmp_path):
    rows = [
        {"case": "single run (modworm run)", "n": 1, "worm_s_per_s": 20.0},
        {"case": "ensemble ±0.1 weights", "n": 64, "worm_s_per_s": 14.0},
        {"case": "ensemble ±0.1 weights, 2 processes", "n": 64, "worm_s_per_s": 25.0},
    ]
    path = tmp_path / "bench.json"
    path.write_text(json.dumps({"rows": rows}))
    m = bst._bench_metrics(bst.row_spec("ensemble"), path)
    assert (m["worm_s_per_s"], m["one_process"]) == (25.0, 14.0)
    loop = [{"case": "modworm closed loop", "duration_s": 10.0, "x_real_time": 21.5}]
    path.write_text(json.dumps({"rows": loop}))
    assert bst._bench_metrics(bst.row_spec("loop"), path)["x_real_time"] == 21.5


def test_from_json_rebuilds_the_table(bst, tmp_path):
    records = [rec("neurons", "before", 1.5), rec("neurons", "after", 0.2)]
    src = tmp_path / "t.json"
    src.write_text(json.dumps({"meta": {}, "records": records}))
    assert bst.main(["--from-json", str(src), "--out", str(tmp_path / "table")]) == 0
    assert (tmp_path / "table.md").read_text() == bst.markdown(records)


def test_minutes_round_as_a_whole(bst):
    assert bst._fmt_s(839.98) == "14 min 00 s"
    assert bst._fmt_s(809.81) == "13 min 30 s"
    assert bst._fmt_s(96.3) == "96.3 s"
