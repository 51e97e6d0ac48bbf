"""``modworm fit ga|gradient``: argument errors (fast) and toy budgets (slow)."""

import json

import numpy as np
import pytest

from modworm.cli import main


def _fails(args, capsys, match):
    assert main(args) == 2
    assert match in capsys.readouterr().err


def test_fit_help_and_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    assert "SPEC_OR_SCENARIO" in capsys.readouterr().out
    # --budget 40 covers the first generation (17 × 2 s): the budget is checked first
    _fails(["fit", "ga", "forward", "--loss", "eigenworm", "--budget", "40",
            "--store", str(tmp_path / "s")], capsys, "--basis")  # fmt: skip
    np.save(tmp_path / "b.npy", np.eye(48)[:, :7])
    b = str(tmp_path / "b.npy")
    _fails(["fit", "ga", "forward", "--loss", "eigenworm", "--budget", "40", "--basis", b,
            "--store", str(tmp_path / "s")], capsys, "--target")  # fmt: skip
    _fails(["fit", "ga", "forward", "--loss", "eigenworm", "--budget", "40", "--basis", b,
            "--target-wave", "0.65", "--target-alpha-seed", "1",
            "--store", str(tmp_path / "s")], capsys, "--target-wave")  # fmt: skip
    _fails(["fit", "ga", "forward", "--loss", "speed", "--budget", "1", "--duration", "0.5",
            "--t0", "0.5", "--store", str(tmp_path / "s")], capsys, "--t0")  # fmt: skip


@pytest.mark.slow
def test_fit_toy_budgets_and_resume(tmp_path, capsys):
    store = tmp_path / "ga"
    args = ["fit", "ga", "forward", "--loss", "speed", "--duration", "0.3", "--t0", "0.2",
            "--budget", "0.6", "--population", "2", "--store", str(store)]  # fmt: skip
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["records"] == 1 and out["worm_seconds"] == pytest.approx(0.6)
    assert np.load(store / "best_alpha.npy").shape == (2866,)
    # the same command with more budget continues from generation 0
    assert main(args[:-5] + ["0.9", "--population", "2", "--store", str(store)]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["records"] == 2
    grad = tmp_path / "grad"
    assert main(["fit", "gradient", "forward", "--loss", "speed", "--duration", "0.3",
                 "--t0", "0.2", "--budget", "0.6", "--store", str(grad)]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["records"] == 2 and len(list(grad.glob("step_*.npz"))) == 2
