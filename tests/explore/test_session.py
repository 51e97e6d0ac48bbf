"""A live session (modworm.explore.session): interventions at chunk boundaries, written
as a spec that reruns the live trajectory bit for bit; bad values from the page get the
command line's messages."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.experiments import RunSpec, run, scenario
from modworm.explore.session import CURRENT_LIMIT_PA, LiveSession


@pytest.fixture(scope="module")
def session():
    return LiveSession(scenario("gentle-posterior"))


def test_saved_spec_reruns_the_live_trajectory_bit_for_bit(session, tmp_path):
    s = session
    s.reset()
    for _ in range(3):
        s.advance()  # the start-up phase (0.2 s), then two chunks
    assert s.t_s == pytest.approx(0.4)
    t_on = s.set_current(["PLML", "PLMR"], "constant", 3000.0)
    assert t_on == pytest.approx(0.41)  # the grid step after the chunk boundary
    s.advance()
    s.set_current(["AVBL"], "pulse", 500.0, duration_s=0.15)
    s.advance()
    s.ablate(["AVAL", "AVAR"])
    s.set_current(["PLML"], "step", 1500.0)  # PLML's constant current ends here
    s.advance()
    s.set_feedback(False)
    s.advance()
    s.set_scenario_stimulus(False)
    s.set_fluid("water")
    s.advance()
    s.restore(["AVAL"])
    s.set_feedback(True)
    for _ in range(2):
        s.advance()
    nc, toml = s.save(tmp_path, "live")
    spec = RunSpec.from_toml(toml)
    assert [e.time_s for e in spec.events] == pytest.approx([0.6, 0.7, 0.8, 0.9])
    assert spec.events[0].ablate == ("AVAL", "AVAR")
    assert spec.events[2].fluid == "water" and spec.events[3].feedback is True
    live = __import__("xarray").load_dataset(nc)
    again = run(spec, write=False)
    assert again.sizes["time"] == live.sizes["time"] == s.loop.k + 1
    for name in ("V", "s", "Vth", "muscle_force", "V_E", "body_state", "stimulus"):
        a, b = np.asarray(live[name]), np.asarray(again[name])
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), (name, float(np.max(np.abs(a - b))))


def test_currents_end_at_the_boundary_and_keep_other_neurons(session):
    s = session
    s.reset()
    s.advance()
    s.set_current(["PLML", "PLMR"], "constant", 1000.0)
    s.advance()
    s.set_current(["PLML"], "constant", 0.0)  # clears PLML only
    tables = s.live_spec().stimulus
    live = [p for p in tables if p.windows_s and p.PROTOCOL == "constant"]
    assert [(p.neurons, p.windows_s[0][1] < 1e8) for p in live] == [
        (("PLML",), True),
        (("PLMR",), False),
    ]


def test_bad_values_from_the_page_name_the_problem(session):
    s = session
    with pytest.raises(ModwormError, match="closest|PLML"):
        s.set_current(["PLMX"], "constant", 100.0)
    with pytest.raises(ModwormError, match="between"):
        s.set_current(["PLML"], "constant", 10 * CURRENT_LIMIT_PA)
    with pytest.raises(ModwormError, match="finite number"):
        s.set_current(["PLML"], "constant", float("nan"))
    with pytest.raises(ModwormError, match="protocol"):
        s.set_current(["PLML"], "ramp", 100.0)
    with pytest.raises(ModwormError, match="duration_s"):
        s.set_current(["PLML"], "pulse", 100.0)
    with pytest.raises(ModwormError, match="environment"):
        s.set_fluid("honey")
    with pytest.raises(ModwormError, match="was ablated"):
        s.restore(["AVBL"])
    assert s.set_current(["VB1"], "constant", 10.0) > 0  # VB1 is VB01, as on the CLI
