"""A saved result replayed in ``modworm explore`` (the same views, scrubbed in time)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError
from modworm.engine import load_dataset
from modworm.explore._frames import FrameMaker

__all__ = ["ReplaySession"]


class ReplaySession(FrameMaker):
    """Frames of a closed-loop result, played a chunk at a time or sought."""

    replay = True
    chunk_s = 0.1

    def __init__(self, path: str | Path) -> None:
        ds = load_dataset(path)
        if "body_state" not in ds:
            raise ModwormError(
                f"{str(path)!r} has no body (a nervous-system result); explore replays "
                "closed-loop results (modworm run …)."
            )
        self.title = f"{Path(path).name} (replay)"
        self.neurons = [str(n) for n in ds.neuron.values]
        self.t = np.asarray(ds.time, dtype=float)
        self.dt_s = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.01
        self.duration_s = float(self.t[-1])
        self.dV = np.asarray(ds.V) - np.asarray(ds.Vth)
        self.body = np.asarray(ds.body_state)
        self.stim = ds.get("stimulus")
        cfg = json.loads(ds.attrs.get("config", "{}") or "{}")
        model = cfg.get("model", {})
        self._ablated = list(model.get("nervous_system", {}).get("ablated_neurons", []))
        self.fluid, self.feedback_on, self.scenario_on = "agar", True, True
        self._frames_com: list = []
        self.blown_up = False
        self.reset()

    def reset(self) -> None:
        self.i = 0
        self._frames_com = []

    @property
    def t_s(self) -> float:
        return float(self.t[min(self.i, len(self.t) - 1)])

    @property
    def ended(self) -> bool:
        return self.i >= len(self.t)

    def _rows(self, lo: int, hi: int) -> list[dict]:
        return self.frames(self.t[lo:hi], self.dV[lo:hi], self.body[lo:hi])

    def advance(self) -> list[dict]:
        """The next chunk's frames (``chunk_s`` of the result)."""
        n = max(1, int(round(self.chunk_s / self.dt_s)))
        lo, hi = self.i, min(self.i + n, len(self.t))
        self.i = hi
        return self._rows(lo, hi) if hi > lo else []

    def seek(self, t) -> list[dict]:
        """Jump to time ``t`` (s); returns the frame there."""
        if isinstance(t, bool) or not isinstance(t, int | float) or not np.isfinite(t):
            raise ModwormError(f"seek: t must be a number of seconds; got {t!r}.")
        if not 0 <= t <= self.duration_s:
            raise ModwormError(f"seek: t must be between 0 and {self.duration_s:g} s; got {t!r}.")
        i = int(np.searchsorted(self.t, t))
        self.i = min(i, len(self.t) - 1)
        self._frames_com = []
        out = self._rows(self.i, self.i + 1)
        self.i += 1
        return out

    def ablated_names(self) -> list[str]:
        return list(self._ablated)

    def currents_now(self) -> dict[str, float]:
        if self.stim is None:
            return {}
        row = self.stim.isel(time=min(self.i, len(self.t) - 1))
        names = row.stimulated_neuron.values
        return {str(n): float(v) for n, v in zip(names, row.values, strict=False) if v != 0}

    def save(self, folder, stem=None):
        raise ModwormError("a replayed result is already saved; its spec reruns it.")

    def current_frame(self) -> list[dict]:
        """The frame at the current position."""
        i = min(self.i, len(self.t) - 1)
        self._frames_com = []
        return self._rows(i, i + 1)
