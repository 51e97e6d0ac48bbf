"""Run specifications: one description of a run, read from TOML, flags or Python.

A :class:`RunSpec` is a tree of frozen dataclasses. Unset values are ``None`` and mean
"the default"; :meth:`RunSpec.resolve` fills every default in, giving the fully
resolved spec that each result file stores (``attrs["spec"]``) so that it can be run
again. The format, every key and a full example are in ``docs/experiments.md``.

Examples
--------
>>> spec = RunSpec.from_toml_text('''
... kind = "closed-loop"
... duration_s = 10.0
... [[stimulus]]
... protocol = "constant"
... neurons = ["PLML", "PLMR"]
... amplitude_pA = 700.0
... ''')
>>> spec.with_overrides({"model.feedback.delay_s": 0.5}).model.feedback.delay_s
0.5
"""

from __future__ import annotations

import dataclasses
import inspect
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, ClassVar

from modworm._errors import ModwormError
from modworm._names import CONNECTOMES, DEFAULT_CONNECTOME, DEFAULT_MUSCLE_MAP, MUSCLE_MAPS
from modworm.experiments._kinds import (
    FilePath,
    PathTable,
    Scalars,
    Strings,
)
from modworm.experiments._outputs import PLOTS
from modworm.experiments._spec_events import EventSpec, check_events, event
from modworm.experiments._spec_model import (
    AblationSpec,
    BodySpec,
    ConnectionSpec,
    EnvironmentSpec,
    FeedbackSpec,
    ModelSpec,
    _feedback_defaults,
    _fluid_defaults,
    _material_defaults,
    _module_defaults,
    _neural_defaults,
    _variation_connectome,
)
from modworm.experiments._spec_stimulus import (
    PROTOCOLS,
    ConstantSpec,
    OffRampSpec,
    PeriodicSpec,
    PulseSpec,
    SampledSpec,
    SmoothStepSpec,
    TouchSpec,
    _Protocol,
    _protocol,
)
from modworm.experiments._toml import dumps
from modworm.experiments._validate import (
    BASE_DIR,
    SEED_LIMIT,
    Choice,
    Integer,
    Integers,
    Number,
    Section,
    SpecError,
    Text,
    join,
    spec_error,
    spec_field,
)
from modworm.experiments.overrides import set_key

__all__ = [
    "DEFAULT_DT_S",
    "DEFAULT_DURATION_S",
    "KINDS",
    "PROTOCOLS",
    "AblationSpec",
    "BodySpec",
    "ConnectionSpec",
    "ConstantSpec",
    "EnsembleSpec",
    "EnvironmentSpec",
    "FeedbackSpec",
    "InitialSpec",
    "InverseSpec",
    "MetaSpec",
    "ModelSpec",
    "OffRampSpec",
    "OutputSpec",
    "PeriodicSpec",
    "PulseSpec",
    "RunSpec",
    "SampledSpec",
    "SmoothStepSpec",
    "SweepSpec",
    "TouchSpec",
]

#: The run kinds: the closed loop (docs/equations.md §6), the nervous system alone (§2) and
#: inverse integration of a travelling force wave (§7, Fig. 2).
KINDS: tuple[str, ...] = ("closed-loop", "neural", "inverse")

#: Default simulated time per kind (s): the reference closed-loop runs are 14 s, the
#: neural-only command's default 5 s, the wave runs of Fig. 2 8 s.
DEFAULT_DURATION_S: dict[str, float] = {"closed-loop": 14.0, "neural": 5.0, "inverse": 8.0}

#: Default grid step (s), the paper's and the reference implementation's.
DEFAULT_DT_S = 0.01

#: The attribute that marks a spec :meth:`RunSpec.resolve` returned (resolved already).
_RESOLVED = "_is_resolved"


