"""The variation registry (paper §3.8, Table 1; docs/equations.md §8): names, sources, and what
each variation changes — LGC-55 exactly the RIM → expressing reversal potentials."""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import UnknownNameError
from modworm.data import load_connectome
from modworm.neural import GradedSynapses, NervousSystem
from modworm.neural.static_synapse import StaticSynapses
from modworm.variations import (
    LGC55_EXPRESSING,
    apply_variations,
    get_variation,
    lgc55,
    variation_names,
    variations,
)

RIM = ("RIML", "RIMR")


@pytest.fixture(scope="module")
def base():
    return NervousSystem.from_connectome(load_connectome("varshney2011-adjusted"))


def test_registry_names_and_sources():
    assert variation_names() == (
        "static-synapses",
        "channels",
        "updated-connectome",
        "lgc55",
        "all",
    )
    for v in variations().values():
        assert v.source and v.title and v.description
    assert get_variation("all").parts == ("updated-connectome", "lgc55", "channels")
    assert get_variation("updated-connectome").spec_overrides() == {
        "model.connectome": "cook2019-adjusted"
    }
    assert get_variation("all").weight_noise() == pytest.approx(0.10)
    with pytest.raises(UnknownNameError, match="lgc55"):
        get_variation("lgc-55x")


def _expressing(neurons, classes):
    suffixes = ("", "L", "R", "D", "V", "DL", "DR", "VL", "VR")
    return {n for c in classes for n in neurons if n.startswith(c) and n[len(c) :] in suffixes}


def test_lgc55_flips_exactly_rim_to_expressing(base):
    out = get_variation("lgc55")(base)
    E0, E1 = np.asarray(base.synapse.reversal_mV), np.asarray(out.synapse.reversal_mV)
    names = list(base.neurons)
    post = _expressing(names, LGC55_EXPRESSING)
    assert {"AVBL", "AVBR", "RMDDL", "RMDVR", "SMDDL", "SMDVR", "ALML", "ALNR"} <= post
    want = E0.copy()
    for p in post:
        for r in RIM:
            want[names.index(p), names.index(r)] = -48.0
    np.testing.assert_array_equal(E1, want)
    changed = np.argwhere(E1 != E0)
    assert len(changed) > 0
    assert {names[j] for _, j in changed} <= set(RIM)
    assert {names[i] for i, _ in changed} <= post
    np.testing.assert_array_equal(out.synapse.weights_nS, base.synapse.weights_nS)
    W = np.asarray(base.synapse.weights_nS)
    # the recorded connections are the existing RIM → expressing synapses
    listed = {tuple(c) for c in out.config["lgc55"]["connections"]}
    assert listed == {
        (names[j], names[i]) for i, j in np.argwhere(W != 0) if names[j] in RIM and names[i] in post
    }
    assert ("RIML", "AVBL") in listed and ("RIMR", "SMDDR") in listed
    assert out.config["variations"] == ["lgc55"]


def test_lgc55_set_is_overridable(base):
    out = lgc55(neurons=["AVB"])(base)
    E0, E1 = np.asarray(base.synapse.reversal_mV), np.asarray(out.synapse.reversal_mV)
    names = list(base.neurons)
    changed = {(names[j], names[i]) for i, j in np.argwhere(E1 != E0)}
    assert changed == {(r, a) for r in RIM for a in ("AVBL", "AVBR")}
    with pytest.raises(UnknownNameError):
        lgc55(neurons=["NOTANEURON"])(base)


def test_static_and_combined(base):
    st = get_variation("static-synapses")(base)
    assert isinstance(st.synapse, StaticSynapses)
    assert isinstance(base.synapse, GradedSynapses)
    both = apply_variations(base, ["lgc55", "static-synapses"])
    np.testing.assert_array_equal(
        both.synapse.reversal_mV, get_variation("lgc55")(base).synapse.reversal_mV
    )
    assert both.config["variations"] == ["lgc55", "static-synapses"]


def test_updated_connectome_rebuilds_on_cook(base):
    out = get_variation("updated-connectome")(base.ablate(["AVAL"]))
    cook = NervousSystem.from_connectome(load_connectome("cook2019-adjusted")).ablate(["AVAL"])
    np.testing.assert_array_equal(out.synapse.weights_nS, cook.synapse.weights_nS)
    assert out.config["ablated_neurons"] == ["AVAL"]


def test_channels_and_all(base):
    ch = get_variation("channels")(base)
    assert len(ch.channels) > 0
    assert not base.channels
    every = get_variation("all")(base)
    cook = NervousSystem.from_connectome(load_connectome("cook2019-adjusted"))
    np.testing.assert_array_equal(every.synapse.weights_nS, cook.synapse.weights_nS)
    assert every.config["lgc55"]["connections"]
    assert len(every.channels) == len(ch.channels)


def test_optimized_connectome_scales_every_connection(base, tmp_path):
    import json

    from modworm.fitting import ConnectionScales
    from modworm.variations import optimized_connectome

    scales = ConnectionScales.of(base)
    alpha = np.full(scales.size, 1.5)
    v = optimized_connectome(alpha, connectome="varshney2011-adjusted")
    assert v.spec_overrides() == {"model.connectome": "varshney2011-adjusted"}
    assert v.weight_noise() == 0.10
    out = v(base)
    np.testing.assert_allclose(
        np.asarray(out.synapse.weights_nS), 1.5 * np.asarray(base.synapse.weights_nS)
    )
    assert out.config["variations"] == ["optimized"]
    with pytest.raises(Exception, match="2866 connections"):
        optimized_connectome(np.ones(3))(base)
    # from a fit store: best_alpha.npy, and the connectome named in meta.json's spec
    np.save(tmp_path / "best_alpha.npy", alpha)
    spec = '[model]\nconnectome = "varshney2011-adjusted"\n'
    (tmp_path / "meta.json").write_text(json.dumps({"spec": spec}))
    v = optimized_connectome(tmp_path)
    assert v.spec_overrides() == {"model.connectome": "varshney2011-adjusted"}
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(Exception, match="best_alpha.npy"):
        optimized_connectome(empty)
