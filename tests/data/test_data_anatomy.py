"""Name conventions: two-digit numbering, cect spelling, case, unknown names, muscles."""

from __future__ import annotations

import pytest

from modworm._errors import ModwormError, UnknownNameError
from modworm.anatomy import (
    MUSCLE_NAMES,
    canonical_muscle_name,
    canonical_name,
    cect_name,
    two_digit_name,
)


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ("VB1", "VB01"),
        ("VB01", "VB01"),
        ("vb1", "VB01"),
        ("Dd6", "DD06"),
        ("AS11", "AS11"),
        ("VA12", "VA12"),
        ("va008", "VA08"),
        ("AVAL", "AVAL"),
        (" PLMR ", "PLMR"),
    ],
)
def test_two_digit_name(given, expected):
    assert two_digit_name(given) == expected


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ("VB01", "VB1"),
        ("VB1", "VB1"),
        ("vb01", "VB1"),
        ("AS11", "AS11"),
        ("DD06", "DD6"),
        ("AVAL", "AVAL"),
    ],
)
def test_cect_name(given, expected):
    assert cect_name(given) == expected


def test_round_trip_both_ways():
    for name in ["VA01", "VA12", "VB11", "VD13", "DA09", "DB07", "DD06", "AS11", "VC05"]:
        assert two_digit_name(cect_name(name)) == name


def test_canonical_name_against_valid_list_is_case_insensitive():
    valid = ["AVAL", "AVAR", "VB01"]
    assert canonical_name("aval", valid=valid) == "AVAL"
    assert canonical_name("vb1", valid=valid) == "VB01"


def test_canonical_name_default_is_the_catalogue():
    assert canonical_name("vb1") == "VB01"
    assert canonical_name("rmev") == "RMEV"


def test_unknown_name_lists_closest():
    with pytest.raises(UnknownNameError, match=r"unknown neuron 'AVAX'; did you mean .*'AVAL'"):
        canonical_name("AVAX")
    with pytest.raises(UnknownNameError) as e:
        canonical_name("AVAX", valid=["AVAL", "AVAR", "PLML"])
    assert "'AVAR'" in str(e.value)
    assert isinstance(e.value, ModwormError) and isinstance(e.value, KeyError)


def test_excluded_neurons_are_unknown():
    # pharyngeal neurons, CANL/R and VC6 are not among the model's 279 neurons
    for name in ["M1", "CANL", "VC6"]:
        with pytest.raises(UnknownNameError):
            canonical_name(name)


def test_muscle_names():
    assert len(MUSCLE_NAMES) == 96 == len(set(MUSCLE_NAMES))
    assert MUSCLE_NAMES[:5] == ("MDL01", "MDR01", "MVL01", "MVR01", "MDL02")
    assert MUSCLE_NAMES[-1] == "MVR24"
    assert MUSCLE_NAMES.index("MVL24") == 94
    assert canonical_muscle_name("mdl1") == "MDL01"
    assert canonical_muscle_name("MVR07") == "MVR07"
    with pytest.raises(UnknownNameError, match="did you mean"):
        canonical_muscle_name("MDL25")