@dataclasses.dataclass(frozen=True, kw_only=True)
class InitialSpec(Section):
    """``[initial]``: initial states from files (default: a random neural state from the
    seed and the body at rest, one sine period)."""

    KEY: ClassVar[str] = "initial"
    neural: str | None = spec_field(
        FilePath((".npz",), "initial-state file"), doc="arrays neurons, V0, s0"
    )
    body: str | None = spec_field(
        FilePath((".npz",), "body initial-state file"), doc="array body0 (52)"
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class InverseSpec(Section):
    """``[inverse]``: the travelling force wave of inverse integration (docs/equations.md §7)."""

    KEY: ClassVar[str] = "inverse"
    direction: str | None = spec_field(Choice(("forward", "backward")))
    period_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="2.0"))
    wavelength_body: float | None = spec_field(Number("body lengths", minimum=0.0, exclusive=True))
    amplitude: float | None = spec_field(Number("body force units", minimum=0.0, example="6000"))
    turn_bias: float | None = spec_field(Number("units of amplitude", example="0.5"))
    on: str | None = spec_field(Choice(("nervous-system", "body")))


@dataclasses.dataclass(frozen=True, kw_only=True)
class OutputSpec(Section):
    """``[output]``: what a run writes."""

    KEY: ClassVar[str] = "output"
    file: str | None = spec_field(FilePath((".nc",), "result file"))
    video: str | None = spec_field(FilePath((".mp4", ".gif"), "video file"))
    plots: tuple[tuple[str, str], ...] = spec_field(
        PathTable(tuple(PLOTS), (".png", ".pdf", ".svg")), default=()
    )
    #: keep every k-th grid step in the result (default 1: all); the run still steps at dt
    save_every: int | None = spec_field(Integer(minimum=1))

    def to_dict(self) -> dict:
        d = super().to_dict()
        if not self.plots:
            d.pop("plots", None)
        return d


@dataclasses.dataclass(frozen=True, kw_only=True)
class SweepSpec(Section):
    """``[[meta.sweep]]``: documented values of one key for a parameter study
    (``modworm survey grid NAME`` without ``--vary`` runs them;
    ``modworm run NAME --set KEY=VALUE`` runs one point)."""

    KEY: ClassVar[str] = "meta.sweep[]"
    key: str | None = spec_field(Text('"model.feedback.delay_s"'))
    values: tuple[Any, ...] | None = spec_field(Scalars())
    note: str | None = spec_field(Text())

    def check(self, key):
        for name in ("key", "values"):
            if getattr(self, name) is None:
                raise spec_error(join(key, name), "is required")


def _sweep(item, key):
    return item if isinstance(item, SweepSpec) else SweepSpec.from_dict(item, key)


@dataclasses.dataclass(frozen=True, kw_only=True)
class EnsembleSpec(Section):
    """``[meta.ensemble]``: the trial-to-trial variation a figure used
    (``modworm ensemble NAME`` without variation flags runs these trials)."""

    KEY: ClassVar[str] = "meta.ensemble"
    trials: int | None = spec_field(Integer(minimum=1))
    noise_relative: float | None = spec_field(Number("", minimum=0.0, example="0.1"))
    applies_to: tuple[str, ...] | None = spec_field(Strings())
    note: str | None = spec_field(Text())


@dataclasses.dataclass(frozen=True, kw_only=True)
class MetaSpec(Section):
    """``[meta]``: a name and where the protocol comes from (does not change the run)."""

    KEY: ClassVar[str] = "meta"
    name: str | None = spec_field(Text('"my-run"'))
    description: str | None = spec_field(Text())
    source: str | None = spec_field(Text('"Fig. 6A"'))
    notes: tuple[str, ...] | None = spec_field(Strings())
    sweep: tuple[SweepSpec, ...] = spec_field(("list", _sweep), default=())
    ensemble: EnsembleSpec = spec_field(EnsembleSpec, default=EnsembleSpec())


