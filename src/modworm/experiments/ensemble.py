"""Ensembles: N variants of one run, simulated as one vectorised JAX computation.

An :class:`Ensemble` is a base run spec and a list of
:class:`~modworm.experiments.variants.Variant` (the variant type of the surveys: a
resolved spec plus optional noise on the built model). Every variant is built, its
noise applied, and all of them run together through
:func:`modworm.engine.batch.simulate_batch` — the single run's scan under ``jax.vmap``,
chunked over the variants to fit a memory budget. :meth:`Ensemble.run` returns one
``xarray.Dataset`` with a ``variant`` dimension and per-variant metrics (mean signed
speed, direction, distances; :func:`modworm.experiments.measure.measure`).

Variants of one ensemble may differ in anything that is an array of the model — the
initial state (seeds), connection weights (±x % noise; ablations, which are 0/1 masks
on the weights), neural parameters, stimulus amplitudes, fluid parameters, feedback
gain, muscle and body parameters — but not in the static structure (run kind, time
grid, connectome's neuron list, module types, feedback delay and start): those need
another compiled program, i.e. another ensemble (a survey groups them for you).

Builders of variant lists: :func:`seed_variants`, :func:`noise_variants` (on weights,
neuron parameters or stimulus amplitudes), :func:`amplitude_variants`,
:func:`ablation_variants`, :func:`grid_variants` (any ``model.*`` key, e.g. the fluid
viscosity or the feedback gain) and :func:`cross` (every pairing of two lists, e.g.
ablations × noisy trials).
"""

from __future__ import annotations

import collections
import dataclasses
import json
import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.experiments.spec import RunSpec
from modworm.experiments.variants import Variant, WeightNoise

__all__ = [
    "NOISE_TARGETS",
    "Ensemble",
    "ModelNoise",
    "ablation_variants",
    "amplitude_variants",
    "cross",
    "grid_variants",
    "member",
    "noise_variants",
    "run_ensemble",
    "run_variants",
    "seed_variants",
]

log = logging.getLogger(__name__)

#: What :func:`noise_variants` can perturb: ``"weights"`` — every gap-junction
#: conductance (one factor per junction, the matrix kept symmetric) and chemical-synapse
#: weight (one per connection), as :class:`~modworm.experiments.variants.WeightNoise`;
#: ``"params"`` — each neuron's capacitance, leak conductance and leak potential and the
#: synaptic rise and decay rates and sigmoid slope (one factor per stored value);
#: ``"stimulus"`` — the amplitude of each ``[[stimulus]]`` part (one factor per part
#: and trial, the paper's "±10 % variations each trial", Fig. 7).
NOISE_TARGETS = ("weights", "params", "stimulus")

#: The outputs an ensemble keeps by default: enough for the metrics and trajectories
#: (the neural traces of N variants are large: 4 × 279 values per step and variant).
DEFAULT_OUTPUTS = ("muscle_force", "body")


