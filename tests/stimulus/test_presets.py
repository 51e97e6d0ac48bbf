"""Touch presets against the reference implementation's ``stimuli.npz``."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import UnknownNameError
from modworm.stimulus import PRESETS, OffRampPulse, preset, stimulus_on_grid

TABLE = {  # docs/equations.md §3
    "gentle_posterior": {"PLML": 3000, "PLMR": 3000},
    "gentle_anterior": {"ALML": 6800, "ALMR": 6800, "AVM": 3000},
    "harsh_posterior": {"PVDL": 4000, "PVDR": 4000, "PDEL": 4000, "PDER": 4000},
    "harsh_anterior": {
        "FLPL": 1700, "FLPR": 1700, "ADEL": 1700, "ADER": 1700,
        "BDUL": 4000, "BDUR": 4000, "SDQR": 4000,
    },
}  # fmt: skip


def test_names():
    assert set(PRESETS) == set(TABLE)


@pytest.mark.parametrize("name", sorted(TABLE))
def test_neurons_and_initial_amplitudes(name):
    s = preset(name)
    assert isinstance(s, OffRampPulse)
    assert set(s.neurons) == set(TABLE[name])
    i0 = np.asarray(s.current_pA(0.0))
    for n, v in zip(s.neurons, i0, strict=True):
        assert v == pytest.approx(TABLE[name][n], rel=0.01)
    assert np.all(np.asarray(s.current_pA(8.0)) < 1e-3)  # faded out


def test_spellings_and_unknown():
    assert preset("gentle-posterior").neurons == preset("gentle_posterior").neurons
    assert preset("Harsh Anterior touch").neurons == preset("harsh_anterior").neurons
    with pytest.raises(UnknownNameError, match="gentle_posterior"):
        preset("gentle_posteror")


@pytest.mark.regression
@pytest.mark.parametrize("name", sorted(TABLE))
def test_matches_reference_file(reference_dir, name):
    z = np.load(reference_dir / "stimuli.npz", allow_pickle=False)
    neurons = [str(n) for n in z[f"{name}__neurons"]]
    ref = z[f"{name}__current"]
    t = np.arange(ref.shape[0]) * float(z["dt"])
    got = np.asarray(stimulus_on_grid(preset(name), neurons, t))
    err = np.abs(got - ref).max() / np.abs(ref).max()
    assert err <= 0.01, f"{name}: max error {100 * err:.3g}% of the peak (limit 1%)"
