"""Run specs: ``[model] synapse = "static"`` and ``[model] variations = [...]``."""

from __future__ import annotations

import numpy as np
import pytest

from modworm.experiments import RunSpec
from modworm.experiments._spec_model import _VARIATION_NAMES
from modworm.experiments._validate import SpecError
from modworm.experiments.build import build_nervous_system
from modworm.neural.static_synapse import StaticSynapses
from modworm.variations import variation_names


def spec(**model):
    return RunSpec.from_dict({"kind": "neural", "duration_s": 1.0, "model": model})


def test_spec_names_match_the_registry():
    assert set(_VARIATION_NAMES) == set(variation_names())


def test_static_synapse_key():
    s = spec(synapse="static")
    assert isinstance(build_nervous_system(s).synapse, StaticSynapses)
    assert 'synapse = "static"' in s.resolve().to_toml()
    with pytest.raises(SpecError, match="model.synapse"):
        spec(synapse="dynamic")


def test_variations_key_builds_and_round_trips():
    s = spec(variations=["lgc55"])
    system = build_nervous_system(s)
    assert system.config["variations"] == ["lgc55"]
    base = build_nervous_system(spec())
    assert np.any(np.asarray(system.synapse.reversal_mV) != np.asarray(base.synapse.reversal_mV))
    again = RunSpec.from_dict(s.resolve().to_dict())
    assert again.resolve().model.variations == ("lgc55",)
    with pytest.raises(SpecError, match="model.variations"):
        spec(variations=["lgc-56"])


def test_updated_connectome_sets_the_connectome():
    s = spec(variations=["updated-connectome"]).resolve()
    assert "cook2019-adjusted" in s.model.connectome
    with pytest.raises(SpecError, match="model.connectome"):
        spec(connectome="varshney2011", variations=["updated-connectome"]).resolve()