# ============================================================================ noise
@dataclasses.dataclass(frozen=True)
class ModelNoise:
    """±``relative`` multiplicative noise on the weights and/or neuron parameters of one
    trial: each value times ``1 + relative·u``, ``u ~ U[-1, 1]``.

    ``on`` ⊆ ``("weights", "params")``. The weights are drawn exactly as
    :class:`~modworm.experiments.variants.WeightNoise` (``default_rng([seed, trial])``),
    the parameters by ``default_rng([seed, trial, 1])``, so adding the parameters does
    not change a trial's weights. :meth:`apply` gives the noisy copy of a
    :class:`~modworm.model.WormModel` (arrays only: the static structure is unchanged).
    It stands where a survey variant's :class:`~modworm.experiments.variants.WeightNoise`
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
    import equinox as eqx

    from modworm.neural import LeakCurrent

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


# ============================================================================ variant lists
def _base_spec(base) -> RunSpec:
    """A resolved spec without ``[output]`` from a spec, a scenario name or a file."""
    from modworm.experiments.runner import load_spec

    if not isinstance(base, RunSpec):
        base = load_spec(base)
    data = base.to_dict()
    data.pop("output", None)
    return RunSpec.from_dict(data).resolve()


def _count(n: Any, what: str = "n") -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ModwormError(
            f"{what} must be a whole number of variants >= 1 (N >= 1); got {n!r}. Give e.g. "
            f"{what}=64."
        )
    return int(n)


def _first_seed(base: RunSpec, seed: int | None) -> int:
    if seed is None:
        return int(base.seeds[0])
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ModwormError(f"seed must be an integer >= 0; got {seed!r}.")
    return int(seed)


def seed_variants(base, n: int, *, seed: int | None = None) -> list[Variant]:
    """``n`` runs that differ only in their random initial neural state: seeds
    ``seed … seed + n - 1`` (default from the base spec's seed)."""
    base = _base_spec(base)
    n = _count(n)
    s0 = _first_seed(base, seed)
    return [
        Variant(
            base.with_seed(s0 + k), f"seed {s0 + k}", kind="grid", varied=(("seeds", [s0 + k]),)
        )
        for k in range(n)
    ]


def _what(what) -> tuple[str, ...]:
    items = what.split(",") if isinstance(what, str) else list(what)
    items = [str(w).strip() for w in items if str(w).strip()]
    bad = [w for w in items if w not in NOISE_TARGETS]
    if bad or not items:
        raise ModwormError(
            f"noise `what` must be one or more of {', '.join(NOISE_TARGETS)} (e.g. "
            f"'weights' or 'weights,params'); got {what!r}."
        )
    return tuple(dict.fromkeys(items))


def _check_noise(noise: Any) -> float:
    try:
        x = float(noise)
    except (TypeError, ValueError):
        x = float("nan")
    if not math.isfinite(x) or x < 0 or x >= 1:
        raise ModwormError(
            f"noise must be a relative half-width in [0, 1) (0.1 = ±10 %); got {noise!r}. "
            "Give e.g. --noise 0.10."
        )
    return x


def noise_variants(
    base, n: int, noise: float, *, what: str | Sequence[str] = "weights", seed: int | None = None
) -> list[Variant]:
    """``n`` trials with ±``noise`` multiplicative noise on ``what`` (see
    :data:`NOISE_TARGETS`); trial k draws from ``(seed, k)`` (default seed: the base
    spec's). All trials start from the base spec's initial state, as the noise survey's
    trials do; combine with :func:`seed_variants` (:func:`cross`) to vary it too.

    Weight noise alone gives the noise survey's trials exactly
    (:class:`~modworm.experiments.variants.WeightNoise`). Stimulus noise is written into
    each trial's spec (its amplitudes), so the trial's spec alone reproduces it.
    """
    base = _base_spec(base)
    n = _count(n)
    x = _check_noise(noise)
    what = _what(what)
    s0 = _first_seed(base, seed)
    model_part = tuple(w for w in what if w != "stimulus")
    out = []
    for k in range(n):
        spec, varied = base, ()
        if "stimulus" in what:
            rng = np.random.default_rng([s0, k, 2])
            f = 1.0 + x * rng.uniform(-1.0, 1.0, len(base.stimulus))
            spec, varied = _scale_stimulus(base, f)
        if model_part == ("weights",):
            nz: Any = WeightNoise(x, s0, k)
        elif model_part:
            nz = ModelNoise(x, s0, k, on=model_part)
        else:
            nz = None
        out.append(
            Variant(
                spec,
                f"trial {k}",
                kind="noise",
                noise=nz,
                group=f"noise ±{100 * x:g} % {'+'.join(what)}",
                varied=varied,
            )
        )
    return out


def _touch_as_off_ramp(part: dict) -> dict:
    from modworm.stimulus import preset

    p = preset(part["preset"])
    return {
        "protocol": "off-ramp",
        "neurons": list(p.neurons),
        "amplitude_pA": [float(a) for a in np.broadcast_to(p.amplitude_pA, (len(p.neurons),))],
        "t_off_s": float(p.t_off_s),
        "rate_s": float(p.rate_s),
    }


def _scale_stimulus(base: RunSpec, factors) -> tuple[RunSpec, tuple]:
    """``base`` with stimulus part p's amplitudes (every ``*_pA`` key) times
    ``factors[p]``; a touch preset is written as its off-ramp pulse first."""
    data = base.to_dict()
    parts = data.get("stimulus", [])
    if not parts:
        raise ModwormError(
            "this run has no stimulus to scale; give a scenario or spec with [[stimulus]] "
            "tables (or vary weights/params instead)."
        )
    varied = []
    for p, (part, f) in enumerate(zip(parts, factors, strict=True)):
        if part.get("protocol") == "touch":
            part = _touch_as_off_ramp(part)
        keys = [k for k in part if k.endswith("_pA")]
        if not keys:
            raise ModwormError(
                f"stimulus[{p}] (protocol {part.get('protocol')!r}) has no amplitude (*_pA) "
                "to scale; a sampled stimulus is scaled in its file."
            )
        for k in keys:
            v = part[k]
            part[k] = [float(a) * float(f) for a in v] if isinstance(v, list) else float(v) * f
        parts[p] = part
        varied.append((f"stimulus[{p}]", dict(part)))
    data["stimulus"] = parts
    return RunSpec.from_dict(data).resolve(), tuple(varied)


def amplitude_variants(base, scales: Sequence[float]) -> list[Variant]:
    """One run per factor on every stimulus amplitude (all parts scaled together)."""
    base = _base_spec(base)
    scales = [float(s) for s in scales]
    if not scales or not all(math.isfinite(s) for s in scales):
        raise ModwormError(
            f"give one or more finite amplitude factors, e.g. 0.5,1,1.5; got {scales}."
        )
    out = []
    for s in scales:
        spec, varied = _scale_stimulus(base, [s] * len(base.stimulus))
        out.append(Variant(spec, f"stimulus ×{s:g}", kind="grid", varied=varied))
    return out


def ablation_variants(base, targets, *, control: bool = True) -> list[Variant]:
    """The unablated control (optional) and one run per group of neurons ablated
    together (``"AVAL,AVAR;AVBL,AVBR"``, classes such as ``"AVA;AVA+AVD"``, or lists):
    the variants of :func:`~modworm.experiments.survey.ablation_survey`."""
    from modworm.experiments.survey import ablation_survey

    variants = list(ablation_survey(_base_spec(base), targets=targets).variants)
    return variants if control else variants[1:]


def grid_variants(base, vary, *, control: bool = False) -> list[Variant]:
    """One run per point of the product of ``vary`` (``["KEY=START:STOP:NUM", …]`` or
    ``[(key, values), …]``), e.g. ``model.environment.viscosity`` or
    ``model.feedback.gain``: :func:`~modworm.experiments.survey.grid_survey`'s variants
    (with its control first when ``control``)."""
    from modworm.experiments.survey import grid_survey

    variants = list(grid_survey(_base_spec(base), vary).variants)
    return variants if control else variants[1:]


def cross(first: Sequence[Variant], second: Sequence[Variant]) -> list[Variant]:
    """Every pairing of a variant of ``first`` with one of ``second``: the first one's
    spec with the second one's spec changes (``varied``) applied, and the second one's
    noise (e.g. ablations × noisy trials)."""
    out = []
    for a in first:
        for b in second:
            spec = a.spec.with_overrides(dict(b.varied)).resolve() if b.varied else a.spec
            out.append(
                Variant(
                    spec,
                    f"{a.label} / {b.label}",
                    kind=a.kind if a.kind != "control" else b.kind,
                    ablated=a.ablated,
                    group=a.group or b.group,
                    noise=b.noise if b.noise is not None else a.noise,
                    varied=(*a.varied, *b.varied),
                )
            )
    return out


# ============================================================================ models
#: The ``[model]`` keys the nervous system is built from (before ablations): variants that
#: agree on them share one built system.
_SYSTEM_KEYS = (
    "connectome",
    "neural",
    "channels",
    "channel_parameters",
    "synapse",
    "variations",
)


class _Models(Sequence):
    """The variants' models, built on access (so that only one batch of models is alive).

    The nervous system is built once per connectome and neural parameters and ablated
    per variant (a mask, as :func:`~modworm.experiments.build.build_nervous_system`
    does); muscles, body and feedback are built once per distinct rest of ``[model]``.
    """

    def __init__(self, specs: Sequence[RunSpec], transforms: Sequence[Callable | None]):
        self.specs = list(specs)
        self.transforms = list(transforms)
        self._systems: dict[str, Any] = {}
        self._worms: collections.OrderedDict[str, Any] = collections.OrderedDict()

    def __len__(self) -> int:
        return len(self.specs)

    def __getitem__(self, i):
        from modworm.experiments.build import at_key, build_nervous_system, build_worm

        spec = self.specs[i]
        m = spec.to_dict()["model"]
        sys_key = json.dumps(
            {k: m.get(k) for k in _SYSTEM_KEYS},
            sort_keys=True,
        )
        if sys_key not in self._systems:
            bare = spec.with_overrides({"model.ablate": {}})
            self._systems[sys_key] = build_nervous_system(bare)
        system = self._systems[sys_key]
        worm_key = json.dumps({k: v for k, v in m.items() if k not in ("ablate", "neural")},
                              sort_keys=True, default=str) + sys_key  # fmt: skip
        if worm_key not in self._worms:
            self._worms[worm_key] = build_worm(spec, system)
            if len(self._worms) > 64:
                self._worms.popitem(last=False)
        worm = self._worms[worm_key]
        ab = spec.model.ablate
        if ab.neurons:
            with at_key("model.ablate.neurons"):
                system = system.ablate(ab.neurons)
        for k, c in enumerate(ab.connections):
            with at_key(f"model.ablate.connections[{k}]"):
                system = system.ablate_connection(c.pre, c.post, c.kind)
        model = worm.replace(nervous_system=system)
        t = self.transforms[i]
        return model if t is None else t(model)


# ============================================================================ Ensemble
class Ensemble:
    """N variants of one run structure, run as one vectorised computation.

    Parameters
    ----------
    base:
        A :class:`~modworm.experiments.RunSpec`, a scenario name or a spec file: the run
        (closed loop) the variants vary. Its ``[output]`` is ignored.
    variants:
        A list of :class:`~modworm.experiments.variants.Variant` (from the builders of
        this module or a survey), or a number N (:func:`seed_variants`: N seeds), or
        ``None`` (one variant per seed of the base spec).

    Examples
    --------
    >>> from modworm.experiments import Ensemble, noise_variants   # doctest: +SKIP
    >>> ens = Ensemble("pulse-forward", noise_variants("pulse-forward", 10, 0.1,
    ...                                                what="stimulus"))
    >>> ds = ens.run()
    >>> ds.mean_speed_bl_s.mean("variant")
    """

    def __init__(self, base, variants: Sequence[Variant] | int | None = None):
        self.base = _base_spec(base)
        if variants is None:
            variants = [
                Variant(self.base.with_seed(s), f"seed {s}", kind="grid",
                        varied=(("seeds", [s]),))
                for s in self.base.seeds
            ]  # fmt: skip
        elif isinstance(variants, int | np.integer) and not isinstance(variants, bool):
            variants = seed_variants(self.base, _count(variants, "variants"))
        variants = tuple(variants)
        if not variants:
            raise ModwormError(
                "an ensemble needs at least one variant (N >= 1); got an empty list. Give "
                "e.g. Ensemble(spec, 8) for 8 seeds, or noise_variants(spec, 8, 0.1)."
            )
        for k, v in enumerate(variants):
            if not isinstance(v, Variant):
                raise ModwormError(
                    f"variants[{k}] must be a modworm.experiments.Variant; got "
                    f"{type(v).__name__}. Build them with seed_variants, noise_variants, "
                    "ablation_variants, … or pass a number of seeds."
                )
        self.variants = variants
        self.specs = tuple(self._check(k, v) for k, v in enumerate(variants))

    def _check(self, k: int, v: Variant) -> RunSpec:
        s = v.spec.resolve()
        if s.kind != "closed-loop":
            raise ModwormError(
                f"variant {k} ({v.label!r}) is of kind {s.kind!r}; ensembles run the closed "
                "loop (kind = 'closed-loop'). Run other kinds one by one (modworm run) or as "
                "a survey."
            )
        for key in ("duration_s", "dt_s"):
            if getattr(s, key) != getattr(self.base, key):
                raise ModwormError(
                    f"variant {k} ({v.label!r}) has {key} = {getattr(s, key)!r}, the base "
                    f"{getattr(self.base, key)!r}; all variants of an ensemble share the time "
                    "grid. Change it on the base spec (--duration, --set)."
                )
        if len(s.seeds) != 1:
            raise ModwormError(
                f"variant {k} ({v.label!r}) has seeds {list(s.seeds)}; a variant takes one "
                "seed (one seed per variant: seed_variants)."
            )
        return s

    def __len__(self) -> int:
        return len(self.variants)

    def models(self) -> Sequence:
        """The variants' :class:`~modworm.model.WormModel` values, built on access."""
        return _Models(self.specs, [v.transform() for v in self.variants])

    def run(
        self,
        *,
        outputs: Sequence[str] = DEFAULT_OUTPUTS,
        batch_size: int | None = None,
        memory_budget_bytes: int | None = None,
        progress: Callable[[float, float], None] | None = None,
        throw: bool = False,
        shared_preconditioner: bool = False,
    ) -> xr.Dataset:
        """Run every variant; one Dataset with a ``variant`` dimension.

        Parameters
        ----------
        outputs:
            Traces to keep (:data:`modworm.engine.batch.OUTPUTS`; default muscle forces
            and body, from which ``x``, ``y``, ``phi`` and the metrics come).
        batch_size:
            Variants per vectorised batch (default: as many as fit the memory budget).
        memory_budget_bytes:
            Budget that sets the default batch size (default 2 GiB).
        progress:
            ``progress(done, total)`` in worm-seconds.
        throw:
            Raise if a variant blew up (default: its ``status`` says so, its metrics
            are NaN).
        shared_preconditioner:
            Share the base model's dense neural matrices between variants with their
            own weights (:func:`~modworm.engine.batch.simulate_batch`): several times
            faster for weight noise and ablations; results agree with the exact ones to
            the neural solve's tolerance instead of to rounding (default False).
        """
        from modworm.engine.batch import DEFAULT_MEMORY_BUDGET_BYTES, simulate_batch
        from modworm.experiments.build import build_stimulus

        t_wall = time.perf_counter()
        models = self.models()
        neurons = models[0].nervous_system.neurons
        stimuli, by_key = [], {}
        for s in self.specs:
            key = json.dumps(s.to_dict().get("stimulus", []), sort_keys=True, default=str)
            if key not in by_key:
                by_key[key] = build_stimulus(s, neurons)
            stimuli.append(by_key[key])
        common = len(by_key) == 1
        initial = _initial_states(self.specs, neurons)
        result = simulate_batch(
            models,
            duration_s=self.base.duration_s,
            dt_s=self.base.dt_s,
            stimulus=stimuli[0] if common else None,
            stimuli=None if common else stimuli,
            seeds=[int(s.seeds[0]) for s in self.specs],
            outputs=outputs,
            batch_size=batch_size,
            memory_budget_bytes=memory_budget_bytes or DEFAULT_MEMORY_BUDGET_BYTES,
            progress=progress,
            throw=throw,
            shared_preconditioner=shared_preconditioner,
            **initial,
        )
        ds = ensemble_dataset(result, self.variants, self.specs, neurons)
        from modworm import __version__

        ds.attrs["spec"] = self.base.to_toml()
        ds.attrs["scenario"] = self.base.meta.name or ""
        ds.attrs["modworm_version"] = __version__
        ds.attrs["wall_s"] = time.perf_counter() - t_wall
        ds.attrs["duration_s"] = float(self.base.duration_s)
        ds.attrs["worm_s_per_wall_s"] = len(self) * self.base.duration_s / ds.attrs["wall_s"]
        return ds


def _initial_states(specs: Sequence[RunSpec], neurons) -> dict:
    """``V0``/``s0``/``body0`` arrays when any variant reads its initial state from a file
    (the others draw theirs from their seed, as a single run does)."""
    from modworm.engine import load_initial_state
    from modworm.engine._grid import random_initial_state

    out: dict[str, Any] = {}
    if any(s.initial.neural for s in specs):
        V0, s0 = [], []
        for s in specs:
            if s.initial.neural:
                v, a = load_initial_state(s.initial.neural, neurons)
            else:
                v, a = random_initial_state(len(neurons), int(s.seeds[0]))
            V0.append(v)
            s0.append(a)
        out["V0"], out["s0"] = np.stack(V0), np.stack(s0)
    if any(s.initial.body for s in specs):
        from modworm.body import initial_state
        from modworm.io import load_npz

        out["body0"] = np.stack(
            [
                np.asarray(load_npz(s.initial.body, what="body initial-state file",
                                    required=("body0",))["body0"], dtype=float).reshape(-1)
                if s.initial.body
                else initial_state()
                for s in specs
            ]
        )  # fmt: skip
    return out


def run_ensemble(
    base, variants: Sequence[Variant] | int | None = None, **run_options
) -> xr.Dataset:
    """``Ensemble(base, variants).run(**run_options)``."""
    return Ensemble(base, variants).run(**run_options)


# ============================================================================ results
_NEURAL = ("V", "s", "Vth", "V_E")
_UNITS = {
    "V": ("mV", "membrane voltage"),
    "s": ("1", "synaptic activity"),
    "Vth": ("mV", "resting potential of the network (Vth)"),
    "V_E": ("mV", "superposed voltage (feedback + external)"),
    "muscle_force": ("body force units", "muscle force"),
}
_BODY_UNITS = {"units": "body units (segment length 1; body length 20.4)"}


def ensemble_dataset(
    result, variants: Sequence[Variant], specs: Sequence[RunSpec], neurons
) -> xr.Dataset:
    """The Dataset of a batched run (dims ``variant``, ``time``, …) with per-variant
    descriptions and metrics."""
    from modworm.body import segment_points
    from modworm.experiments.measure import METRIC_COLUMNS, measure

    N, t = len(variants), result.t
    a = result.arrays
    coords: dict[str, Any] = {
        "variant": ("variant", np.arange(N)),
        "time": ("time", t, {"units": "s", "long_name": "time"}),
        "label": ("variant", np.array([v.label for v in variants], dtype=str)),
        "kind": ("variant", np.array([v.kind for v in variants], dtype=str)),
        "group": ("variant", np.array([v.group for v in variants], dtype=str)),
        "ablated": ("variant", np.array([",".join(v.ablated) for v in variants], dtype=str)),
        "varied": (
            "variant",
            np.array(
                [json.dumps([[k, x] for k, x in v.varied], default=str) for v in variants],
                dtype=str,
            ),
        ),  # fmt: skip
        "noise_relative": (
            "variant",
            np.array([float(v.noise.relative) if v.noise else math.nan for v in variants]),
        ),
        "noise_trial": (
            "variant",
            np.array([int(v.noise.trial) if v.noise else -1 for v in variants]),
        ),
        "seed": ("variant", np.array([int(s.seeds[0]) for s in specs])),
        "variant_id": ("variant", np.array([v.id for v in variants], dtype=str)),
        "status": ("variant", np.array(result.status, dtype=str)),
        "spec": ("variant", np.array([s.to_toml() for s in specs], dtype=str)),
    }
    data: dict[str, Any] = {}
    if any(k in a for k in _NEURAL):
        coords["neuron"] = ("neuron", np.array(list(neurons), dtype=str))
    for k in _NEURAL:
        if k in a:
            u, ln = _UNITS[k]
            data[k] = (("variant", "time", "neuron"), a[k], {"units": u, "long_name": ln})
    if "muscle_force" in a:
        coords["muscle"] = (
            "muscle",
            np.array([f"D{k:02d}" for k in range(1, 25)] + [f"V{k:02d}" for k in range(1, 25)]),
        )
        coords["side"] = ("muscle", np.array(["dorsal"] * 24 + ["ventral"] * 24))
        u, ln = _UNITS["muscle_force"]
        data["muscle_force"] = (("variant", "time", "muscle"), a["muscle_force"],
                                {"units": u, "long_name": ln})  # fmt: skip
    metrics: dict[str, list] = {c: [] for c in METRIC_COLUMNS}
    if "body" in a:
        Y = a["body"]
        px, py = segment_points(Y[..., 2:26], Y[..., 0], Y[..., 1])
        px, py = np.asarray(px), np.asarray(py)
        coords["segment"] = ("segment", np.arange(1, 25))
        data["x"] = (
            ("variant", "time", "segment"),
            px,
            {**_BODY_UNITS, "long_name": "body point x"},
        )
        data["y"] = (
            ("variant", "time", "segment"),
            py,
            {**_BODY_UNITS, "long_name": "body point y"},
        )
        data["phi"] = (("variant", "time", "segment"), Y[..., 2:26],
                       {"units": "rad", "long_name": "segment angle"})  # fmt: skip
        data["body_state"] = (
            ("variant", "time", "body_variable"),
            Y,
            {"long_name": "body state (x1, y1, 24 angles, their 26 velocities)"},
        )
        for i in range(N):
            one = xr.Dataset(
                {"x": (("time", "segment"), px[i]), "y": (("time", "segment"), py[i])},
                coords={"time": t},
            )
            row = measure(one if result.status[i] == "success" else xr.Dataset())
            for c in METRIC_COLUMNS:
                metrics[c].append(row[c])
        for c in METRIC_COLUMNS:
            vals = np.array(metrics[c], dtype=str if c == "direction" else float)
            data[c] = ("variant", vals, _METRIC_ATTRS.get(c, {}))
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "title": "modworm ensemble (batched closed-loop runs)",
            "kind": "ensemble",
            "n_variants": N,
            "batch_size": result.batch_size,
            "n_batches": result.n_batches,
            "engine_wall_s": result.wall_s,
            "compile_s": result.compile_s,
            **{f"memory_{k}": int(v) for k, v in result.memory.items()},
        },
    )


