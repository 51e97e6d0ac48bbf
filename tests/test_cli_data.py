"""CLI data commands: names offered, muscle-map export, the default model's data."""

from __future__ import annotations

import numpy as np
import pytest

from modworm.cli import main
from modworm.cli.connectome import CONNECTOME_NAMES
from modworm.cli.muscle_map import MUSCLE_MAP_NAMES
from modworm.data import CONNECTOMES, DEFAULT_CONNECTOME
from modworm.muscle import DEFAULT_MUSCLE_MAP, MUSCLE_MAPS, MuscleMap, load_muscle_map


def test_cli_names_are_the_package_names():
    assert CONNECTOME_NAMES == CONNECTOMES and CONNECTOME_NAMES[0] == DEFAULT_CONNECTOME
    assert MUSCLE_MAP_NAMES == MUSCLE_MAPS and MUSCLE_MAP_NAMES[0] == DEFAULT_MUSCLE_MAP


@pytest.mark.parametrize("name", [None, "cook2019", "wormatlas"])
def test_muscle_map_export(name, tmp_path, capsys):
    out = tmp_path / "m.npz"
    argv = ["muscle-map", "export", *([name] if name else []), "--out", str(out)]
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    m = MuscleMap.from_npz(out)
    want = load_muscle_map(name or DEFAULT_MUSCLE_MAP).reorder(m.neurons)
    np.testing.assert_array_equal(m.weights, want.weights)
    assert m.provenance == want.provenance


def test_muscle_map_export_refuses_unknown_names(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["muscle-map", "export", "refrence", "--out", str(tmp_path / "m.npz")])
    assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_unknown_muscle_map_name_gets_the_closest():
    from modworm._errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="did you mean 'reference'"):
        load_muscle_map("refrence")


def test_run_help_names_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = capsys.readouterr().out
    assert "varshney2011-adjusted (default" in text and "reference (default" in text
