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
from modworm.data._sources import CONNECTOMES, DEFAULT_CONNECTOME
from modworm.experiments._validate import (
    BASE_DIR,
    SEED_LIMIT,
    Bool,
    ChannelParameters,
    Choice,
    Choices,
    FilePath,
    Integer,
    Integers,
    NameOrFile,
    Names,
    Number,
    Numbers,
    Parameters,
    PathTable,
    Scalars,
    Section,
    SpecError,
    Strings,
    Text,
    join,
    spec_error,
    spec_field,
    unknown_key,
)
from modworm.muscle._named import DEFAULT_MUSCLE_MAP, MUSCLE_MAPS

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

#: The run kinds: the closed loop (MODEL.md §6), the nervous system alone (§2) and
#: inverse integration of a travelling force wave (§7, Fig. 2).
KINDS: tuple[str, ...] = ("closed-loop", "neural", "inverse")

#: Default simulated time per kind (s): the reference closed-loop runs are 14 s, the
#: neural-only command's default 5 s, the wave runs of Fig. 2 8 s.
DEFAULT_DURATION_S: dict[str, float] = {"closed-loop": 14.0, "neural": 5.0, "inverse": 8.0}

#: Default grid step (s), the paper's and the reference implementation's.
DEFAULT_DT_S = 0.01

_TOUCH_PRESETS = ("gentle-posterior", "gentle-anterior", "harsh-posterior", "harsh-anterior")
_PLOTS = ("raster", "trajectory", "kymograph", "muscles", "filmstrip")


# ============================================================================ stimulus
class _Protocol(Section):
    """One stimulation protocol of ``[[stimulus]]`` (a list: the parts are summed)."""

    KEY: ClassVar[str] = "stimulus[]"
    PROTOCOL: ClassVar[str] = ""
    #: Parameters with a default (filled in by ``resolve``).
    DEFAULTS: ClassVar[dict[str, Any]] = {}

    def check(self, key: str) -> None:
        missing = [
            f.name
            for f in dataclasses.fields(self)
            if getattr(self, f.name) is None
            and f.name not in self.DEFAULTS
            and f.name not in self.OPTIONAL
        ]
        if missing:
            raise spec_error(
                join(key, missing[0]),
                f"is required by protocol {self.PROTOCOL!r}",
                fix=f"add {missing[0]} = ... to this [[stimulus]] table "
                f"(its keys: {', '.join(f.name for f in dataclasses.fields(self))})",
            )
        self.check_values(key)

    OPTIONAL: ClassVar[tuple[str, ...]] = ()

    def check_values(self, key: str) -> None:
        """Build the protocol once, so that its own checks run with the key named."""
        try:
            self.build()
        except SpecError:
            raise
        except ModwormError as e:
            raise SpecError(key, f"spec key `{key}` (protocol {self.PROTOCOL!r}): {e}") from None

    def to_dict(self) -> dict:
        return {"protocol": self.PROTOCOL, **super().to_dict()}

    def resolved(self) -> _Protocol:
        fill = {k: v for k, v in self.DEFAULTS.items() if getattr(self, k) is None}
        return dataclasses.replace(self, **fill)

    def build(self):  # pragma: no cover - abstract
        raise NotImplementedError


def _amp(value):
    return value if not isinstance(value, tuple) else list(value)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ConstantSpec(_Protocol):
    """``protocol = "constant"``: :class:`~modworm.stimulus.Constant`, ``I = A``."""

    PROTOCOL: ClassVar[str] = "constant"
    neurons: tuple[str, ...] | None = spec_field(Names(), doc="stimulated neurons")
    amplitude_pA: float | tuple[float, ...] | None = spec_field(
        Numbers("pA", example="700.0"), doc="current A, one value or one per neuron"
    )

    def build(self):
        from modworm.stimulus import Constant

        return Constant(self.neurons, amplitude_pA=_amp(self.amplitude_pA))