_METRIC_ATTRS = {
    "mean_speed_bl_s": {"units": "body lengths/s", "long_name": "mean signed speed (forward > 0)"},
    "mean_speed_um_s": {"units": "um/s", "long_name": "mean signed speed (forward > 0)"},
    "distance_bl": {"units": "body lengths", "long_name": "signed distance along the heading"},
    "net_displacement_bl": {
        "units": "body lengths",
        "long_name": "net centre-of-mass displacement",
    },
    "backward_bouts": {"long_name": "backward bouts of at least 1 s in the window"},
    "backward_s": {"units": "s", "long_name": "time in backward bouts of at least 1 s"},
    "t0_s": {"units": "s", "long_name": "start of the metrics' window"},
    "t1_s": {"units": "s", "long_name": "end of the metrics' window"},
}


def member(ds: xr.Dataset, i: int) -> xr.Dataset:
    """Variant ``i`` of an ensemble result as a single-run Dataset (dims ``time``, …),
    with the smoothed midline, for the plots and analyses of one run."""
    from modworm.body import midline

    if "variant" not in ds.dims:
        raise ModwormError("member: not an ensemble result (it has no `variant` dimension).")
    n = ds.sizes["variant"]
    if not isinstance(i, int | np.integer) or not -n <= i < n:
        raise ModwormError(f"member: variant index must be an integer in [0, {n}); got {i!r}.")
    one = ds.isel(variant=int(i))
    per = [k for k, c in one.coords.items() if c.dims == ()]
    attrs = {**ds.attrs, "title": "modworm closed-loop simulation (ensemble member)"}
    for k in per:
        v = one.coords[k].values
        attrs[f"variant_{k}" if k != "status" else "status"] = v.item() if v.shape == () else v
    metric = [k for k, v in one.data_vars.items() if v.dims == ()]
    for k in metric:
        attrs[k] = one[k].values.item()
    one = one.drop_vars(per + metric)
    if "x" in one:
        mx, my = midline(one["x"].values, one["y"].values)
        one = one.assign_coords(midline_point=("midline_point", np.arange(np.shape(mx)[1])))
        one["midline_x"] = (("time", "midline_point"), np.asarray(mx),
                            {**_BODY_UNITS, "long_name": "smoothed midline x"})  # fmt: skip
        one["midline_y"] = (("time", "midline_point"), np.asarray(my),
                            {**_BODY_UNITS, "long_name": "smoothed midline y"})  # fmt: skip
    one.attrs = attrs
    return one