# ============================================================================ RunSpec
@dataclasses.dataclass(frozen=True, kw_only=True)
class RunSpec(Section):
    """A run: kind, time grid, seeds, model, stimulus, initial state, outputs.

    Build one with :meth:`from_toml`, :meth:`from_toml_text` or :meth:`from_dict` (all
    validated: a :class:`SpecError` names the offending key, the allowed values and the
    fix) or take a scenario (:func:`modworm.experiments.scenario`). Change one with
    :meth:`with_overrides`. :meth:`resolve` fills in every default; :meth:`build` makes
    the model, stimulus and initial state (:mod:`modworm.experiments.build`);
    :func:`modworm.experiments.run` runs it.

    Attributes
    ----------
    kind:
        ``"closed-loop"`` (default), ``"neural"`` (the nervous system alone) or
        ``"inverse"`` (inverse integration of ``[inverse]``'s force wave).
    duration_s, dt_s:
        Simulated time and grid step (s); defaults :data:`DEFAULT_DURATION_S` per kind
        and 0.01 s.
    seeds:
        Seeds of the random initial neural state; a run takes one (default ``(0,)``);
        an ensemble over seeds varies it (``seed_variants``).
    model, stimulus, initial, inverse, output, meta:
        The sections (``stimulus`` is a tuple of protocols, summed).
    events:
        Timed changes of a closed loop (``[[events]]``: ablate, restore, fluid,
        feedback at ``time_s``); the run is then made of segments (docs/experiments.md).
    """

    kind: str | None = spec_field(Choice(KINDS, aliases={"closed_loop": "closed-loop"}))
    duration_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="14.0"))
    dt_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="0.01"))
    seeds: tuple[int, ...] | None = spec_field(
        Integers(minimum=0, below=SEED_LIMIT, below_text="2**63")  # TOML integers: 64-bit
    )
    meta: MetaSpec = spec_field(MetaSpec, default=MetaSpec())
    model: ModelSpec = spec_field(ModelSpec, default=ModelSpec())
    stimulus: tuple[_Protocol, ...] = spec_field(("list", _protocol), default=())
    initial: InitialSpec = spec_field(InitialSpec, default=InitialSpec())
    inverse: InverseSpec = spec_field(InverseSpec, default=InverseSpec())
    output: OutputSpec = spec_field(OutputSpec, default=OutputSpec())
    events: tuple[EventSpec, ...] = spec_field(("list", event), default=())

    # ------------------------------------------------------------------ checks
    def check(self, key: str = "") -> None:
        kind = self.kind or "closed-loop"
        check_events(self.events, kind)
        if kind == "neural":
            m = self.model
            for name in ("muscle_map", "muscles"):
                if getattr(m, name) is not None:
                    raise _not_for_kind(f"model.{name}", kind)
            if m.muscle:
                raise _not_for_kind("model.muscle", kind)
            for name in ("environment", "body", "feedback"):
                if not getattr(m, name).is_empty():
                    raise _not_for_kind(f"model.{name}", kind)
            if self.initial.body is not None:
                raise _not_for_kind("initial.body", kind)
            if self.output.video is not None:
                raise _not_for_kind("output.video", kind)
        if kind != "inverse" and not self.inverse.is_empty():
            raise spec_error(
                "inverse",
                f"applies only to kind = 'inverse'; this spec has kind = {kind!r}",
                fix='remove the [inverse] section or set kind = "inverse"',
            )
        if kind == "inverse":
            if (self.model.muscles or "static") != "static":
                raise spec_error(
                    "model.muscles",
                    "inverse integration needs the static muscle module (the calcium module "
                    "has no inverse activation)",
                    got=self.model.muscles,
                    fix='write model.muscles = "static" or leave it out',
                )
            if self.inverse.on == "body" and self.stimulus:
                raise spec_error(
                    "stimulus",
                    "does not apply with inverse.on = 'body' (the wave drives the body alone, "
                    "without a nervous system)",
                    fix='remove the [[stimulus]] tables or set inverse.on = "nervous-system"',
                )
        if self.dt_s is not None and self.duration_s is not None and self.dt_s > self.duration_s:
            raise spec_error(
                "dt_s",
                f"is longer than the run (duration_s = {self.duration_s!r})",
                got=self.dt_s,
                fix="use a smaller dt_s (default 0.01) or a longer duration_s",
            )

    # ------------------------------------------------------------------ reading
    @classmethod
    def from_dict(cls, data: Any, key: str | None = None, *, base_dir: Any = None) -> RunSpec:
        """A validated spec from a dict of TOML values (e.g. ``tomllib.loads(text)``).

        Relative paths are read against ``base_dir`` when given (else kept as written,
        relative to the working folder).
        """
        token = BASE_DIR.set(Path(base_dir) if base_dir is not None else None)
        try:
            return super().from_dict(data, "" if key is None else key)
        finally:
            BASE_DIR.reset(token)

    @classmethod
    def from_toml_text(cls, text: str, *, base_dir: Any = None, source: str = "") -> RunSpec:
        """A validated spec from TOML text."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            where = f" {source!r}" if source else ""
            raise ModwormError(f"run spec{where} is not valid TOML: {e}.") from None
        return cls.from_dict(data, base_dir=base_dir)

    @classmethod
    def from_toml(cls, path: str | Path) -> RunSpec:
        """A validated spec from a TOML file; its relative paths are read against the
        file's folder."""
        p = Path(path)
        if not p.exists():
            raise ModwormError(f"run spec file {str(p)!r} does not exist; check the path.")
        return cls.from_toml_text(
            p.read_text(encoding="utf-8"), base_dir=p.resolve().parent, source=str(p)
        )

    # ------------------------------------------------------------------ writing
    def to_dict(self) -> dict:
        """The set values as TOML types: ``from_dict(spec.to_dict()) == spec``."""
        return super().to_dict()

    def to_toml(self) -> str:
        """TOML text: ``RunSpec.from_toml_text(spec.to_toml()) == spec``."""
        return dumps(self.to_dict())

    # ------------------------------------------------------------------ changing
    def with_overrides(self, overrides: Mapping[str, Any] | Iterable[tuple[str, Any]]) -> RunSpec:
        """A copy with dotted keys set (``{"model.feedback.delay_s": 0.5}``), validated.

        Keys are those of the TOML file; list items are addressed as ``stimulus[0]``
        (or ``stimulus.0``); ``stimulus[N]`` with N the current length appends a table.
        """
        items = overrides.items() if isinstance(overrides, Mapping) else overrides
        data = self.to_dict()
        for k, v in items:
            data = set_key(data, k, v)
        return RunSpec.from_dict(data)

    def with_kind(self, kind: str) -> RunSpec:
        """A copy of another kind; switching to ``"neural"`` drops what the nervous system
        alone does not have (muscles, body, environment, feedback, body state, video)."""
        kind = Choice(KINDS).convert(kind, "kind")
        data = self.to_dict()
        data["kind"] = kind
        if kind == "neural":
            m = data.get("model", {})
            for k in ("muscle_map", "muscles", "muscle", "environment", "body", "feedback"):
                m.pop(k, None)
            data.get("initial", {}).pop("body", None)
            data.get("output", {}).pop("video", None)
        if kind != "inverse":
            data.pop("inverse", None)
        return RunSpec.from_dict(data)

    def with_seed(self, seed: int) -> RunSpec:
        """A copy with a single seed."""
        return self.with_overrides({"seeds": [seed]})

    # ------------------------------------------------------------------ resolving
    @property
    def resolved_kind(self) -> str:
        return self.kind or "closed-loop"

    def resolve(self) -> RunSpec:
        """The fully resolved spec: every default filled in (paths made absolute).

        What a result stores and what :func:`~modworm.experiments.rerun` runs; it does
        not depend on later changes of modworm's defaults. ``resolve`` is idempotent, and
        free on a spec it returned (marked ``_is_resolved``): a run resolves its spec once
        and builds from that.
        """
        if self.__dict__.get(_RESOLVED, False):
            return self
        kind = self.resolved_kind
        m = self.model
        changes: dict[str, Any] = {
            "connectome": _abs(m.connectome or _variation_connectome(m) or DEFAULT_CONNECTOME),
            "neural": _filled(m.neural, _neural_defaults()),
            "ablate": AblationSpec(
                neurons=m.ablate.neurons,
                connections=tuple(
                    dataclasses.replace(c, kind=c.kind or "both") for c in m.ablate.connections
                ),
            ),
        }
        if kind != "neural":
            muscles = m.muscles or "static"
            fluid = m.environment.fluid or "agar"
            preset = _fluid_defaults(fluid)
            env = m.environment
            changes.update(
                muscle_map=_abs(m.muscle_map or DEFAULT_MUSCLE_MAP),
                muscles=muscles,
                muscle=_filled(m.muscle, _module_defaults(muscles)),
                environment=EnvironmentSpec(
                    fluid=fluid,
                    **{
                        k: getattr(env, k) if getattr(env, k) is not None else preset[k]
                        for k in ("density_bu", "viscosity_bu", "drag_coefficient_normal_dimless")
                    },
                ),
                body=BodySpec(
                    **{
                        k: getattr(m.body, k) if getattr(m.body, k) is not None else v
                        for k, v in _material_defaults().items()
                    }
                ),
                feedback=FeedbackSpec(
                    **{
                        k: getattr(m.feedback, k) if getattr(m.feedback, k) is not None else v
                        for k, v in _feedback_defaults().items()
                    }
                ),
            )
        inverse = self.inverse
        if kind == "inverse":
            inverse = InverseSpec(
                **{
                    k: getattr(inverse, k) if getattr(inverse, k) is not None else v
                    for k, v in _inverse_defaults().items()
                }
            )
        stimulus = tuple(
            dataclasses.replace(p.resolved(), file=_abs(p.file))
            if isinstance(p, SampledSpec)
            else p.resolved()
            for p in self.stimulus
        )
        initial = InitialSpec(neural=_abs(self.initial.neural), body=_abs(self.initial.body))
        resolved = RunSpec(
            kind=kind,
            duration_s=self.duration_s if self.duration_s is not None else DEFAULT_DURATION_S[kind],
            dt_s=self.dt_s if self.dt_s is not None else DEFAULT_DT_S,
            seeds=self.seeds if self.seeds is not None else (0,),
            meta=self.meta,
            model=dataclasses.replace(m, **changes),
            stimulus=stimulus,
            initial=initial,
            inverse=inverse,
            output=self.output,
            events=self.events,
        )
        object.__setattr__(resolved, _RESOLVED, True)  # not a field: equality ignores it
        return resolved

    # ------------------------------------------------------------------ building
    def build(self):
        """``(model, stimulus, initial)``: a :class:`~modworm.model.WormModel` (or, for
        kind ``"neural"``, a :class:`~modworm.neural.NervousSystem`), the summed stimulus
        (or ``None``) and a dict of initial states (``V0``, ``s0``, ``body0``):
        :func:`modworm.experiments.build.build`."""
        from modworm.experiments.build import build  # heavy: the model's modules (JAX)

        return build(self)