@dataclasses.dataclass(frozen=True, kw_only=True)
class SmoothStepSpec(_Protocol):
    """``protocol = "smooth-step"``: :class:`~modworm.stimulus.SmoothStep` from
    ``before_pA`` to ``after_pA`` at ``t_switch_s`` with time scale ``rate_s``."""

    PROTOCOL: ClassVar[str] = "smooth-step"
    DEFAULTS: ClassVar[dict[str, Any]] = {"before_pA": 0.0}
    neurons: tuple[str, ...] | None = spec_field(Names())
    before_pA: float | tuple[float, ...] | None = spec_field(Numbers("pA", example="0.0"))
    after_pA: float | tuple[float, ...] | None = spec_field(Numbers("pA", example="1500.0"))
    t_switch_s: float | None = spec_field(Number("s", example="1.0"))
    rate_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="0.5"))

    def build(self):
        from modworm.stimulus import SmoothStep

        return SmoothStep(
            self.neurons,
            _amp(self.before_pA if self.before_pA is not None else 0.0),
            _amp(self.after_pA),
            self.t_switch_s,
            self.rate_s,
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class OffRampSpec(_Protocol):
    """``protocol = "off-ramp"``: :class:`~modworm.stimulus.OffRampPulse`, ``A`` at
    t = 0 falling to ``A/2`` at ``t_off_s`` and then to 0 (the touch presets' form)."""

    PROTOCOL: ClassVar[str] = "off-ramp"
    neurons: tuple[str, ...] | None = spec_field(Names())
    amplitude_pA: float | tuple[float, ...] | None = spec_field(Numbers("pA", example="3000.0"))
    t_off_s: float | None = spec_field(Number("s", example="1.23"))
    rate_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="0.29"))

    def build(self):
        from modworm.stimulus import OffRampPulse

        return OffRampPulse(
            self.neurons, _amp(self.amplitude_pA), t_off_s=self.t_off_s, rate_s=self.rate_s
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class PeriodicSpec(_Protocol):
    """``protocol = "periodic"``: :class:`~modworm.stimulus.Periodic`,
    ``A (1 + d sin(2π t / p + φ))``."""

    PROTOCOL: ClassVar[str] = "periodic"
    DEFAULTS: ClassVar[dict[str, Any]] = {"phase_rad": 0.0}
    neurons: tuple[str, ...] | None = spec_field(Names())
    amplitude_pA: float | tuple[float, ...] | None = spec_field(Numbers("pA", example="1500.0"))
    relative_depth: float | tuple[float, ...] | None = spec_field(Numbers("", example="1.0"))
    period_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="2.0"))
    phase_rad: float | tuple[float, ...] | None = spec_field(Numbers("rad", example="0.0"))

    def build(self):
        from modworm.stimulus import Periodic

        r = self.resolved()
        return Periodic(
            self.neurons,
            _amp(r.amplitude_pA),
            _amp(r.relative_depth),
            r.period_s,
            _amp(r.phase_rad),
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class PulseSpec(_Protocol):
    """``protocol = "pulse"``: :class:`~modworm.stimulus.Pulse`, rectangular pulses of
    ``duration_s`` from ``start_s``, repeated every ``period_s`` (optional) at most
    ``n_pulses`` times (optional)."""

    PROTOCOL: ClassVar[str] = "pulse"
    OPTIONAL: ClassVar[tuple[str, ...]] = ("period_s", "n_pulses")
    neurons: tuple[str, ...] | None = spec_field(Names())
    amplitude_pA: float | tuple[float, ...] | None = spec_field(Numbers("pA", example="2700.0"))
    start_s: float | None = spec_field(Number("s", example="6.0"))
    duration_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="2.0"))
    period_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="6.0"))
    n_pulses: int | None = spec_field(Integer(minimum=1))

    def build(self):
        from modworm.stimulus import Pulse

        return Pulse(
            self.neurons,
            _amp(self.amplitude_pA),
            self.start_s,
            self.duration_s,
            period_s=self.period_s,
            n_pulses=self.n_pulses,
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class SampledSpec(_Protocol):
    """``protocol = "sampled"``: :meth:`Sampled.from_npz <modworm.stimulus.Sampled.from_npz>`
    of a stimulus file (arrays ``neurons``, ``current`` (T × k, pA), ``dt`` (s))."""

    PROTOCOL: ClassVar[str] = "sampled"
    file: str | None = spec_field(FilePath((".npz",), "stimulus file"))

    def check_values(self, key: str) -> None:  # the file is read at build
        return None

    def build(self):
        from modworm.stimulus import Sampled

        return Sampled.from_npz(self.file)


@dataclasses.dataclass(frozen=True, kw_only=True)
class TouchSpec(_Protocol):
    """``protocol = "touch"``: a touch preset (:func:`modworm.stimulus.preset`), an
    off-ramp pulse into the touch neurons (MODEL.md §3)."""

    PROTOCOL: ClassVar[str] = "touch"
    preset: str | None = spec_field(
        Choice(_TOUCH_PRESETS, aliases={f"{p}-touch": p for p in _TOUCH_PRESETS})
    )

    def build(self):
        from modworm.stimulus import preset

        return preset(self.preset)


#: The protocols of ``[[stimulus]]`` by name.
PROTOCOLS: dict[str, type[_Protocol]] = {
    c.PROTOCOL: c
    for c in (
        ConstantSpec,
        SmoothStepSpec,
        OffRampSpec,
        PeriodicSpec,
        PulseSpec,
        SampledSpec,
        TouchSpec,
    )
}
_PROTOCOL_CHOICE = Choice(tuple(PROTOCOLS), aliases={"preset": "touch", "step": "smooth-step"})


def _protocol(item: Any, key: str) -> _Protocol:
    if isinstance(item, _Protocol):
        return item
    if not isinstance(item, Mapping):
        raise spec_error(key, "must be a table with a `protocol` key", got=item)
    if "protocol" not in item:
        raise spec_error(
            join(key, "protocol"),
            "is missing",
            allowed=", ".join(repr(p) for p in PROTOCOLS),
            fix=f'add protocol = "constant" (or another) to {key}',
        )
    name = _PROTOCOL_CHOICE.convert(item["protocol"], join(key, "protocol"))
    rest = {k: v for k, v in item.items() if k != "protocol"}
    return PROTOCOLS[name].from_dict(rest, key)


# ============================================================================ model
@dataclasses.dataclass(frozen=True, kw_only=True)
class ConnectionSpec(Section):
    """One connection to remove: the synapse ``pre → post`` and/or their gap junction."""

    KEY: ClassVar[str] = "model.ablate.connections[]"
    pre: str | None = spec_field(Text('"RIVL"'))
    post: str | None = spec_field(Text('"SMDVL"'))
    kind: str | None = spec_field(Choice(("both", "syn", "gap")))

    def check(self, key):
        for name in ("pre", "post"):
            if getattr(self, name) is None:
                raise spec_error(join(key, name), "is required", fix=f'add {name} = "NAME"')


def _connection(item, key):
    return item if isinstance(item, ConnectionSpec) else ConnectionSpec.from_dict(item, key)


@dataclasses.dataclass(frozen=True, kw_only=True)
class AblationSpec(Section):
    """``[model.ablate]``: neurons whose every connection is removed, and single
    connections (MODEL.md §2, ablation)."""

    KEY: ClassVar[str] = "model.ablate"
    neurons: tuple[str, ...] = spec_field(Names(allow_empty=True), default=())
    connections: tuple[ConnectionSpec, ...] = spec_field(("list", _connection), default=())

    def to_dict(self) -> dict:
        d = super().to_dict()
        if not self.neurons:
            d.pop("neurons", None)
        return d


@dataclasses.dataclass(frozen=True, kw_only=True)
class EnvironmentSpec(Section):
    """``[model.environment]``: the fluid (MODEL.md §5). ``fluid`` gives the preset values
    of the others unless they are set (model units; agar: density 2, viscosity 0.01
    ≙ 10 mPa·s, C_N 2; water: 1.4, 0.001, 2)."""

    KEY: ClassVar[str] = "model.environment"
    fluid: str | None = spec_field(Choice(("agar", "water")))
    density: float | None = spec_field(Number("model units", minimum=0.0, exclusive=True))
    viscosity: float | None = spec_field(
        Number("model units, 0.01 = 10 mPa s", minimum=0.0, exclusive=True, example="0.01")
    )
    drag_coefficient_normal_dimless: float | None = spec_field(Number("", minimum=0.0))


@dataclasses.dataclass(frozen=True, kw_only=True)
class BodySpec(Section):
    """``[model.body]``: the rod's material (:class:`~modworm.body.RodMaterial`)."""

    KEY: ClassVar[str] = "model.body"
    density: float | None = spec_field(Number("model units", minimum=0.0, exclusive=True))
    youngs_modulus: float | None = spec_field(
        Number("model units", minimum=0.0, exclusive=True, example="6e5")
    )
    curvature_scaling_dimless: float | None = spec_field(Number(""))
    damping_delta: float | None = spec_field(Number("model units", minimum=0.0))


@dataclasses.dataclass(frozen=True, kw_only=True)
class FeedbackSpec(Section):
    """``[model.feedback]``: proprioception ``V_E = α M⁺ M ΔV(t − t_d)`` from ``start_s``
    (MODEL.md §6)."""

    KEY: ClassVar[str] = "model.feedback"
    enabled: bool | None = spec_field(Bool())
    gain: float | None = spec_field(Number("", example="1.0"))
    delay_s: float | None = spec_field(Number("s", minimum=0.0, example="0.5"))
    start_s: float | None = spec_field(Number("s", minimum=0.0, example="1.18"))


_MUSCLES = ("static", "calcium")


def _module_defaults(name: str) -> dict[str, Any]:
    """Keyword parameters (and defaults) of a muscle module's constructor."""
    from modworm.muscle import CalciumMuscles, StaticMuscles

    cls = {"static": StaticMuscles, "calcium": CalciumMuscles}[name]
    out = {}
    for p in inspect.signature(cls.__init__).parameters.values():
        if p.kind is inspect.Parameter.KEYWORD_ONLY:
            d = p.default
            out[p.name] = tuple(float(x) for x in d) if isinstance(d, tuple) else float(d)
    return out


def _neural_defaults() -> dict[str, Any]:
    from modworm.neural import BASE_PARAMETERS

    return dict(vars(BASE_PARAMETERS))


#: Names of ``[model] variations`` (modworm.variations.registry; a test checks them).
_VARIATION_NAMES = ("static-synapses", "channels", "updated-connectome", "lgc55", "all")


def _variation_connectome(m) -> str | None:
    """The connectome the spec's variations ask for (``None``: none does)."""
    if not m.variations:
        return None
    from modworm.variations import get_variation

    out = None
    for name in m.variations:
        out = get_variation(name).spec_overrides().get("model.connectome", out)
    return out


#: The neuron models of ``[model] channels`` (modworm.neural.channels.PRESETS; a test checks).
_CHANNEL_PRESETS = ("AWA", "AVL")
_CAPACITANCE_KEY = "capacitance_nF"


def _default_capacitance(make) -> float:
    """A channel preset's default capacitance (nF), for the "Fix:" of a message."""
    return float(inspect.signature(make).parameters[_CAPACITANCE_KEY].default)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModelSpec(Section):
    """``[model]``: which data and modules make up the worm, and their parameters."""

    KEY: ClassVar[str] = "model"
    connectome: str | None = spec_field(NameOrFile(CONNECTOMES, "connectome"))
    muscle_map: str | None = spec_field(NameOrFile(MUSCLE_MAPS, "muscle map"))
    muscles: str | None = spec_field(Choice(_MUSCLES))
    neural: tuple[tuple[str, Any], ...] = spec_field(Parameters(), default=())
    muscle: tuple[tuple[str, Any], ...] = spec_field(Parameters(), default=())
    ablate: AblationSpec = spec_field(AblationSpec, default=AblationSpec())
    environment: EnvironmentSpec = spec_field(EnvironmentSpec, default=EnvironmentSpec())
    body: BodySpec = spec_field(BodySpec, default=BodySpec())
    feedback: FeedbackSpec = spec_field(FeedbackSpec, default=FeedbackSpec())
    #: neuron models with non-linear channels (CHANNELS.md), e.g. ``["AWA", "AVL"]``:
    #: each replaces the base equations of its neurons (AWA: AWAL, AWAR; AVL: AVL)
    channels: tuple[str, ...] = spec_field(Choices(_CHANNEL_PRESETS), default=())
    #: parameters of those models by preset, channel (its keyword in AWA()/AVL()) and
    #: field, e.g. ``{"AVL": {"shl1": {"g": 0.0}}, "AWA": {"capacitance_nF": 2e-5}}``
    channel_parameters: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = spec_field(
        ChannelParameters(), default=()
    )
    #: the chemical-synapse module: "graded" (Eq. 4, default) or "static" (s = σ(ΔV), SM §XIV)
    synapse: str | None = spec_field(Choice(("graded", "static")))
    #: named variations of modworm.variations applied in order (docs/variations.md)
    variations: tuple[str, ...] = spec_field(Choices(_VARIATION_NAMES), default=())

    def check(self, key):
        self.neural_parameters(join(key, "neural"))
        self._check_channel_parameters(join(key, "channel_parameters"))
        wanted = _variation_connectome(self)
        if wanted and self.connectome and self.connectome != wanted:
            raise spec_error(
                join(key, "connectome"),
                f"is {self.connectome!r} but model.variations asks for {wanted!r}",
                fix="leave model.connectome out (the variation sets it) or drop the variation",
            )
        chosen = self.muscles or "static"
        allowed = _module_defaults(chosen)
        for name, _ in self.muscle:
            if name not in allowed:
                other = next(
                    (m for m in _MUSCLES if m != chosen and name in _module_defaults(m)), None
                )
                fix = (
                    f'{name} is a parameter of the {other} module: set model.muscles = "{other}"'
                    if other
                    else None
                )
                raise unknown_key(join(join(key, "muscle"), name), name, list(allowed), fix)
        try:
            self.muscle_module(None)
        except ModwormError as e:
            raise SpecError(join(key, "muscle"), f"spec key `{join(key, 'muscle')}`: {e}") from None

    def to_dict(self) -> dict:
        d = super().to_dict()
        for k in ("neural", "muscle", "channels", "channel_parameters", "variations"):
            if not getattr(self, k):
                d.pop(k, None)
        return d

    def _check_channel_parameters(self, key: str) -> None:
        """Names of ``[model.channel_parameters]``: listed presets, their channels, fields."""
        if not self.channel_parameters:
            return
        from modworm.neural.channels import PRESETS, preset_parameter_names

        for preset, entries in self.channel_parameters:
            pk = join(key, preset)
            if preset not in _CHANNEL_PRESETS:
                raise unknown_key(
                    pk,
                    preset,
                    _CHANNEL_PRESETS,
                    "name a preset listed in model.channels (the names are case-sensitive)",
                )
            if preset not in self.channels:
                listed = ", ".join(f'"{c}"' for c in (*self.channels, preset))
                fix = f"add it to model.channels (channels = [{listed}]) or remove [{pk}]"
                if {"channels", "all"} & set(self.variations):
                    fix += (
                        "; the `channels` variation attaches the default presets, so to change "
                        "their parameters list them in model.channels instead of the variation"
                    )
                raise spec_error(
                    pk,
                    f"sets parameters of {preset!r}, which model.channels does not list",
                    fix=fix,
                )
            names = preset_parameter_names(preset)
            for name, value in entries:
                k = join(pk, name)
                if name == _CAPACITANCE_KEY:
                    if isinstance(value, tuple) or value <= 0.0:
                        raise spec_error(
                            k,
                            "must be a number > 0 (the neuron's capacitance, nF)",
                            got=dict(value) if isinstance(value, tuple) else value,
                            fix=f"write e.g. {k} = {_default_capacitance(PRESETS[preset][0])!r}",
                        )
                elif name in names:
                    if not isinstance(value, tuple):
                        raise spec_error(
                            k,
                            "must be a table of the channel's parameters "
                            f"({', '.join(names[name])})",
                            got=value,
                            fix=f"write e.g. {k} = {{ {names[name][0]} = {value!r} }}",
                        )
                    for field, _ in value:
                        if field not in names[name]:
                            raise unknown_key(
                                join(k, field),
                                field,
                                names[name],
                                "name a field of this channel (CHANNELS.md's symbols, "
                                "docs/channels.md)",
                            )
                else:
                    raise unknown_key(
                        k,
                        name,
                        [_CAPACITANCE_KEY, *names],
                        f"name a channel by its keyword in modworm.neural.{preset}() "
                        "(or capacitance_nF)",
                    )

    def channel_parameters_of(self, preset: str) -> dict[str, Any]:
        """``[model.channel_parameters.PRESET]`` as a dict (``{}`` when not set): what
        :func:`modworm.neural.channels.configure_preset` takes."""
        for name, entries in self.channel_parameters:
            if name == preset:
                return {k: (dict(v) if isinstance(v, tuple) else v) for k, v in entries}
        return {}

    def neural_parameters(self, key: str = "model.neural"):
        """:class:`~modworm.neural.NeuralParameters` with the overrides applied."""
        from modworm.neural import BASE_PARAMETERS

        allowed = list(_neural_defaults())
        changes = {}
        for name, value in self.neural:
            if name not in allowed:
                raise unknown_key(join(key, name), name, allowed)
            if name == "resting_activity_decimals" and value == "exact":
                value = None
            elif isinstance(value, str | tuple):
                raise spec_error(
                    join(key, name),
                    "must be a number" + (' (or "exact")' if "decimals" in name else ""),
                    got=value,
                )
            changes[name] = value
        try:
            return dataclasses.replace(BASE_PARAMETERS, **changes)
        except ModwormError as e:
            bad = next((n for n in changes if f".{n} " in str(e)), "")
            raise SpecError(join(key, bad), f"spec key `{join(key, bad)}`: {e}") from None

    def muscle_module(self, muscle_map):
        """The muscle module for ``muscle_map`` (``None``: a zero map, to check values)."""
        import numpy as np

        from modworm.muscle import CalciumMuscles, StaticMuscles

        cls = CalciumMuscles if self.muscles == "calcium" else StaticMuscles
        kw = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.muscle}
        return cls(np.zeros((96, 1)) if muscle_map is None else muscle_map, **kw)


