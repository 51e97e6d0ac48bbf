"""Converters and checks shared by the stimulus protocols (private)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import jax
import numpy as np

from modworm._errors import ModwormError
from modworm.stimulus._names import normalise_name

__all__: list[str] = []


def to_names(neurons: str | Iterable[str]) -> tuple[str, ...]:
    """Converter: one name or an iterable of names → a tuple of ``str``."""
    if isinstance(neurons, str):
        return (neurons,)
    if isinstance(neurons, np.ndarray):
        return tuple(str(n) for n in neurons.tolist())
    try:
        return tuple(neurons)
    except TypeError:
        return neurons  # type: ignore[return-value]  # rejected by check_names


def to_float(value: Any) -> Any:
    """Converter: numbers → float64 NumPy arrays; JAX arrays and tracers pass unchanged."""
    if isinstance(value, jax.Array):
        return value
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return value  # rejected by check_float with a message


def to_optional_float(value: Any) -> Any:
    """Converter: like :func:`to_float`, but ``None`` stays ``None``."""
    return None if value is None else to_float(value)


def concrete(value: Any) -> np.ndarray | None:
    """``value`` as a NumPy array, or ``None`` when it is traced (checks are then skipped)."""
    if isinstance(value, jax.core.Tracer):
        return None
    return np.asarray(value)


def check_names(owner: str, neurons: Any) -> None:
    """``neurons`` must be a non-empty tuple of distinct names."""
    if not isinstance(neurons, tuple) or not all(isinstance(n, str) for n in neurons):
        raise ModwormError(
            f"`{owner}.neurons` must be a neuron name or a sequence of names, e.g. "
            f"('PLML', 'PLMR'); got {neurons!r}."
        )
    if len(neurons) == 0:
        raise ModwormError(
            f"`{owner}.neurons` is empty; name at least one neuron, e.g. ('PLML', 'PLMR')."
        )
    keys = [normalise_name(n) for n in neurons]
    dup = sorted({n for n, k in zip(neurons, keys, strict=True) if keys.count(k) > 1})
    if dup:
        raise ModwormError(
            f"`{owner}.neurons` names {dup} more than once; list each neuron once "
            "(to add two currents into one neuron, combine two protocols with `+`)."
        )


def check_float(
    owner: str,
    name: str,
    value: Any,
    *,
    n: int | None = None,
    positive: bool = False,
    nonnegative: bool = False,
) -> None:
    """A finite scalar (or, with ``n``, a scalar or a length-``n`` vector); optional sign."""
    if isinstance(value, jax.core.Tracer):
        return
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModwormError(f"`{owner}.{name}` must be a number; got {value!r}.") from None
    if n is None and arr.ndim != 0:
        raise ModwormError(f"`{owner}.{name}` must be a scalar; got an array of shape {arr.shape}.")
    if n is not None and arr.shape not in ((), (n,)):
        raise ModwormError(
            f"`{owner}.{name}` must be a scalar or one value per neuron (shape ({n},)); "
            f"got shape {arr.shape}."
        )
    if not np.all(np.isfinite(arr)):
        raise ModwormError(
            f"`{owner}.{name}` must be finite; got {value!r}. Give a finite number "
            "(in the unit of its suffix)."
        )
    if positive and np.any(arr <= 0):
        raise ModwormError(f"`{owner}.{name}` must be > 0; got {value!r}. Give a positive value.")
    if nonnegative and np.any(arr < 0):
        raise ModwormError(f"`{owner}.{name}` must be >= 0; got {value!r}.")
