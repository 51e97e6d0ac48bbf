"""The engine's layout (issue 16, step 1): one plan, one carry, one compiled step.

Checked on the source: no engine file over 600 lines, no function over 120 lines, the
compiled chunk calls take at most 4 arguments, no engine file imports another's private
names, and modworm-internal imports inside functions only where a comment says why
(a heavy optional dependency loaded lazily). Then the shared pieces themselves: the one
blow-up label mapping, the typed carry, and a closed loop interrupted in its start-up
chunk keeping its initial state.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import modworm.engine

ENGINE = Path(modworm.engine.__file__).parent
FILES = sorted(ENGINE.rglob("*.py"))


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"))


def _functions(tree):
    return [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_no_file_over_600_lines(path):
    assert len(path.read_text(encoding="utf-8").splitlines()) <= 600


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_no_function_over_120_lines(path):
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in _functions(_tree(path))
        if f.end_lineno - f.lineno + 1 > 120
    ]
    assert not long, long


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_no_private_names_of_other_modules(path):
    bad = [
        (node.module, a.name)
        for node in ast.walk(_tree(path))
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("modworm")
        for a in node.names
        if a.name.startswith("_") and not a.name.startswith("__")
    ]
    assert not bad, bad


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_function_local_imports_are_commented(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    bad = []
    for f in _functions(_tree(path)):
        for node in ast.walk(f):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [node.module] if isinstance(node, ast.ImportFrom) else [
                    a.name for a in node.names
                ]  # fmt: skip
                if not any((m or "").startswith("modworm") for m in names):
                    continue
                here, before = lines[node.lineno - 1], lines[node.lineno - 2]
                if "#" not in here and not before.strip().startswith("#"):
                    bad.append((f.name, node.lineno))
    assert not bad, bad


def test_chunk_calls_take_at_most_four_arguments():
    from modworm.engine._batch_parts import vmapped
    from modworm.engine.loop import loop_chunk

    for fn in (loop_chunk, vmapped):
        params = inspect.signature(inspect.unwrap(fn)).parameters
        assert len(params) <= 4, (fn, list(params))


def test_loop_state_is_typed():
    from modworm.engine.loop import LoopState

    assert LoopState._fields == ("neural", "muscle", "body", "delay")
    assert LoopState(1) == (1, None, None, None)


# ------------------------------------------------------------------------ blow-up labels
def test_one_mapping_from_failure_labels_to_places():
    from modworm.engine._plan import BODY_LABELS, failure_place

    neurons = ["ADAL", "AVAL", "PLML"]
    assert failure_place("V[1]", neurons) == "V[AVAL]"
    assert failure_place("V_E[2]", neurons) == "V_E[PLML]"
    assert failure_place("body[0]", neurons) == "the body (x1)"
    assert failure_place("body[9]", neurons) == "the body (phi[8])"
    assert failure_place("muscle_force[5]", neurons) == "muscle_force[5]"
    assert failure_place("gates[0]", neurons, ["AWAL.Ca.m"]) == "gates[AWAL.Ca.m]"
    assert failure_place("body", neurons) == "body"
    assert len(BODY_LABELS) == 52 and BODY_LABELS[27] == "dy1/dt"


def test_run_status_of_blow_up_and_interrupt():
    from modworm.engine._chunks import Interrupted
    from modworm.engine._plan import plan_run, run_status

    plan = plan_run(["A", "B"], duration_s=1.0, dt_s=0.01)
    assert run_status(plan, None, ["A", "B"])[0] == "success"
    status, where, time_s = run_status(plan, (29, "s[1]"), ["A", "B"])
    assert (status, where) == ("blew up at t = 0.3000 s in s[B]", "s[B]")
    assert time_s == pytest.approx(0.3)
    status, where, _ = run_status(plan, (50, Interrupted(KeyboardInterrupt())), ["A", "B"])
    assert status == "interrupted (Ctrl-C) at t = 0.5000 s: partial result" and where == ""


def test_plan_rows_pad_to_the_chunk_and_give_zero_extras():
    from modworm.engine._plan import plan_run

    I = np.arange(10 * 2, dtype=float).reshape(10, 2)
    plan = plan_run(["A", "B"], duration_s=0.1, dt_s=0.01, stimulus=I, chunk_s=0.04,
                    startup_s=0.02, closed_loop=True)  # fmt: skip
    assert (plan.T, plan.n_startup, plan.chunk_len) == (10, 2, 4)
    inp = plan.inputs(8, 1)  # the last step: padded to 4 rows, only 1 valid
    np.testing.assert_array_equal(np.asarray(inp.I_rows), I[[8, 9, 9, 9, 9]])
    assert int(inp.n_valid) == 1 and int(inp.k0) == 8
    assert np.asarray(inp.V_E).shape == (4, 2) and not np.asarray(inp.V_E).any()
    assert np.asarray(inp.F_rows).shape == (4, 48)
    neural = plan_run(["A", "B"], duration_s=0.1, dt_s=0.01, stimulus=I).inputs(0, 3)
    assert np.asarray(neural.V_E).shape == () and neural.F_rows is None


# ------------------------------------------------------------------------ interrupts
def test_closed_loop_interrupted_in_its_start_up_chunk_keeps_t0(monkeypatch):
    """A Ctrl-C while the first (start-up) chunk compiles or runs: the result is the
    initial state alone, marked interrupted."""
    from modworm._errors import SimulationInterrupted
    from modworm.engine import _plan, simulate_model
    from modworm.model import default_model

    def interrupted(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(_plan, "loop_chunk", interrupted)
    with pytest.raises(SimulationInterrupted) as info:
        simulate_model(default_model(feedback=False), duration_s=0.5)
    ds = info.value.partial
    assert ds.sizes["time"] == 1 and ds.attrs["status"].startswith("interrupted (Ctrl-C)")
    assert ds.muscle_force.shape == (1, 48) and ds.body_state.shape == (1, 52)
