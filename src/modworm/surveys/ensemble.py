"""Ensembles: N variants of one run, simulated as one vectorised JAX computation.

An :class:`Ensemble` is a base run spec and a list of
:class:`~modworm.surveys.variants.Variant` (the variant type of the surveys: a
resolved spec plus optional noise on the built model). Every variant is built, its
noise applied, and all of them run together through
:func:`modworm.engine.batch.simulate_batch` — the single run's scan under ``jax.vmap``,
chunked over the variants to fit a memory budget. :meth:`Ensemble.run` returns one
``xarray.Dataset`` with a ``variant`` dimension and per-variant metrics (mean signed
speed, direction, distances; :func:`modworm.surveys.measure.measure`), assembled by
:mod:`modworm.surveys.ensemble_dataset`.

Variants of one ensemble may differ in anything that is an array of the model — the
initial state (seeds), connection weights (±x % noise; ablations, which are 0/1 masks
on the weights), neural parameters, stimulus amplitudes, fluid parameters, feedback
gain, muscle and body parameters — but not in the static structure (run kind, time
grid, connectome's neuron list, module types, feedback delay and start): those need
another compiled program, i.e. another ensemble (a survey groups them for you).

The builders of variant lists are in :mod:`modworm.surveys.variant_lists`.
"""

from __future__ import annotations

import collections
import json
import logging
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from modworm import __version__
from modworm._errors import ModwormError
from modworm.body import initial_state
from modworm.engine import load_initial_state, save_dataset
from modworm.engine._grid import random_initial_state
from modworm.engine.batch import DEFAULT_MEMORY_BUDGET_BYTES, simulate_batch
from modworm.experiments.build import at_key, build_nervous_system, build_stimulus, build_worm
from modworm.experiments.spec import RunSpec
from modworm.io import load_npz
from modworm.surveys.ensemble_dataset import ensemble_dataset, member
from modworm.surveys.measure import Outcome, measure, result_row
from modworm.surveys.variant_lists import _base_spec, _count, seed_variants
from modworm.surveys.variants import Variant

__all__ = ["DEFAULT_OUTPUTS", "Ensemble", "run_ensemble", "run_variants", "save_ensemble"]

log = logging.getLogger(__name__)

#: The outputs an ensemble keeps by default: enough for the metrics and trajectories
#: (the neural traces of N variants are large: 4 × 279 values per step and variant).
DEFAULT_OUTPUTS = ("muscle_force", "body")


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
        A list of :class:`~modworm.surveys.variants.Variant` (from the builders of
        this module or a survey), or a number N (:func:`seed_variants`: N seeds), or
        ``None`` (one variant per seed of the base spec).

    Examples
    --------
    >>> from modworm.surveys import Ensemble, noise_variants   # doctest: +SKIP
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
                    f"variants[{k}] must be a modworm.surveys.Variant; got "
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


# ============================================================================ surveys
def run_variants(
    variants: Sequence[Variant],
    *,
    traces: bool = False,
    batch_size: int | None = None,
    backend: str = "local-batched",
) -> Iterator[tuple[Variant, Any]]:
    """Run survey variants of one structure as one ensemble; yield ``(variant,
    Outcome)`` with the rows :func:`modworm.surveys.measure.run_variant` makes (the
    ``batch`` hook of :class:`~modworm.surveys.backends.LocalBackend`).

    Failures of the whole batch (e.g. variants that do not share a structure) are
    rows with ``status = "error"``; a variant that blew up has ``status = "blowup"``.
    """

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
    return save_dataset(ds, path)
