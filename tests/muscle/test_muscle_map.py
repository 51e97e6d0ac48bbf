"""MuscleMap: construction, files, reordering, pseudo-inverse (docs/equations.md §4)."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError, UnknownNameError
from modworm.anatomy import MUSCLE_NAMES
from modworm.muscle import MuscleMap


def _tiny(neurons=("VB1", "DD01", "AVAL")):
    w = np.zeros((96, len(neurons)))
    w[MUSCLE_NAMES.index("MVL03"), 0] = 2.0
    w[MUSCLE_NAMES.index("MDR05"), 1] = -1.5
    return MuscleMap(neurons, MUSCLE_NAMES, w, "tiny")


def _save(path, **arrays):
    np.savez(path, **arrays)
    return path


def test_construct_canonical_and_immutable():
    m = _tiny()
    assert m.neurons == ("VB01", "DD01", "AVAL")
    assert m.muscles == MUSCLE_NAMES
    assert m.shape == (96, 3)
    with pytest.raises(ValueError):
        m.weights[0, 0] = 1.0
    with pytest.raises(AttributeError):
        m.neurons = ()
    assert m.index("vb1") == 0


def test_npz_roundtrip(tmp_path):
    m = _tiny()
    p = m.to_npz(tmp_path / "map.npz")
    back = MuscleMap.from_npz(p)
    assert back.neurons == m.neurons
    np.testing.assert_array_equal(back.weights, m.weights)
    assert back.provenance == "tiny"


def test_rows_are_matched_by_name(tmp_path):
    m = _tiny()
    perm = np.random.default_rng(0).permutation(96)
    names = [  # one-digit spelling for some rows: MDL1 == MDL01
        f"{MUSCLE_NAMES[i][:3]}{int(MUSCLE_NAMES[i][3:])}" if i % 3 else MUSCLE_NAMES[i]
        for i in perm
    ]
    p = _save(
        tmp_path / "perm.npz",
        neurons=np.array(m.neurons),
        muscles=np.array(names),
        map=m.weights[perm],
    )
    back = MuscleMap.from_npz(p)
    np.testing.assert_array_equal(back.weights, m.weights)
    # a file without the (non-existent) MVL24 row gets a zero row
    keep = [i for i in range(96) if MUSCLE_NAMES[i] != "MVL24"]
    p = _save(
        tmp_path / "95.npz",
        neurons=np.array(m.neurons),
        muscles=np.array([MUSCLE_NAMES[i] for i in keep]),
        map=m.weights[keep],
    )
    back = MuscleMap.from_npz(p)
    np.testing.assert_array_equal(back.weights, m.weights)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"map": np.zeros((95, 3))}, r"expected \(96, n\).*got \(95, 3\)"),
        ({"map": np.zeros((3, 96))}, r"transposed"),
        ({"neurons": np.array(["VB01", "DD01", "AVAX"])}, r"unknown neuron 'AVAX'.*AVAL"),
        ({"neurons": np.array(["VB01", "VB1", "AVAL"])}, r"\['VB01'\] appear more than once"),
        ({"map": np.full((96, 3), np.nan)}, r"must be finite; got nan at muscle 'MDL01'"),
    ],
)
def test_from_npz_errors(tmp_path, change, match):
    m = _tiny()
    arrays = {"neurons": np.array(m.neurons), "muscles": np.array(MUSCLE_NAMES), "map": m.weights}
    arrays.update(change)
    p = _save(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ModwormError, match=match) as e:
        MuscleMap.from_npz(p)
    assert "bad.npz" in str(e.value)


def test_from_npz_muscle_name_errors(tmp_path):
    m = _tiny()
    names = list(MUSCLE_NAMES)
    names[5] = "MDX03"
    p = _save(
        tmp_path / "a.npz", neurons=np.array(m.neurons), muscles=np.array(names), map=m.weights
    )
    with pytest.raises(UnknownNameError, match="MDX03"):
        MuscleMap.from_npz(p)
    names = list(MUSCLE_NAMES)
    names[5] = "MDL01"
    p = _save(
        tmp_path / "b.npz", neurons=np.array(m.neurons), muscles=np.array(names), map=m.weights
    )
    with pytest.raises(ModwormError, match=r"\['MDL01'\] name more than one row"):
        MuscleMap.from_npz(p)
    w = m.weights.copy()
    w[MUSCLE_NAMES.index("MVL24"), 2] = 1.0
    p = _save(
        tmp_path / "c.npz", neurons=np.array(m.neurons), muscles=np.array(MUSCLE_NAMES), map=w
    )
    with pytest.raises(ModwormError, match="MVL24 does not exist"):
        MuscleMap.from_npz(p)
    p = _save(tmp_path / "d.npz", neurons=np.array(m.neurons), map=m.weights)
    with pytest.raises(ModwormError, match=r"lacks the array\(s\) \['muscles'\]"):
        MuscleMap.from_npz(p)
    p = _save(
        tmp_path / "e.npz",
        neurons=np.array(m.neurons),
        muscles=np.array(MUSCLE_NAMES[:90]),
        map=m.weights[:90],
    )
    with pytest.raises(ModwormError, match="missing"):
        MuscleMap.from_npz(p)


def test_reorder_by_name():
    m = _tiny()
    r = m.reorder(["AVAL", "DD1", "VB01", "AVAR"])
    assert r.neurons == ("AVAL", "DD01", "VB01", "AVAR")
    np.testing.assert_array_equal(r.weights[:, 2], m.weights[:, 0])
    np.testing.assert_array_equal(r.weights[:, 1], m.weights[:, 1])
    assert not r.weights[:, 3].any()
    with pytest.raises(ModwormError, match=r"VB01.*contacts would be lost"):
        m.reorder(["AVAL", "DD01"])
    with pytest.raises(ModwormError, match="more than once"):
        m.reorder(["VB01", "VB1", "DD01"])


def test_reference_map_loads_and_pinv(reference_dir):
    m = MuscleMap.from_npz(reference_dir / "muscle_map.npz")
    assert m.shape == (96, 279)
    assert not m.weights[MUSCLE_NAMES.index("MVL24")].any()
    P = m.pinv()
    assert P.shape == (279, 96)
    M = m.weights
    np.testing.assert_allclose(M @ P @ M, M, atol=1e-12 * np.abs(M).max())
    proj = P @ M
    np.testing.assert_allclose(proj, proj.T, atol=1e-12)
    np.testing.assert_allclose(proj @ proj, proj, atol=1e-12)
    assert np.linalg.matrix_rank(M) == round(np.trace(proj))


def test_pinv_property_public_map():
    m = MuscleMap.public("cook2019")
    P, M = m.pinv(), m.weights
    np.testing.assert_allclose(M @ P @ M, M, atol=1e-12 * np.abs(M).max())
    with pytest.raises(ModwormError, match="rcond"):
        m.pinv(rcond=2.0)
