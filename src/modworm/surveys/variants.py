"""One variant of a survey: a resolved run spec plus what made it differ, with a stable id.

A :class:`Variant` is what a survey runs once and its store keeps one row for. Most of
what varies lives in the spec itself (ablated neurons, a grid's keys); what a spec
cannot say — the per-connection weight noise of one trial — is a :class:`WeightNoise`
next to it (:class:`ModelNoise` adds the neurons' parameters, for the ensembles). The id
hashes both (the resolved spec's TOML and the variant's
description), so the same variant has the same id in every process, on every machine
and in every later session: a store finds what is already done by id.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from modworm._errors import ModwormError
from modworm.experiments.spec import RunSpec
from modworm.neural import LeakCurrent, NervousSystem
from modworm.neural.gap_junction import GapJunctions

__all__ = ["VARIANT_KINDS", "ModelNoise", "Variant", "WeightNoise", "variant_id"]

#: What a variant is, for tables and plots: the unablated/unvaried ``control``, a
#: ``targeted`` ablation, a ``random-pair`` ablation control, a ``noise`` trial, a
#: ``grid`` point and a ``line-search`` point.
VARIANT_KINDS = ("control", "targeted", "random-pair", "noise", "grid", "line-search")


@dataclasses.dataclass(frozen=True)
class WeightNoise:
    r"""Relative noise on every connection weight of one trial.

    Every synapse ``pre → post`` and every gap junction (one factor per junction, the
    same in both directions so the gap matrix stays symmetric) is multiplied by
    :math:`1 + \epsilon`, :math:`\epsilon \sim U(-r, r)` drawn independently per
    connection from ``numpy.random.default_rng([seed, trial])`` (the synapse matrix
    first, then the gap junctions' upper triangle).

    Parameters
    ----------
    relative:
        ``r``, e.g. 0.1 for ±10 %; ``0 <= r < 1``.
    seed:
        The survey's seed.
    trial:
        The trial number (0, 1, …); with ``seed`` it fixes the draw.
    """

    relative: float
    seed: int
    trial: int

    def __post_init__(self):
        r = self.relative
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (0 <= r < 1):
            raise ModwormError(f"WeightNoise.relative must be in [0, 1) (0.1 = ±10 %); got {r!r}.")
        for name in ("seed", "trial"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ModwormError(f"WeightNoise.{name} must be a whole number >= 0; got {v!r}.")

    def factors(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(synapse, gap)`` factor matrices (n × n, post × pre; gap symmetric)."""
        rng = np.random.default_rng([int(self.seed), int(self.trial)])
        r = float(self.relative)
        syn = 1.0 + rng.uniform(-r, r, size=(n, n))
        upper = np.triu(1.0 + rng.uniform(-r, r, size=(n, n)), 1)
        gap = upper + upper.T + np.eye(n)
        return syn, gap

    def apply(self, model):
        """A copy of a :class:`~modworm.model.WormModel` (or a
        :class:`~modworm.neural.NervousSystem`) with the noisy weights."""
        system = model if isinstance(model, NervousSystem) else model.nervous_system
        syn_f, gap_f = self.factors(system.n)
        currents = tuple(
            eqx.tree_at(lambda c: c.weights_nS, c, c.weights_nS * jnp.asarray(gap_f))
            if isinstance(c, GapJunctions)
            else c
            for c in system.currents
        )
        synapse = system.synapse
        if not hasattr(synapse, "weights_nS"):
            raise ModwormError(
                f"WeightNoise: the synapse module {type(synapse).__name__} has no `weights_nS` "
                "field (n×n, post × pre), so its weights cannot be varied."
            )
        synapse = eqx.tree_at(
            lambda c: c.weights_nS, synapse, synapse.weights_nS * jnp.asarray(syn_f)
        )
        cfg = dict(system.config)
        cfg["weight_noise"] = self.describe()
        noisy = system.replace(currents=currents, synapse=synapse, config=cfg)
        return noisy if isinstance(model, NervousSystem) else model.replace(nervous_system=noisy)

    def describe(self) -> dict[str, Any]:
        """``{"relative", "seed", "trial"}`` (JSON)."""
        return {"relative": float(self.relative), "seed": int(self.seed), "trial": int(self.trial)}


@dataclasses.dataclass(frozen=True)
class ModelNoise:
    """±``relative`` multiplicative noise on the weights and/or neuron parameters of one
    trial: each value times ``1 + relative·u``, ``u ~ U[-1, 1]``.

    ``on`` ⊆ ``("weights", "params")``. The weights are drawn exactly as
    :class:`WeightNoise` (``default_rng([seed, trial])``),
    the parameters by ``default_rng([seed, trial, 1])``, so adding the parameters does
    not change a trial's weights. :meth:`apply` gives the noisy copy of a
    :class:`~modworm.model.WormModel` (arrays only: the static structure is unchanged).
    It stands where a survey variant's :class:`WeightNoise`
    stands (``Variant.noise``).
    """

    relative: float
    seed: int
    trial: int
    on: tuple[str, ...] = ("params",)

    def __post_init__(self) -> None:
        WeightNoise(self.relative, self.seed, self.trial)  # the same checks
        on = (self.on,) if isinstance(self.on, str) else tuple(self.on)
        if not on or any(t not in ("weights", "params") for t in on):
            raise ModwormError(
                f"ModelNoise.on must name 'weights' and/or 'params'; got {self.on!r} (the "
                "stimulus amplitudes are varied in the spec: noise_variants(what='stimulus'))."
            )
        object.__setattr__(self, "on", tuple(dict.fromkeys(on)))

    def describe(self) -> dict[str, Any]:
        return {
            "relative": float(self.relative),
            "seed": int(self.seed),
            "trial": int(self.trial),
            "on": list(self.on),
        }

    def apply(self, model):
        """The noisy copy of ``model``."""
        if "weights" in self.on:
            model = WeightNoise(self.relative, self.seed, self.trial).apply(model)
        if "params" in self.on:
            rng = np.random.default_rng([int(self.seed), int(self.trial), 1])
            model = model.replace(
                nervous_system=_noisy_params(model.nervous_system, float(self.relative), rng)
            )
        return model


def _noisy_params(system, x: float, rng):
    def noisy(a):
        a = np.asarray(a, dtype=float)
        return a * (1.0 + x * rng.uniform(-1.0, 1.0, a.shape))

    system = system.replace(capacitance_nF=noisy(system.capacitance_nF))
    currents = []
    for c in system.currents:
        if isinstance(c, LeakCurrent):
            c = eqx.tree_at(lambda m: m.conductance_nS, c, noisy(c.conductance_nS))
            c = eqx.tree_at(lambda m: m.reversal_mV, c, noisy(c.reversal_mV))
        currents.append(c)
    syn = system.synapse
    for name in ("rise_rate_per_s", "decay_rate_per_s", "sigmoid_slope_per_mV"):
        if hasattr(syn, name):
            syn = eqx.tree_at(lambda m, k=name: getattr(m, k), syn, noisy(getattr(syn, name)))
    return system.replace(currents=tuple(currents), synapse=syn)


def variant_id(spec_toml: str, description: dict[str, Any]) -> str:
    """16 hex digits of SHA-256 over the resolved spec's TOML and the description (JSON
    with sorted keys)."""
    h = hashlib.sha256()
    h.update(spec_toml.encode("utf-8"))
    h.update(b"\0")
    h.update(json.dumps(description, sort_keys=True, separators=(",", ":")).encode("utf-8"))
    return h.hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Variant:
    """A survey's unit of work: one run.

    Parameters
    ----------
    spec:
        The run spec (resolved here; its ``[output]`` is dropped: the store writes).
    label:
        Human label for tables and plots (``"control"``, ``"AVA"``, ``"AVA+AVD"``,
        ``"rand AIB"``, ``"trial 3"``, ``"delay_s=0.5"``).
    kind:
        One of :data:`VARIANT_KINDS`.
    ablated:
        The neurons this variant ablates beyond the base spec (for the table).
    varied:
        ``((key, value), …)``: the spec keys this variant sets (grids, line search).
    noise:
        Weight noise of a noise trial, else ``None``.
    group:
        Which aggregate the variant belongs to in summaries (``"random pairs"``,
        ``"noise ±10 %"``, a line search's ``"round 1"``); empty for none.
    """

    spec: RunSpec
    label: str
    kind: str = "control"
    ablated: tuple[str, ...] = ()
    varied: tuple[tuple[str, Any], ...] = ()
    noise: WeightNoise | None = None
    group: str = ""

    def __post_init__(self):
        if self.kind not in VARIANT_KINDS:
            raise ModwormError(
                f"Variant.kind must be one of {', '.join(VARIANT_KINDS)}; got {self.kind!r}."
            )
        data = self.spec.resolve().to_dict()
        data.pop("output", None)
        object.__setattr__(self, "spec", RunSpec.from_dict(data))

    def description(self) -> dict[str, Any]:
        """What the spec does not say, JSON-able (part of the id)."""
        return {
            "label": self.label,
            "kind": self.kind,
            "ablated": list(self.ablated),
            "varied": [[k, v] for k, v in self.varied],
            "noise": self.noise.describe() if self.noise else None,
            "group": self.group,
        }

    @functools.cached_property
    def spec_toml(self) -> str:
        """The resolved spec as TOML (what the store keeps)."""
        return self.spec.to_toml()

    @functools.cached_property
    def id(self) -> str:
        """Stable id: :func:`variant_id` of the resolved spec and the description."""
        return variant_id(self.spec_toml, self.description())

    def transform(self):
        """The model transform of :func:`~modworm.experiments.run` (noise), or None."""
        return self.noise.apply if self.noise is not None else None
