"""``modworm survey grid NAME`` without ``--vary`` runs the spec's ``[[meta.sweep]]``
values: the same survey (same variant ids, same store) as the explicit ``--vary``."""

from __future__ import annotations

import pytest

from modworm._errors import ModwormError
from modworm.cli import main
from modworm.experiments import RunSpec, scenario
from modworm.surveys import ResultStore, grid_survey


def test_grid_survey_reads_meta_sweep_of_feedback_delay():
    base = scenario("feedback-delay")
    survey = grid_survey(base)
    values = list(base.meta.sweep[0].values)
    assert len(values) >= 2
    assert [v.label for v in survey.variants[1:]] == [f"delay_s={x:g}" for x in values]
    assert [v.spec.model.feedback.delay_s for v in survey.variants[1:]] == values
    explicit = grid_survey(base, [("model.feedback.delay_s", values)])
    assert [v.id for v in survey.variants] == [v.id for v in explicit.variants]
    assert survey.definition == explicit.definition


def test_grid_survey_without_vary_or_sweep_is_refused():
    with pytest.raises(ModwormError, match=r"meta\.sweep"):
        grid_survey(scenario("gentle-posterior"))


def test_cli_grid_without_vary_runs_the_sweep(tmp_path, capsys):
    data = scenario("gentle-posterior").to_dict()
    data["meta"]["sweep"] = [{"key": "model.feedback.gain", "values": [0.5, 1.5]}]
    spec_file = tmp_path / "swept.toml"
    spec_file.write_text(RunSpec.from_dict(data).to_toml())
    store = tmp_path / "st"
    feedback = ["--set", "model.feedback.delay_s=0.2", "--set", "model.feedback.start_s=0.1"]
    args = ["survey", "grid", str(spec_file), "--duration", "0.5", "--store", str(store), *feedback]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "meta.sweep: model.feedback.gain = 0.5, 1.5" in captured.err
    assert "3 variants, 0 already in the store, 3 run now, 0 failed" in captured.out
    rows = ResultStore(store).rows().values()
    assert sorted(r["label"] for r in rows) == ["control", "gain=0.5", "gain=1.5"]
    assert all(r["status"] == "ok" for r in rows)
    speeds = {r["label"]: r["mean_speed_bl_s"] for r in rows}
    assert speeds["gain=0.5"] != speeds["gain=1.5"]  # the feedback (from 0.1 s) differs
    # the explicit --vary with the same values is the same survey: nothing runs again
    assert main([*args, "--vary", "model.feedback.gain=0.5,1.5", "--quiet"]) == 0
    assert "3 variants, 3 already in the store, 0 run now" in capsys.readouterr().out
