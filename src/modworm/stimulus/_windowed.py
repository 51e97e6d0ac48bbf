"""A protocol switched on only over given time windows (the live runs' interventions,
docs/stimulus.md, "Windows")."""

from __future__ import annotations

import math
from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.stimulus._base import AbstractStimulus, times_column

__all__ = ["Windowed", "check_windows"]

#: Window edges are moved this much earlier (s), as :class:`~modworm.stimulus.Pulse`'s, so
#: that grid times computed in floating point fall on the intended side of an edge.
_EDGE_TOLERANCE_S = 1e-9


def check_windows(windows, owner: str = "Windowed") -> tuple[tuple[float, float], ...]:
    """``windows`` as sorted ``(start_s, end_s)`` pairs, each finite with start < end,
    not overlapping; a message naming the first bad pair otherwise."""
    out: list[tuple[float, float]] = []
    try:
        pairs = [tuple(float(x) for x in w) for w in windows]
    except (TypeError, ValueError):
        raise ModwormError(
            f"{owner}: windows must be [start_s, end_s] pairs of numbers; got {windows!r}."
        ) from None
    for i, w in enumerate(pairs):
        if len(w) != 2 or not all(math.isfinite(x) for x in w) or not w[0] < w[1]:
            raise ModwormError(
                f"{owner}: window {i} = {list(w)} must be [start_s, end_s] with finite "
                "start_s < end_s (s)."
            )
        if out and w[0] < out[-1][1]:
            raise ModwormError(
                f"{owner}: window {i} = {list(w)} starts before window {i - 1} = "
                f"{list(out[-1])} ends; list the windows in time order, not overlapping."
            )
        out.append((w[0], w[1]))
    if not out:
        raise ModwormError(f"{owner}: give at least one [start_s, end_s] window.")
    return tuple(out)


class Windowed(AbstractStimulus):
    r"""``part`` switched on over the windows :math:`[a_m, b_m)` only:
    :math:`I(t) = I_{part}(t) \cdot [\exists m: a_m \le t < b_m]`.

    Parameters
    ----------
    part:
        Any protocol.
    windows_s:
        ``(start_s, end_s)`` pairs in time order, not overlapping.
    """

    part: AbstractStimulus
    #: ``(m, 2)`` float64 array of ``[start_s, end_s)`` rows (a leaf, not static: moving a
    #: window, as a live run does when a current changes, needs no new compiled program).
    windows_s: Array
    neurons: tuple[str, ...] = eqx.field(static=True)

    def __init__(self, part: AbstractStimulus, windows_s: Sequence[Sequence[float]]) -> None:
        if not isinstance(part, AbstractStimulus):
            raise ModwormError(
                f"`Windowed.part` must be a stimulation protocol; got {type(part).__name__}."
            )
        self.part = part
        self.windows_s = jnp.asarray(check_windows(windows_s, "Windowed"), dtype=float)
        self.neurons = part.neurons

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s) + _EDGE_TOLERANCE_S  # (..., 1)
        a, b = self.windows_s[:, 0], self.windows_s[:, 1]
        on = jnp.any((t >= a) & (t < b), axis=-1, keepdims=True)
        return jnp.where(on, self.part.current_pA(t_s), 0.0)
