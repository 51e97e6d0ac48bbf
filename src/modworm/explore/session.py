"""One live run of ``modworm explore``: a spec, its :class:`~modworm.engine.live.LiveLoop`
and the interventions made so far, written as timed stimuli and events of a spec
(docs/explore.md).

Every intervention takes effect at the next chunk boundary ``t_c`` (chunks of
``chunk_s``; 0.05 s in ``modworm explore``): a current from the grid step after it (its
protocol is on over ``[t_c + dt, …)``), an ablation, restoration, fluid or feedback
change from ``t_c`` (an ``[[events]]`` table). The live stimulus and models are built
from that spec by the same functions :func:`modworm.experiments.run` uses, so the saved
spec reruns the live trajectory bit for bit (``modworm run live.toml``;
tests/explore/test_session.py).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from pathlib import Path
from typing import Any

import numpy as np

from modworm._errors import ModwormError
from modworm._names import FLUIDS
from modworm.engine.live import LIVE_CHUNK_S, LiveLoop
from modworm.engine.result import save_dataset
from modworm.experiments import RunSpec
from modworm.experiments.build import build, build_segments, build_stimulus
from modworm.experiments.runner import stamp_result
from modworm.explore._frames import FrameMaker
from modworm.io import atomic_path

__all__ = ["CURRENT_LIMIT_PA", "OPEN_END_S", "PROTOCOLS", "LiveSession", "check_names"]

#: Largest |current| (pA) the page may inject (ten times the 3000 pA of a harsh touch).
CURRENT_LIMIT_PA = 30000.0
#: The page's current protocols (``step``: a smooth step; docs/explore.md).
PROTOCOLS: tuple[str, ...] = ("constant", "step", "pulse")
#: End time written for a protocol still on when the run was saved ("until the end").
OPEN_END_S = 1.0e9
#: Rise time (s) of the "step" protocol (a smooth step, docs/stimulus.md).
STEP_RATE_S = 0.05


def check_names(names: Any, system, what: str = "neurons") -> list[str]:
    """Neuron names from the page, checked as the command line checks them (an unknown
    name gets the closest valid names; ``VB1`` is ``VB01``)."""
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ModwormError(f"{what} must be a non-empty list of neuron names; got {names!r}.")
    out: list[str] = []
    for n in names:
        canonical = system.neurons[system.index(n)]
        if canonical not in out:
            out.append(canonical)
    return out


def _number(value: Any, what: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ModwormError(f"{what} must be a finite number; got {value!r}.")
    if not lo <= float(value) <= hi:
        raise ModwormError(f"{what} must be between {lo:g} and {hi:g}; got {value!r}.")
    return float(value)


@dataclasses.dataclass
class _Current:
    """One live current: ``protocol`` into ``neurons`` from ``start_s`` to ``end_s``."""

    protocol: str
    neurons: list[str]
    amplitude_pA: float
    start_s: float
    end_s: float | None = None
    duration_s: float | None = None

    def table(self) -> dict:
        end = OPEN_END_S if self.end_s is None else self.end_s
        d: dict[str, Any] = {"neurons": list(self.neurons)}
        if self.protocol == "constant":
            d.update(protocol="constant", amplitude_pA=self.amplitude_pA)
        elif self.protocol == "step":
            d.update(protocol="smooth-step", before_pA=0.0, after_pA=self.amplitude_pA,
                     t_switch_s=self.start_s + 4 * STEP_RATE_S, rate_s=STEP_RATE_S)  # fmt: skip
        else:
            d.update(protocol="pulse", amplitude_pA=self.amplitude_pA, start_s=self.start_s,
                     duration_s=self.duration_s)  # fmt: skip
        d["windows_s"] = [[self.start_s, end]]
        return d


class LiveSession(FrameMaker):
    """A live closed loop of ``spec`` (closed-loop kind, one seed)."""

    def __init__(self, spec: RunSpec, *, chunk_s: float = LIVE_CHUNK_S, title: str = "") -> None:
        spec = spec.resolve()
        if spec.kind != "closed-loop":
            raise ModwormError(
                f"modworm explore runs closed-loop specs; this one is kind = {spec.kind!r}."
            )
        if spec.events:
            raise ModwormError(
                "modworm explore starts from a spec without [[events]]; open its result "
                "(RESULT.nc) to replay it, or remove the events."
            )
        self.spec = spec.with_overrides({"seeds": [spec.seeds[0]]}).resolve()
        self.title = title or spec.meta.name or "live run"
        self.chunk_s = chunk_s
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to t = 0 with the spec's own model and stimulus (interventions cleared)."""
        built = build(self.spec)
        self._models: dict = {}
        self.model = built.model
        self.neurons = list(self.model.nervous_system.neurons)
        self.dt_s = float(self.spec.dt_s)
        self.currents: list[_Current] = []
        self.scenario_windows: list[list[float]] | None = None  # None: always on
        self.events: list[dict] = []
        self.ablated: list[str] = []
        self.fluid = self.spec.model.environment.fluid
        self.feedback_on = bool(self.spec.model.feedback.enabled)
        self.has_feedback = self.model.feedback is not None
        self.loop = LiveLoop(
            self.model, dt_s=self.dt_s, stimulus=built.stimulus, seed=self.spec.seeds[0],
            chunk_s=self.chunk_s, **built.initial,
        )  # fmt: skip
        self._pending: list[tuple[str, Any]] = []
        self._frames_com: list[tuple[float, np.ndarray]] = []

    @property
    def t_s(self) -> float:
        return self.loop.t_s

    @property
    def blown_up(self) -> bool:
        return self.loop.failure is not None

    def _boundary(self) -> int:
        """The grid step at which a change asked for now takes effect."""
        return self.loop.k

    # ------------------------------------------------------------------ interventions
    def set_current(self, neurons, protocol: str, amplitude_pA, duration_s=None) -> float:
        """Inject ``amplitude_pA`` into ``neurons`` from the next chunk on; returns the
        time it takes effect (s). ``protocol``: ``constant`` (until changed),
        ``step`` (a smooth step), ``pulse`` (for ``duration_s``). Amplitude 0 clears."""
        names = check_names(neurons, self.model.nervous_system)
        if protocol not in PROTOCOLS:
            raise ModwormError(f"protocol must be one of {list(PROTOCOLS)}; got {protocol!r}.")
        amp = _number(amplitude_pA, "amplitude_pA (pA)", -CURRENT_LIMIT_PA, CURRENT_LIMIT_PA)
        dur = None
        if protocol == "pulse":
            dur = _number(duration_s, "duration_s (s) of the pulse", self.dt_s, 600.0)
        start = (self._boundary() + 1) * self.dt_s
        self._end_currents(names, start)
        if amp != 0.0:
            self.currents.append(_Current(protocol, names, amp, start, None, dur))
        self._restimulate()
        return start

    def _end_currents(self, names: list[str], start: float) -> None:
        """Stop the open currents into ``names`` at ``start`` (other neurons of the same
        protocol keep theirs)."""
        kept: list[_Current] = []
        for c in self.currents:
            hit = [n for n in c.neurons if n in names]
            if c.end_s is not None or not hit:
                kept.append(c)
                continue
            rest = [n for n in c.neurons if n not in names]
            if start <= c.start_s:
                if rest:
                    kept.append(dataclasses.replace(c, neurons=rest))
                continue
            kept.append(dataclasses.replace(c, neurons=hit, end_s=start))
            if rest:
                kept.append(dataclasses.replace(c, neurons=rest))
        self.currents = kept

    def set_scenario_stimulus(self, on: bool) -> float:
        """The spec's own stimulus on or off from the next chunk on."""
        if not isinstance(on, bool):
            raise ModwormError(f"scenario_stimulus must be true or false; got {on!r}.")
        start = (self._boundary() + 1) * self.dt_s
        w = self.scenario_windows
        if w is None:
            if not on:
                self.scenario_windows = [[0.0, start]]
        elif on and (not w or w[-1][1] != OPEN_END_S):
            w.append([start, OPEN_END_S])
        elif not on and w and w[-1][1] == OPEN_END_S:
            w[-1][1] = start
            if w[-1][1] <= w[-1][0]:
                w.pop()
        self._restimulate()
        return start

    @property
    def scenario_on(self) -> bool:
        w = self.scenario_windows
        return w is None or bool(w and w[-1][1] == OPEN_END_S)

    def ablate(self, neurons) -> float:
        """Remove every connection of ``neurons`` from the next chunk boundary on."""
        names = check_names(neurons, self.model.nervous_system)
        new = [n for n in names if n not in self.ablated]
        if new:
            self._event(ablate=new)
        return self._boundary() * self.dt_s

    def restore(self, neurons) -> float:
        """Give back the connections of neurons ablated in this live run."""
        names = check_names(neurons, self.model.nervous_system)
        back = [n for n in names if n in self.ablated]
        if not back:
            raise ModwormError(f"none of {names} was ablated in this live run.")
        self._event(restore=back)
        return self._boundary() * self.dt_s

    def set_fluid(self, fluid: str) -> float:
        if fluid not in FLUIDS:
            raise ModwormError(f"environment must be one of {list(FLUIDS)}; got {fluid!r}.")
        if fluid != self.fluid:
            self._event(fluid=fluid)
        return self._boundary() * self.dt_s

    def set_feedback(self, on: bool) -> float:
        if not isinstance(on, bool):
            raise ModwormError(f"feedback must be true or false; got {on!r}.")
        if not self.has_feedback:
            raise ModwormError("this spec's model has no proprioceptive feedback to switch on.")
        if on != self.feedback_on:
            self._event(feedback=on)
        return self._boundary() * self.dt_s

    def _event(self, **change) -> None:
        k = self._boundary()
        time_s = k * self.dt_s
        if self.events and self.events[-1]["time_s"] == time_s:
            ev = self.events[-1]
        else:
            ev = {"time_s": time_s}
            self.events.append(ev)
        for key in ("ablate", "restore"):
            for n in change.get(key, []):
                other = "restore" if key == "ablate" else "ablate"
                if n in ev.get(other, []):
                    ev[other].remove(n)
                else:
                    ev.setdefault(key, []).append(n)
        for key in ("fluid", "feedback"):
            if key in change:
                ev[key] = change[key]
        ablated = [n for n in self.ablated if n not in change.get("restore", [])]
        self.ablated = ablated + [n for n in change.get("ablate", []) if n not in ablated]
        self.fluid = change.get("fluid", self.fluid)
        self.feedback_on = change.get("feedback", self.feedback_on)
        ev = {k: v for k, v in ev.items() if v not in ([], None)}
        self.events[-1] = ev
        if len(ev) == 1:  # the changes of this boundary cancelled out
            self.events.pop()
        segment = build_segments(self.live_spec(), cache=self._models)[-1]
        self.loop.set_model(segment.model, feedback_on=segment.feedback_on)

    def _restimulate(self) -> None:
        spec = self.live_spec()
        self.loop.set_stimulus(build_stimulus(spec, self.neurons))

    # ------------------------------------------------------------------ the spec
    def live_spec(self) -> RunSpec:
        """The spec of the live run so far: the spec's stimulus (windowed if it was
        switched), every live current as a windowed protocol, every change as an event;
        ``duration_s`` the time run so far (at least two steps)."""
        data = self.spec.to_dict()
        stim = data.get("stimulus", [])
        if self.scenario_windows is not None:
            windows = self.scenario_windows
            stim = [self._windowed(p, windows) for p in stim] if windows else []
        data["stimulus"] = stim + [c.table() for c in self.currents]
        data["events"] = [dict(e) for e in self.events]
        data["duration_s"] = max(self.loop.k + 1, 2) * self.dt_s
        meta = data.setdefault("meta", {})
        meta["name"] = f"{self.spec.meta.name or 'live'}-live"
        meta["description"] = (
            f"saved by modworm explore from {self.spec.meta.name or 'a spec'}: every "
            "intervention is a windowed [[stimulus]] or an [[events]] table"
        )
        data.pop("output", None)
        return RunSpec.from_dict(data)

    @staticmethod
    def _windowed(p: dict, windows: list[list[float]]) -> dict:
        return dict(p, windows_s=[list(w) for w in windows])

    # ------------------------------------------------------------------ running
    def advance(self) -> list[dict]:
        """One chunk (the first: the 0.2 s start-up phase); returns its frames."""
        out = self.loop.advance()
        if not out:
            return []
        k_end = self.loop.k
        n = len(out["V"])
        t = (np.arange(k_end - n, k_end) + 1) * self.dt_s
        return self.frames(t, out["V"] - out["Vth"], out["body"])

    # ------------------------------------------------------------------ saving
    def save(self, folder: str | Path, stem: str | None = None) -> tuple[Path, Path]:
        """Write the live run as a result (NetCDF) and as its spec (TOML); returns both
        paths. ``modworm run SPEC`` reruns it bit for bit."""
        if self.loop.k < 1:
            raise ModwormError("nothing to save yet: play the live run first.")
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        stem = stem or f"live-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S-%f')}"
        spec = self.live_spec()
        nc, toml = folder / f"{stem}.nc", folder / f"{stem}.toml"
        rerun = spec.with_overrides({"output.file": str(folder / f"{stem}-rerun.nc")})
        ds = stamp_result(self.loop.dataset(), spec.resolve())
        save_dataset(ds, nc)
        with atomic_path(toml) as tmp:
            Path(tmp).write_text(rerun.to_toml(), encoding="utf-8")
        return nc, toml

    # ------------------------------------------------------------------ for the page
    replay = False

    def ablated_names(self) -> list[str]:
        """Neurons without connections now: the spec's and this run's ablations."""
        return list(self.spec.model.ablate.neurons) + [
            n for n in self.ablated if n not in self.spec.model.ablate.neurons
        ]

    def currents_now(self) -> dict[str, float]:
        """The live currents on now (pA per neuron, the open ones)."""
        out: dict[str, float] = {}
        t = self.t_s
        for c in self.currents:
            on = c.end_s is None or c.end_s > t
            if c.protocol == "pulse":
                on = on and c.start_s <= t < c.start_s + (c.duration_s or 0.0)
            if on:
                for n in c.neurons:
                    out[n] = out.get(n, 0.0) + c.amplitude_pA
        return out

    def blowup_message(self) -> str:
        lp = self.loop
        return (
            f"the simulation became non-finite at t = {lp.failure_time_s:.3f} s in "
            f"{lp.failure_where}; the run is paused. Reset to start again (the steps "
            "before can still be saved)."
        )

    def current_frame(self) -> list[dict]:
        """The frame of the current state (what the page shows on connecting)."""
        last = self.loop.last_rows()
        self._frames_com = []
        return self.frames([self.t_s], last["V"] - last["Vth"], last["body"])