def _not_for_kind(key: str, kind: str) -> SpecError:
    return spec_error(
        key,
        f"does not apply to kind = {kind!r} (the nervous system alone has no muscles, body, "
        "fluid or feedback)",
        fix=f'remove it, or set kind = "closed-loop" (on the command line, --kind {kind} '
        "drops it for you)",
    )


def _abs(path: str | None) -> str | None:
    """A file path made absolute; dataset names pass unchanged."""
    if path is None:
        return None
    if path in CONNECTOMES or path in MUSCLE_MAPS:
        return path
    return str(Path(path).expanduser().resolve())


def _filled(overrides: tuple[tuple[str, Any], ...], defaults: dict[str, Any]):
    given = dict(overrides)
    out = []
    for k, v in defaults.items():
        v = given.get(k, v)
        if v is None and k == "resting_activity_decimals":
            v = "exact"
        out.append((k, v))
    return tuple(out)


def _inverse_defaults() -> dict[str, Any]:
    # heavy: the engine and the feedback (JAX), loaded when an inverse spec is resolved
    from modworm.engine import inverse_integration
    from modworm.feedback import WAVE_AMPLITUDE  # heavy: as above

    sig = inspect.signature(inverse_integration).parameters
    return {
        "direction": str(sig["direction"].default),
        "period_s": float(sig["period_s"].default),
        "wavelength_body": float(sig["wavelength_body"].default),
        "amplitude": float(WAVE_AMPLITUDE),
        "turn_bias": float(sig["turn_bias"].default),
        "on": str(sig["on"].default).replace("_", "-"),
    }