# ============================================================================ the rest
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
    """``[inverse]``: the travelling force wave of inverse integration (MODEL.md §7)."""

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
        PathTable(_PLOTS, (".png", ".pdf", ".svg")), default=()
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
    the model, stimulus and initial state; :func:`modworm.experiments.run` runs it.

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

    # ------------------------------------------------------------------ checks
    def check(self, key: str = "") -> None:
        kind = self.kind or "closed-loop"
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
        from modworm.experiments._toml import dumps

        return dumps(self.to_dict())

    # ------------------------------------------------------------------ changing
    def with_overrides(self, overrides: Mapping[str, Any] | Iterable[tuple[str, Any]]) -> RunSpec:
        """A copy with dotted keys set (``{"model.feedback.delay_s": 0.5}``), validated.

        Keys are those of the TOML file; list items are addressed as ``stimulus[0]``
        (or ``stimulus.0``); ``stimulus[N]`` with N the current length appends a table.
        """
        from modworm.experiments.overrides import set_key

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
        not depend on later changes of modworm's defaults. ``resolve`` is idempotent.
        """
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
                        for k in ("density", "viscosity", "drag_coefficient_normal_dimless")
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
        return RunSpec(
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
        )

    # ------------------------------------------------------------------ building
    def build(self):
        """``(model, stimulus, initial)``: a :class:`~modworm.model.WormModel` (or, for
        kind ``"neural"``, a :class:`~modworm.neural.NervousSystem`), the summed stimulus
        (or ``None``) and a dict of initial states (``V0``, ``s0``, ``body0``)."""
        from modworm.experiments.build import build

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


def _fluid_defaults(fluid: str) -> dict[str, float]:
    from modworm.body import Fluid

    f = {"agar": Fluid.agar, "water": Fluid.water}[fluid]()
    return {
        k: float(getattr(f, k)) for k in ("density", "viscosity", "drag_coefficient_normal_dimless")
    }


def _material_defaults() -> dict[str, float]:
    from modworm.body import RodMaterial

    r = RodMaterial()
    return {
        k: float(getattr(r, k))
        for k in ("density", "youngs_modulus", "curvature_scaling_dimless", "damping_delta")
    }


def _feedback_defaults() -> dict[str, Any]:
    from modworm.feedback import ProprioceptiveFeedback

    sig = inspect.signature(ProprioceptiveFeedback.__init__).parameters
    return {
        "enabled": bool(sig["enabled"].default),
        "gain": float(sig["gain"].default),
        "delay_s": float(sig["delay_s"].default),
        "start_s": float(sig["start_s"].default),
    }


def _inverse_defaults() -> dict[str, Any]:
    from modworm.engine import inverse_integration
    from modworm.feedback import WAVE_AMPLITUDE

    sig = inspect.signature(inverse_integration).parameters
    return {
        "direction": str(sig["direction"].default),
        "period_s": float(sig["period_s"].default),
        "wavelength_body": float(sig["wavelength_body"].default),
        "amplitude": float(WAVE_AMPLITUDE),
        "turn_bias": float(sig["turn_bias"].default),
        "on": str(sig["on"].default).replace("_", "-"),
    }
