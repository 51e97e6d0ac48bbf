"""What the page is told when it connects: the neurons and their soma positions, the
motor neurons from head to tail, the controls' choices and the run's settings."""

from __future__ import annotations

import functools
from typing import Any

from modworm._names import FLUIDS
from modworm.data import catalogue
from modworm.explore.session import CURRENT_LIMIT_PA, PROTOCOLS
from modworm.units import BODY_LENGTH_UM

__all__ = ["SPEEDS", "hello_message", "neuron_table"]

#: The run speeds the page offers (× real time; "max": as fast as it computes).
SPEEDS: tuple[Any, ...] = (0.25, 0.5, 1, 2, 4, "max")


@functools.cache
def neuron_table() -> tuple[dict, ...]:
    """The catalogue's neurons: name, group, soma position (µm; x anterior → posterior,
    y dorsoventral, z left–right: the catalogue's ``soma_um`` columns 1, 2, 0)."""
    cat = catalogue()
    return tuple(
        {"name": name, "group": group, "x": float(p[1]), "y": float(p[2]), "z": float(p[0])}
        for name, group, p in zip(cat.names, cat.group, cat.soma_um, strict=True)
    )


def hello_message(session, runner) -> dict[str, Any]:
    """The ``hello`` message of ``session`` (live or replay) for the page."""
    table = {n["name"]: n for n in neuron_table()}
    neurons = [table.get(n, {"name": n, "group": "inter", "x": 0.0, "y": 0.0, "z": 0.0})
               for n in session.neurons]  # fmt: skip
    motor = sorted((n for n in neurons if n["group"] == "motor"), key=lambda n: n["x"])
    replay = getattr(session, "replay", False)
    return {
        "type": "hello",
        "session": runner.sid,
        "mode": "replay" if replay else "live",
        "title": session.title,
        "dt_s": session.dt_s,
        "chunk_s": session.chunk_s,
        "neurons": neurons,
        "motor_order": [n["name"] for n in motor],
        "current_limit_pA": CURRENT_LIMIT_PA,
        "protocols": list(PROTOCOLS),
        "speeds": list(SPEEDS),
        "environments": list(FLUIDS),
        "settings": {
            "speed": runner.speed,
            "environment": session.fluid,
            "feedback": session.feedback_on,
            "scenario_stimulus": session.scenario_on,
        },
        "body_length_mm": BODY_LENGTH_UM / 1000.0,
        "duration_s": session.duration_s if replay else None,
        "state": runner.state,
        "t": round(session.t_s, 6),
    }
