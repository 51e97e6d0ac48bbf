"""``compare``: the Table 1 columns (majority direction, errors) and one short run."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from modworm.surveys.compare import (
    COLUMNS,
    PAPER_TABLE1,
    TRIAL_COLUMNS,
    _direction,
    compare_variations,
    mean_ci,
    table_markdown,
    write_table,
)


def test_direction_is_the_majority():
    assert _direction(["forward", "forward", "backward"]) == "forward"
    assert _direction(["backward", "", "backward"]) == "backward"
    assert _direction(["forward", "backward"]) == "none"
    assert _direction(["", ""]) == "none"


def test_table_columns(tmp_path):
    rows = [
        {"variation": "base", "posterior_direction": "forward", "anterior_direction":
         "backward", "fwd_error": 0.1, "bwd_error": math.nan, "fwd_speed_bl_s": 0.3,
         "bwd_speed_bl_s": -0.1, "trials": 2, "fwd_coefficients": [0.5, 0.5]},
    ]  # fmt: skip
    rows[0]["trial_records"] = [
        {"variation": "base", "touch": "posterior", "trial": i, "status": "success",
         "direction": "forward", "speed_bl_s": 0.3, "error": 0.1, "coefficients": [0.5, 0.5]}
        for i in range(2)
    ]  # fmt: skip
    path = write_table(rows, tmp_path / "out", note="reference: a test vector")
    got = list(csv.DictReader(path.open()))
    assert tuple(got[0]) == COLUMNS
    assert got[0]["posterior_direction"] == "forward" and got[0]["fwd_coefficients"] == "0.5 0.5"
    trials = list(csv.DictReader((tmp_path / "out" / "trials.csv").open()))
    assert tuple(trials[0]) == TRIAL_COLUMNS and [t["trial"] for t in trials] == ["0", "1"]
    md = (tmp_path / "out" / "table.md").read_text()
    assert "reference: a test vector" in md
    assert (tmp_path / "out" / "table.png").exists()
    assert not list((tmp_path / "out").glob(".*"))  # written by rename: no temporary left


def test_mean_ci_is_students_t():
    m, h = mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and h == pytest.approx(4.302652729911275 / math.sqrt(3))
    assert mean_ci([0.5, math.nan])[0] == 0.5 and math.isnan(mean_ci([0.5])[1])
    assert all(math.isnan(x) for x in mean_ci([]))


def test_markdown_puts_the_paper_beside_the_measured():
    row = {"variation": "updated-connectome", "posterior_direction": "forward",
           "anterior_direction": "forward", "fwd_error": 0.05, "fwd_error_ci": 0.01,
           "bwd_error": 0.07, "bwd_error_ci": 0.02, "mean_error": 0.06,
           "mean_error_ci": 0.01, "trials": 10}  # fmt: skip
    line = table_markdown([row]).splitlines()[2]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:9] == ["updated-connectome", "(FWD, FWD)", "(FWD, BWD)", "6.0 ± 1.0 %",
                         "5.6 ± 0.7 %", "5.0 ± 1.0 %", "6.4 ± 1.1 %", "7.0 ± 2.0 %",
                         "4.8 ± 1.6 %"]  # fmt: skip
    # every row of the paper's Table 1 is keyed
    assert set(PAPER_TABLE1) == {"static-synapses", "optimized", "channels", "base", "lgc55",
                                 "all", "updated-connectome"}  # fmt: skip


@pytest.mark.slow
def test_short_compare_run(reference_dir):
    """Two trials of 3 s: base, lgc55 and an "optimised" connectome (α = 1 on the default
    connectome, so only its ±10 % weight noise differs from the base), errors against the
    constructed reference (a travelling sine wave of 0.65 body lengths)."""
    from modworm.analysis import travelling_wave_coefficients
    from modworm.variations import optimized_connectome

    basis = np.load(reference_dir / "eigenworms_48x7.npy")
    ref = travelling_wave_coefficients(basis, wavelength_bl=0.65)
    opt = optimized_connectome(np.ones(2866), connectome="varshney2011-adjusted")
    rows = compare_variations(
        ["lgc55", opt], trials=2, duration_s=3.0, basis=basis, reference_forward=ref,
        reference_backward=ref,
    )  # fmt: skip
    assert [r["variation"] for r in rows] == ["base", "lgc55", "optimized"]
    for r in rows:
        assert r["posterior_direction"] == "forward"
        assert r["anterior_direction"] == "backward"
        assert 0.0 <= r["fwd_error"] < 1.0 and len(r["fwd_coefficients"]) == 7
        assert len(r["trial_records"]) == 4 and math.isfinite(r["fwd_error_ci"])
        errs = [t["error"] for t in r["trial_records"] if t["touch"] == "posterior"]
        assert r["fwd_error"] == pytest.approx(np.mean(errs))
    # the base and lgc55 trials see the same stimulus noise; the optimised row adds weight
    # noise, so its trials differ from the base's
    assert rows[2]["trial_records"][0]["coefficients"] != rows[0]["trial_records"][0][
        "coefficients"
    ]
