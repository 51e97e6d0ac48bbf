"""``modworm variations list`` and the argument checks of ``compare`` (no runs)."""

from __future__ import annotations

import pytest

from modworm.cli import main


def test_list_names_every_variation_with_its_source(capsys):
    assert main(["variations", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in out]
    assert names == ["static-synapses", "channels", "updated-connectome", "lgc55", "all"]
    assert all("[" in line and "]" in line for line in out)
    assert "Pirri et al. 2009" in next(line for line in out if line.startswith("lgc55"))


def test_compare_rejects_bad_input_before_running(tmp_path, capsys):
    assert main(["variations", "compare", "nope", "--out", str(tmp_path)]) == 2
    assert "unknown variation" in capsys.readouterr().err
    assert main(["variations", "compare", "--trials", "0", "--out", str(tmp_path)]) == 2
    rc = main(["variations", "compare", "lgc55", "--reference-coefficients", "a.json",
               "--out", str(tmp_path)])  # fmt: skip
    assert rc == 2


def test_help_lists_the_subcommands(capsys):
    with pytest.raises(SystemExit):
        main(["variations", "--help"])
    assert "compare" in capsys.readouterr().out


def test_compare_reference_wave_needs_a_basis(tmp_path, capsys):
    rc = main(["variations", "compare", "lgc55", "--reference-wave", "0.65",
               "--out", str(tmp_path)])  # fmt: skip
    assert rc == 2 and "--basis" in capsys.readouterr().err
    rc = main(["variations", "compare", "lgc55", "--optimized", str(tmp_path / "nope"),
               "--out", str(tmp_path)])  # fmt: skip
    assert rc == 2 and "neither a fit store" in capsys.readouterr().err
