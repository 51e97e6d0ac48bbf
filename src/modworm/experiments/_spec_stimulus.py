"""``[[stimulus]]`` of a run specification: the stimulation protocols (private).

Each protocol is a section (a frozen dataclass of checked fields, ``_validate.py``); the
parts of ``[[stimulus]]`` are summed. :mod:`modworm.experiments.build` makes the
stimulus objects (:func:`~modworm.experiments.build.stimulus_part`); a protocol's check
builds it once, so that the stimulus classes' own checks name the spec key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

from modworm._errors import ModwormError
from modworm._names import TOUCH_PRESETS as _TOUCH_PRESET_NAMES
from modworm.experiments._kinds import (
    FilePath,
    Names,
    Windows,
)
from modworm.experiments._validate import (
    VALUE_CHECKS,
    Choice,
    Integer,
    Number,
    Numbers,
    Section,
    SpecError,
    join,
    spec_error,
    spec_field,
)

#: The touch presets' names as a spec writes them (``gentle-posterior``, …).
_TOUCH_PRESETS = tuple(p.replace("_", "-") for p in _TOUCH_PRESET_NAMES)

__all__ = [
    "PROTOCOLS",
    "ConstantSpec",
    "OffRampSpec",
    "PeriodicSpec",
    "PulseSpec",
    "SampledSpec",
    "SmoothStepSpec",
    "TouchSpec",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Protocol(Section):
    """One stimulation protocol of ``[[stimulus]]`` (a list: the parts are summed).

    ``windows_s`` (any protocol, optional): the protocol is on only over these
    ``[start_s, end_s)`` windows (:class:`~modworm.stimulus.Windowed`); a live run's
    interventions are written this way.
    """

    KEY: ClassVar[str] = "stimulus[]"
    PROTOCOL: ClassVar[str] = ""
    #: Parameters with a default (filled in by ``resolve``).
    DEFAULTS: ClassVar[dict[str, Any]] = {}
    windows_s: tuple[tuple[float, float], ...] | None = spec_field(
        Windows(), doc="on only over these [start_s, end_s) windows"
    )

    def check(self, key: str) -> None:
        missing = [
            f.name
            for f in dataclasses.fields(self)
            if getattr(self, f.name) is None
            and f.name not in self.DEFAULTS
            and f.name not in self.OPTIONAL
            and f.name != "windows_s"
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
        """Build the protocol once (:func:`~modworm.experiments.build.stimulus_part`), so
        that its own checks run with the key named."""
        if not VALUE_CHECKS.get():
            return
        # heavy: the stimulus classes (JAX), loaded when a protocol's values are checked
        from modworm.experiments.build import stimulus_part

        try:
            stimulus_part(self)
        except SpecError:
            raise
        except ModwormError as e:
            raise SpecError(key, f"spec key `{key}` (protocol {self.PROTOCOL!r}): {e}") from None

    def to_dict(self) -> dict:
        return {"protocol": self.PROTOCOL, **super().to_dict()}

    def resolved(self) -> _Protocol:
        fill = {k: v for k, v in self.DEFAULTS.items() if getattr(self, k) is None}
        return dataclasses.replace(self, **fill)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ConstantSpec(_Protocol):
    """``protocol = "constant"``: :class:`~modworm.stimulus.Constant`, ``I = A``."""

    PROTOCOL: ClassVar[str] = "constant"
    neurons: tuple[str, ...] | None = spec_field(Names(), doc="stimulated neurons")
    amplitude_pA: float | tuple[float, ...] | None = spec_field(
        Numbers("pA", example="700.0"), doc="current A, one value or one per neuron"
    )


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


@dataclasses.dataclass(frozen=True, kw_only=True)
class OffRampSpec(_Protocol):
    """``protocol = "off-ramp"``: :class:`~modworm.stimulus.OffRampPulse`, ``A`` at
    t = 0 falling to ``A/2`` at ``t_off_s`` and then to 0 (the touch presets' form)."""

    PROTOCOL: ClassVar[str] = "off-ramp"
    neurons: tuple[str, ...] | None = spec_field(Names())
    amplitude_pA: float | tuple[float, ...] | None = spec_field(Numbers("pA", example="3000.0"))
    t_off_s: float | None = spec_field(Number("s", example="1.23"))
    rate_s: float | None = spec_field(Number("s", minimum=0.0, exclusive=True, example="0.29"))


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


@dataclasses.dataclass(frozen=True, kw_only=True)
class SampledSpec(_Protocol):
    """``protocol = "sampled"``: :meth:`Sampled.from_npz <modworm.stimulus.Sampled.from_npz>`
    of a stimulus file (arrays ``neurons``, ``current`` (T × k, pA), ``dt`` (s))."""

    PROTOCOL: ClassVar[str] = "sampled"
    file: str | None = spec_field(FilePath((".npz",), "stimulus file"))

    def check_values(self, key: str) -> None:  # the file is read at build
        return None


@dataclasses.dataclass(frozen=True, kw_only=True)
class TouchSpec(_Protocol):
    """``protocol = "touch"``: a touch preset (:func:`modworm.stimulus.preset`), an
    off-ramp pulse into the touch neurons (docs/equations.md §3)."""

    PROTOCOL: ClassVar[str] = "touch"
    preset: str | None = spec_field(
        Choice(_TOUCH_PRESETS, aliases={f"{p}-touch": p for p in _TOUCH_PRESETS})
    )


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
