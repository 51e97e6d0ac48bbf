"""``[[events]]`` of a run specification: timed changes of a closed loop (private).

Each event happens at ``time_s`` (a whole number of grid steps; 0 or after the
start-up phase) and may ablate neurons, restore neurons ablated by an earlier event,
switch the fluid and switch the proprioceptive feedback on or off. The run is then made
of segments, each with its own model (:func:`modworm.experiments.build.build_segments`,
run by :func:`modworm.engine.live.simulate_segments`); what ``modworm explore`` saves
of a live run is such a spec (docs/explore.md).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from modworm._names import FLUIDS
from modworm.experiments._kinds import Names
from modworm.experiments._validate import Bool, Choice, Number, Section, spec_error, spec_field

__all__ = ["EventSpec", "check_events"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class EventSpec(Section):
    """One timed change: from ``time_s`` on, ``ablate`` these neurons (every connection
    removed, docs/equations.md §2), ``restore`` neurons an earlier event ablated, run in
    ``fluid`` and with the feedback on or off (``feedback``)."""

    KEY: ClassVar[str] = "events[]"
    time_s: float | None = spec_field(Number("s", minimum=0.0, example="3.2"))
    ablate: tuple[str, ...] = spec_field(Names(allow_empty=True), default=())
    restore: tuple[str, ...] = spec_field(Names(allow_empty=True), default=())
    fluid: str | None = spec_field(Choice(tuple(FLUIDS)))
    feedback: bool | None = spec_field(Bool())

    def check(self, key: str) -> None:
        if self.time_s is None:
            raise spec_error(f"{key}.time_s", "is required", fix="add time_s = SECONDS")
        if not (self.ablate or self.restore or self.fluid is not None or self.feedback is not None):
            raise spec_error(
                key,
                "changes nothing",
                fix="give ablate = [...], restore = [...], fluid = \"water\" or feedback = false",
            )
        both = sorted(set(self.ablate) & set(self.restore))
        if both:
            raise spec_error(key, f"both ablates and restores {both}", fix="name each once")

    def to_dict(self) -> dict:
        d = super().to_dict()
        for name in ("ablate", "restore"):
            if not getattr(self, name):
                d.pop(name, None)
        return d


def event(item, key):
    """``[[events]]`` item ``key`` as an :class:`EventSpec`."""
    return item if isinstance(item, EventSpec) else EventSpec.from_dict(item, key)


def check_events(events, kind: str) -> None:
    """Events only in closed loops, in strictly increasing time; a restored neuron must
    have been ablated by an earlier event."""
    if not events:
        return
    if kind != "closed-loop":
        raise spec_error(
            "events", f"applies only to closed-loop runs; this spec has kind = {kind!r}",
            fix="remove the [[events]] tables or run the closed loop",
        )  # fmt: skip
    ablated: set[str] = set()
    for i, e in enumerate(events):
        if i and e.time_s <= events[i - 1].time_s:
            raise spec_error(
                f"events[{i}].time_s",
                f"({e.time_s!r}) is not after events[{i - 1}].time_s ({events[i - 1].time_s!r})",
                fix="list the events in increasing time, one table per time",
            )
        gone = [n for n in e.restore if n not in ablated]
        if gone:
            raise spec_error(
                f"events[{i}].restore",
                f"names {gone}, which no earlier event ablated",
                fix="restore only neurons an earlier [[events]] table ablates",
            )
        ablated = (ablated | set(e.ablate)) - set(e.restore)