# ============================================================================ surveys
def run_variants(
    variants: Sequence[Variant],
    *,
    traces: bool = False,
    batch_size: int | None = None,
    backend: str = "local-batched",
) -> Iterator[tuple[Variant, Any]]:
    """Run survey variants of one structure as one ensemble; yield ``(variant,
    Outcome)`` with the rows :func:`modworm.experiments.measure.run_variant` makes (the
    ``batch`` hook of :class:`~modworm.experiments.backends.LocalBackend`).

    Failures of the whole batch (e.g. variants that do not share a structure) are
    rows with ``status = "error"``; a variant that blew up has ``status = "blowup"``.
    """

    from modworm.experiments.measure import Outcome, measure, result_row

    variants = list(variants)
    t_start = time.time()
    t0 = time.perf_counter()
    try:
        ds = Ensemble(variants[0].spec, variants).run(
            outputs=("V", "s", "Vth", "V_E", "muscle_force", "body") if traces else DEFAULT_OUTPUTS,
            batch_size=batch_size,
        )
        error = ""
    except Exception as e:  # noqa: BLE001 - a survey records every failure as a row
        ds, error = None, f"{type(e).__name__}: {e}"
    wall = (time.perf_counter() - t0) / max(len(variants), 1)
    empty = measure(xr.Dataset())
    for i, v in enumerate(variants):
        if ds is None:
            status, err, metrics, one = "error", error, empty, None
        else:
            st = str(ds.status.values[i])
            status = "ok" if st == "success" else "blowup"
            err = "" if status == "ok" else st
            metrics = {c: ds[c].values[i].item() for c in empty} if "x" in ds else empty
            one = member(ds, i) if traces and status == "ok" else None
        row = result_row(
            v, metrics, wall_s=wall, status=status, error=err, t_start=t_start, backend=backend
        )
        yield v, Outcome(row, one)


def save_ensemble(ds: xr.Dataset, path: str | Path) -> Path:
    """Write an ensemble result to NetCDF (atomically)."""
    from modworm.engine import save_dataset

    return save_dataset(ds, path)
