"""The frames the page draws: midline (mm, head first), centre of mass, ΔV of every
neuron, signed speed and heading (the live and the replayed runs share them)."""

from __future__ import annotations

import math

import numpy as np

from modworm.body import segment_points
from modworm.units import BODY_LENGTH_UM, BODY_LENGTH_UNITS

__all__ = ["SPEED_WINDOW_S", "FrameMaker"]

#: Window (s) of the speed and heading readouts.
SPEED_WINDOW_S = 1.0
_MM = BODY_LENGTH_UM / 1000.0 / BODY_LENGTH_UNITS  # body units → mm


class FrameMaker:
    """Mixin: :meth:`frames` from rows of ΔV and body state (keeps the centre-of-mass
    history of the speed readout in ``_frames_com``)."""

    _frames_com: list

    def frames(self, t, dV, body) -> list[dict]:
        """Frames for the page: midline (mm, head first), centre of mass, ΔV, readouts."""
        body = np.asarray(body)
        X, Y = segment_points(body[:, 2:26], body[:, 0], body[:, 1])
        X, Y = np.asarray(X) * _MM, np.asarray(Y) * _MM
        frames = []
        for i in range(len(t)):
            com = np.array([X[i].mean(), Y[i].mean()])
            self._frames_com.append((float(t[i]), com))
            speed, heading = self._readouts(com, np.array([X[i, 0], Y[i, 0]]))
            frames.append({
                "t": round(float(t[i]), 6),
                "x": np.round(X[i], 5).tolist(),
                "y": np.round(Y[i], 5).tolist(),
                "com": [round(float(com[0]), 5), round(float(com[1]), 5)],
                "dV": np.round(np.asarray(dV[i]), 2).tolist(),
                "speed_um_s": round(speed, 2),
                "heading_deg": round(heading, 1),
            })  # fmt: skip
        return frames

    def _readouts(self, com: np.ndarray, head: np.ndarray) -> tuple[float, float]:
        """Signed speed (µm/s; + = towards the head) over the last second, heading (deg)."""
        hist = self._frames_com
        t_now = hist[-1][0]
        while len(hist) > 2 and hist[0][0] < t_now - SPEED_WINDOW_S:
            hist.pop(0)
        t0, c0 = hist[0]
        d = head - com
        norm = float(np.hypot(*d)) or 1.0
        u = d / norm
        heading = math.degrees(math.atan2(u[1], u[0]))
        if t_now - t0 <= 0:
            return 0.0, heading
        v = (com - c0) / (t_now - t0)
        return float(v @ u) * 1000.0, heading

