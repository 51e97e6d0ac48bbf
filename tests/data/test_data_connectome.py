"""Connectomes: published counts, reference parity, ablation, files and their validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from modworm._errors import ModwormError, UnknownNameError
from modworm.anatomy import MUSCLE_NAMES
from modworm.data import Connectome, catalogue, cook2019_muscle_counts, load_connectome


@pytest.fixture(scope="module")
def varshney():
    return load_connectome("varshney2011")


@pytest.fixture(scope="module")
def cook():
    return load_connectome("cook2019")


def _off(n):
    return ~np.eye(n, dtype=bool)


def test_varshney_counts(varshney):
    c = varshney
    assert c.n == 279 and c.neurons == catalogue().names
    assert c.syn.sum() == 6394
    assert np.count_nonzero(c.syn) == 2194
    assert np.array_equal(c.gap, c.gap.T)
    assert c.gap[_off(279)].sum() == 1774
    self_gaps = [c.neurons[i] for i in np.flatnonzero(np.diag(c.gap))]
    assert sorted(self_gaps) == ["RIBL", "RIBR", "VA08"]
    assert int(c.inhibitory.sum()) == 26
    assert "Varshney" in c.provenance and "VarshneyDataReader.json" in c.provenance


def test_varshney_equals_reference_raw_off_diagonal(varshney, reference_dir):
    z = np.load(reference_dir / "connectome_varshney_raw.npz")
    c = varshney.reorder([str(n) for n in z["neurons"]])
    off = _off(279)
    np.testing.assert_array_equal(c.gap[off], z["gap"][off].astype(float))
    np.testing.assert_array_equal(c.syn[off], z["syn"][off].astype(float))


def test_cook2019(cook):
    c = cook
    assert c.n == 279 and c.neurons == catalogue().names
    assert np.array_equal(c.gap, c.gap.T)
    assert c.syn.sum() == 20232 and np.count_nonzero(c.syn) == 3557
    assert c.gap.sum() == 9369
    assert (c.syn >= 0).all() and (c.gap >= 0).all()
    assert c.syn[c.index("AVAL"), c.index("VA08")] > 0
    assert "corrected July 2020" in c.provenance


def test_cook2019_muscle_counts():
    neurons, muscles, counts = cook2019_muscle_counts()
    assert neurons == catalogue().names
    assert muscles == MUSCLE_NAMES
    assert counts.shape == (96, 279)
    assert (counts[MUSCLE_NAMES.index("MVL24")] == 0).all()
    assert (counts >= 0).all() and counts.sum() > 0
    cat = catalogue()
    motor = np.array([g == "motor" for g in cat.group])
    assert counts[:, motor].sum() > 0.5 * counts.sum()  # SAB, SIA, SIB, URA, IL1 also make NMJs
    assert counts[:, cat.index("VB05")].sum() > 0
    with pytest.raises(ValueError):
        counts[0, 0] = 1.0


def test_summary_text(varshney):
    s = varshney.summary()
    assert "279 neurons" in s and "6394" in s and "2194" in s and "890" in s


def test_index_and_names(varshney):
    assert varshney.index("VB1") == varshney.index("vb01") == varshney.neurons.index("VB01")
    with pytest.raises(UnknownNameError, match="AVAL"):
        varshney.index("AVAX")


def test_immutable(varshney):
    with pytest.raises(ValueError):
        varshney.gap[0, 1] = 5.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        varshney.name = "x"  # type: ignore[misc]


def test_ablate_zeroes_exactly_rows_and_columns(varshney):
    c = varshney
    a = c.ablate(["AVAL"])
    i = c.index("AVAL")
    assert (a.gap[i] == 0).all() and (a.gap[:, i] == 0).all()
    assert (a.syn[i] == 0).all() and (a.syn[:, i] == 0).all()
    keep = np.ones(279, dtype=bool)
    keep[i] = False
    np.testing.assert_array_equal(a.gap[np.ix_(keep, keep)], c.gap[np.ix_(keep, keep)])
    np.testing.assert_array_equal(a.syn[np.ix_(keep, keep)], c.syn[np.ix_(keep, keep)])
    assert c.syn[i].sum() > 0  # the original is untouched
    assert a.neurons == c.neurons and "AVAL" in a.provenance


def test_ablate_connections(varshney):
    c = varshney
    pre, post = c.index("AVAL"), c.index("VA08")
    a = c.ablate_connections([("AVAL", "VA08")], kind="syn")
    assert a.syn[pre, post] == 0 and (a.syn != c.syn).sum() == 1
    np.testing.assert_array_equal(a.gap, c.gap)
    gi, gj = np.argwhere(np.triu(c.gap, 1))[0]
    b = c.ablate_connections([(c.neurons[gi], c.neurons[gj])], kind="gap")
    assert b.gap[gi, gj] == b.gap[gj, gi] == 0 and (b.gap != c.gap).sum() == 2
    np.testing.assert_array_equal(b.syn, c.syn)
    with pytest.raises(ModwormError, match="kind must be one of"):
        c.ablate_connections([("AVAL", "VA08")], kind="chemical")  # type: ignore[arg-type]


def test_reorder(varshney):
    names = list(reversed(varshney.neurons))
    r = varshney.reorder(names)
    assert r.neurons == tuple(names)
    i, j = r.index("AVAL"), r.index("VA08")
    assert r.syn[i, j] == varshney.syn[varshney.index("AVAL"), varshney.index("VA08")]
    np.testing.assert_array_equal(r.reorder(varshney.neurons).syn, varshney.syn)
    with pytest.raises(ModwormError, match="missing"):
        varshney.reorder(names[:-1])
    with pytest.raises(ModwormError, match="repeat"):
        varshney.reorder(names[:-1] + names[:1])
    with pytest.raises(UnknownNameError):
        varshney.reorder(names[:-1] + ["AVAX"])


def test_round_trip_npz(varshney, tmp_path):
    path = varshney.ablate(["PLML"]).to_npz(tmp_path / "c.npz")
    back = Connectome.from_npz(path)
    assert back.neurons == varshney.neurons and back.name == "varshney2011"
    np.testing.assert_array_equal(back.gap, varshney.ablate(["PLML"]).gap)
    np.testing.assert_array_equal(back.syn, varshney.ablate(["PLML"]).syn)
    np.testing.assert_array_equal(back.inhibitory, varshney.inhibitory)
    with np.load(path, allow_pickle=False) as z:
        assert {"neurons", "gap", "syn", "inhibitory"} <= set(z.files)


@pytest.mark.parametrize(
    "fname", ["connectome_varshney_adjusted.npz", "connectome_cook_adjusted.npz"]
)
def test_reads_reference_adjusted_files(reference_dir, fname):
    c = Connectome.from_npz(reference_dir / fname)
    z = np.load(reference_dir / fname)
    assert c.neurons == tuple(str(n) for n in z["neurons"])
    np.testing.assert_array_equal(c.syn, z["syn"])
    np.testing.assert_array_equal(c.inhibitory, z["inhibitory"])
    loaded = load_connectome(reference_dir / fname)  # via the loader: catalogue order
    assert loaded.neurons == catalogue().names
    assert loaded.syn.sum() == z["syn"].sum()


# --- from_npz validation ------------------------------------------------------------------


@pytest.fixture
def arrays(varshney):
    return {
        "neurons": np.array(varshney.neurons, dtype=str),
        "gap": np.array(varshney.gap),
        "syn": np.array(varshney.syn),
    }


def _write(tmp_path, **arrays):
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    return p


def test_missing_inhibitory_defaults_to_gabaergic(tmp_path, arrays):
    c = Connectome.from_npz(_write(tmp_path, **arrays))
    np.testing.assert_array_equal(c.inhibitory, catalogue().inhibitory)


def test_cect_style_names_accepted(tmp_path, arrays):
    arrays["neurons"] = np.array([n.replace("VB0", "VB") for n in arrays["neurons"]])
    c = Connectome.from_npz(_write(tmp_path, **arrays))
    assert "VB01" in c.neurons


def test_error_missing_array(tmp_path, arrays):
    del arrays["syn"]
    with pytest.raises(ModwormError, match=r"lacks the array\(s\) \['syn'\]"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_wrong_shape(tmp_path, arrays):
    arrays["gap"] = arrays["gap"][:-1]
    with pytest.raises(
        ModwormError, match=r"expected \(n, n\) with n = len\(neurons\) = 279, got \(278, 279\)"
    ):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_names_and_matrix_disagree(tmp_path, arrays):
    arrays["neurons"] = arrays["neurons"][:-1]
    with pytest.raises(ModwormError, match=r"n = len\(neurons\) = 278, got \(279, 279\)"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_asymmetric_gap(tmp_path, arrays):
    arrays["gap"][3, 7] += 1
    with pytest.raises(ModwormError, match="symmetric"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_nan(tmp_path, arrays):
    arrays["syn"][1, 2] = np.nan
    with pytest.raises(ModwormError, match="NaN"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_inf(tmp_path, arrays):
    arrays["gap"][1, 2] = arrays["gap"][2, 1] = np.inf
    with pytest.raises(ModwormError, match="infinite"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_negative(tmp_path, arrays):
    arrays["syn"][1, 2] = -1
    with pytest.raises(ModwormError, match="negative"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_pickle_refused(tmp_path, arrays):
    arrays["neurons"] = np.array(list(arrays["neurons"]), dtype=object)
    with pytest.raises(ModwormError, match="pickle"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_unknown_neuron(tmp_path, arrays):
    arrays["neurons"][arrays["neurons"].tolist().index("AVAL")] = "AVAX"
    with pytest.raises(UnknownNameError, match=r"unknown neuron 'AVAX'; did you mean .*'AVAL'"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_duplicate_neuron(tmp_path, arrays):
    arrays["neurons"][arrays["neurons"].tolist().index("VB02")] = "VB1"
    with pytest.raises(ModwormError, match=r"duplicate names \['VB01'\]"):
        Connectome.from_npz(_write(tmp_path, **arrays))


def test_error_bad_inhibitory(tmp_path, arrays):
    with pytest.raises(ModwormError, match=r"inhibitory: expected \(n,\)"):
        Connectome.from_npz(_write(tmp_path, inhibitory=np.zeros(3, dtype=bool), **arrays))
    with pytest.raises(ModwormError, match="booleans"):
        Connectome.from_npz(_write(tmp_path, inhibitory=np.full(279, 2), **arrays))


def test_error_not_a_file(tmp_path):
    with pytest.raises(ModwormError, match="does not exist"):
        Connectome.from_npz(tmp_path / "nope.npz")


def test_load_connectome_unknown_name():
    with pytest.raises(UnknownNameError, match=r"'varshney2011', 'cook2019'"):
        load_connectome("varshny2011")


def test_constructor_validates():
    with pytest.raises(ModwormError, match="symmetric"):
        Connectome(
            name="toy",
            neurons=("A", "B"),
            gap=[[0, 1], [0, 0]],
            syn=np.zeros((2, 2)),
            inhibitory=[False, False],
        )
    toy = Connectome(
        name="toy",
        neurons=("A", "B"),
        gap=[[0, 1], [1, 0]],
        syn=[[0, 2], [0, 0]],
        inhibitory=[False, True],
    )
    assert toy.n == 2 and toy.syn.dtype == np.float64 and toy.ablate(["B"]).syn.sum() == 0
