"""Time grids, initial states and stimulus placement shared by the simulations."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

from modworm._errors import ModwormError
from modworm.stimulus import Combined, Constant, stimulus_on_grid

__all__ = [
    "time_grid",
    "random_initial_state",
    "initial_neural_state",
    "stimulus_grid",
    "check_finite_array",
]


def time_grid(duration_s: float, dt_s: float) -> np.ndarray:
    """Grid times ``k·dt`` for ``k = 0 … T-1`` with ``T = duration/dt`` (reference convention)."""
    for name, v in (("duration_s", duration_s), ("dt_s", dt_s)):
        if not isinstance(v, numbers.Real) or isinstance(v, bool) or not math.isfinite(v):
            raise ModwormError(f"{name} must be a finite number of seconds; got {v!r}.")
        if v <= 0:
            raise ModwormError(
                f"{name} must be > 0 seconds; got {v!r}. Give a positive value, e.g. 5."
            )
    steps = duration_s / dt_s
    T = int(round(steps))
    if T < 2:
        raise ModwormError(
            f"duration_s = {duration_s} s is shorter than two grid steps of dt_s = {dt_s} s; "
            "give a longer duration or a smaller dt."
        )
    if abs(steps - T) > 1e-6 * max(1.0, steps):
        raise ModwormError(
            f"duration_s = {duration_s} s is not a whole number of grid steps dt_s = {dt_s} s "
            f"({steps:.4f} steps); choose e.g. duration_s = {T * dt_s:g}."
        )
    return np.arange(T) * dt_s


def random_initial_state(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``V(0)``, ``s(0)`` drawn independently as ``1e-4 · N(0, 0.94²)`` (docs/equations.md §2).

    Uses NumPy's PCG64 generator seeded with ``seed``, so runs are reproducible
    across machines.
    """
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
        raise ModwormError(f"seed must be a non-negative integer; got {seed!r}.")
    rng = np.random.Generator(np.random.PCG64(int(seed)))
    V0 = 1e-4 * rng.normal(0.0, 0.94, n)
    s0 = 1e-4 * rng.normal(0.0, 0.94, n)
    return V0, s0


def initial_neural_state(V0, s0, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``V0``, ``s0`` (shape ``(n,)``); missing ones drawn from ``seed``."""
    if V0 is None or s0 is None:
        rV, rs = random_initial_state(n, seed)
        V0 = rV if V0 is None else V0
        s0 = rs if s0 is None else s0
    out = []
    for name, a in (("V0", V0), ("s0", s0)):
        a = np.asarray(a, dtype=float)
        if a.shape != (n,):
            raise ModwormError(
                f"{name} must have one value per neuron, shape ({n},); got shape {a.shape}."
                + (" Flatten it with .reshape(-1)." if a.size == n else "")
            )
        out.append(check_finite_array(a, name))
    return out[0], out[1]


def check_finite_array(a: np.ndarray, what: str) -> np.ndarray:
    """Refuse NaN/inf values in an input array, naming the first offending position."""
    a = np.asarray(a, dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        pos = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ModwormError(
            f"{what} contains non-finite values (NaN or inf), first at index {pos}; "
            "replace them with finite numbers."
        )
    return a


def stimulus_grid(stimulus, neurons: Sequence[str], t: np.ndarray) -> np.ndarray:
    """External current (pA) on the grid, shape (T, n), for any accepted stimulus form.

    ``stimulus`` may be ``None`` (no input), an array already on the grid (T, n), a
    mapping ``{neuron: pA}`` of constant currents, or a :mod:`modworm.stimulus`
    protocol (anything with ``current_pA`` and ``neurons``).
    """
    T, n = len(t), len(neurons)
    if stimulus is None:
        return np.zeros((T, n))
    if (
        isinstance(stimulus, np.ndarray)
        or hasattr(stimulus, "__array__")
        and not hasattr(stimulus, "neurons")
    ):
        arr = np.asarray(stimulus, dtype=float)
        if arr.shape != (T, n):
            raise ModwormError(
                f"stimulus array must have shape (T, n) = ({T}, {n}) (time × neuron on the run's "
                f"grid); got {arr.shape}."
            )
        return check_finite_array(arr, "stimulus array")
    if isinstance(stimulus, dict):
        parts = [Constant(neurons=(k,), amplitude_pA=float(v)) for k, v in stimulus.items()]
        if not parts:
            return np.zeros((T, n))
        total = parts[0]
        for p in parts[1:]:
            total = total + p
        stimulus = total
    # a sum part by part, in order (as Combined adds them): each part's program is
    # compiled once per part structure, so adding a part to a sum (a live run's new
    # current) compiles only the new part, if anything
    arr = np.zeros((T, n))
    for part in stimulus.parts if isinstance(stimulus, Combined) else (stimulus,):
        arr = arr + np.asarray(stimulus_on_grid(part, list(neurons), t), dtype=float)
    return check_finite_array(arr, "stimulus")
