"""Public neuron-to-muscle maps: Cook 2019 and WormAtlas, signs and scale (docs/equations.md §4)."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.data import catalogue, cook2019_muscle_counts
from modworm.muscle import COOK2019_SCALE, WORMATLAS_SCALE, MuscleMap


def _stats_line(name, s):
    return (
        f"{name}: nnz {s.n_nonzero} (+{s.n_positive}/-{s.n_negative}), "
        f"mean + {s.mean_positive:.3f}, mean - {s.mean_negative:.3f}, "
        f"mean |row| {s.mean_abs_row_sum:.2f}, "
        f"max |row| {s.max_abs_row_sum:.1f}, neurons {s.n_neurons_connected}"
    )


@pytest.mark.parametrize("source", ["cook2019", "wormatlas"])
def test_public_map_signs_and_motor_columns(source):
    cat = catalogue()
    m = MuscleMap.public(source)
    assert m.shape == (96, 279)
    assert m.neurons == cat.names
    motor = np.array([g == "motor" for g in cat.group])
    w = m.weights
    assert not w[:, ~motor].any(), "only motor neurons may have non-zero columns"
    inh = np.asarray(cat.inhibitory)
    assert (w[:, inh] <= 0).all() and (w[:, inh] < 0).any()
    assert (w[:, ~inh] >= 0).all()
    assert not w[list(m.muscles).index("MVL24")].any()
    assert ("Cook" if source == "cook2019" else "WormAtlas") in m.provenance


def test_cook_values_are_scaled_counts():
    cat = catalogue()
    counts = cook2019_muscle_counts().counts
    motor = np.array([g == "motor" for g in cat.group])
    sign = np.where(cat.inhibitory, -1.0, 1.0)
    expected = counts * sign * motor * COOK2019_SCALE
    np.testing.assert_allclose(MuscleMap.public("cook2019").weights, expected)
    m2 = MuscleMap.public("cook2019", scale=1.0, inhibitory_scale=2.0)
    np.testing.assert_allclose(m2.weights, counts * motor * np.where(cat.inhibitory, -2.0, 1.0))
    everyone = MuscleMap.public("cook2019", scale=1.0, motor_only=False)
    np.testing.assert_allclose(everyone.weights, counts * sign)
    assert everyone.statistics().n_neurons_connected > m2.statistics().n_neurons_connected


def test_default_scales_match_reference_statistics(reference_dir):
    """The default scales make the mean |row| sum that of the reference map (within 2%)."""
    ref = MuscleMap.from_npz(reference_dir / "muscle_map.npz").statistics()
    cook = MuscleMap.public("cook2019").statistics()
    cook1 = MuscleMap.public("cook2019", scale=1.0).statistics()
    wa = MuscleMap.public("wormatlas").statistics()
    report = "\n".join(
        [
            _stats_line("reference", ref),
            _stats_line(f"cook2019 scale {COOK2019_SCALE}", cook),
            _stats_line("cook2019 scale 1", cook1),
            _stats_line(f"wormatlas scale {WORMATLAS_SCALE}", wa),
            f"scale that matches |row|: {ref.mean_abs_row_sum / cook1.mean_abs_row_sum:.4f}; "
            f"mean positive weight: {ref.mean_positive / cook1.mean_positive:.4f}",
        ]
    )
    # reference statistics quoted in the brief and in docs/muscles.md
    assert ref.mean_positive == pytest.approx(2.90, abs=0.01), report
    assert ref.mean_negative == pytest.approx(-4.86, abs=0.01), report
    assert ref.mean_abs_row_sum == pytest.approx(17.6, abs=0.05), report
    assert cook.mean_abs_row_sum == pytest.approx(ref.mean_abs_row_sum, rel=0.02), report
    assert wa.mean_abs_row_sum == pytest.approx(ref.mean_abs_row_sum, rel=0.02), report
    assert cook1.mean_abs_row_sum * COOK2019_SCALE == pytest.approx(cook.mean_abs_row_sum)


def test_wormatlas_contains_reference_pattern(reference_dir):
    """Every motor-neuron entry of the reference map is a WormAtlas connection, same sign."""
    ref = MuscleMap.from_npz(reference_dir / "muscle_map.npz").reorder(catalogue().names)
    wa = MuscleMap.public("wormatlas")
    motor = np.array([g == "motor" for g in catalogue().group])
    r = ref.weights[:, motor]
    w = wa.weights[:, motor]
    assert np.all(w[r != 0] != 0)
    assert np.all(np.sign(w[r != 0]) == np.sign(r[r != 0]))


def test_public_map_bad_arguments():
    with pytest.raises(ModwormError, match="unknown source 'cook'.*cook2019"):
        MuscleMap.public("cook")
    with pytest.raises(ModwormError, match="scale must be a finite number > 0"):
        MuscleMap.public("cook2019", scale=-1.0)
    with pytest.raises(ModwormError, match="inhibitory_scale"):
        MuscleMap.public("cook2019", inhibitory_scale=float("nan"))
    with pytest.raises(ModwormError, match="motor_only"):
        MuscleMap.public("cook2019", motor_only="yes")
