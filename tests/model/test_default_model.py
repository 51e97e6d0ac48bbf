"""``default_model(...)`` is the model of the default run spec with its four choices set:
the same arrays, bit for bit, and the same configuration (the one model builder is the
spec's, ``experiments/build.py``; ``default_model`` takes the same choices from the same
registries, ``model.FLUIDS`` and ``model.MUSCLE_MODULES``)."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from modworm.experiments import RunSpec, build
from modworm.model import FLUIDS, MUSCLE_MODULES, default_model

CHOICES = [
    ({}, {}),
    ({"environment": "water"}, {"environment": {"fluid": "water"}}),
    ({"feedback": False}, {"feedback": {"enabled": False}}),
    ({"connectome": "varshney2011", "muscle_map": "cook2019"},
     {"connectome": "varshney2011", "muscle_map": "cook2019"}),
    ({"connectome": "cook2019-adjusted", "muscle_map": "wormatlas"},
     {"connectome": "cook2019-adjusted", "muscle_map": "wormatlas"}),
]  # fmt: skip


def _leaves(model) -> dict[str, np.ndarray]:
    out = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(model)[0]:
        key = jax.tree_util.keystr(path)
        if hasattr(leaf, "weights") and hasattr(leaf, "neurons"):  # the muscle map
            out[key + ".weights"] = np.asarray(leaf.weights)
            out[key + ".neurons"] = np.asarray(leaf.neurons)
        else:
            out[key] = np.asarray(leaf)
    return out


@pytest.mark.parametrize(("kw", "model_spec"), CHOICES, ids=lambda c: str(c) or "default")
def test_default_model_is_the_default_spec(kw, model_spec):
    a = default_model(**kw)
    b = build(RunSpec.from_dict({"model": model_spec})).model
    assert a.config() == b.config()
    la, lb = _leaves(a), _leaves(b)
    assert list(la) == list(lb)
    for key in la:
        x, y = la[key], lb[key]
        assert x.dtype == y.dtype and x.shape == y.shape, key
        assert np.array_equal(x, y), key
    assert type(a.muscles) is MUSCLE_MODULES["static"] is type(b.muscles)


def test_the_spec_offers_the_registries():
    from modworm.experiments import EnvironmentSpec, ModelSpec

    fluid = dict(f for f in EnvironmentSpec.__dataclass_fields__.items())["fluid"]
    assert fluid.metadata["kind"].options == tuple(FLUIDS)
    muscles = ModelSpec.__dataclass_fields__["muscles"]
    assert muscles.metadata["kind"].options == tuple(MUSCLE_MODULES)
