"""Placing a stimulus in the columns of a model's neuron order."""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm._errors import NEURON_LISTING, ModwormError, UnknownNameError, name_hint
from modworm._jax import ensure_x64
from modworm.stimulus._base import AbstractStimulus
from modworm.stimulus._names import normalise_name

__all__ = ["neuron_columns", "stimulus_on_grid"]


def neuron_columns(stimulus: AbstractStimulus, neuron_names: Sequence[str]) -> tuple[int, ...]:
    """Column of each of ``stimulus.neurons`` in ``neuron_names``.

    Names are compared after writing class numbers with two digits (``VB1`` ≡ ``VB01``).

    Raises
    ------
    UnknownNameError
        A stimulated neuron is not in ``neuron_names``; the message lists the closest.
    """
    names = [str(n) for n in neuron_names]
    index: dict[str, int] = {}
    for i, n in enumerate(names):
        index.setdefault(normalise_name(n), i)
    cols = []
    for n in stimulus.neurons:
        key = normalise_name(n)
        if key not in index:
            raise UnknownNameError(
                f"the stimulus names the neuron {n!r}, which is not in the model's "
                f"{len(names)} neurons; "
                + name_hint(str(n), names, what="neuron name", listing=NEURON_LISTING)
                + " Fix the name in the stimulus."
            )
        cols.append(index[key])
    return tuple(cols)


def stimulus_on_grid(
    stimulus: AbstractStimulus | None, neuron_names: Sequence[str], t_grid_s: ArrayLike
) -> Array:
    r"""External current of every neuron on a time grid, :math:`I^{ext}` of docs/equations.md §2.

    Parameters
    ----------
    stimulus:
        A protocol (or a sum of protocols); ``None`` gives zeros.
    neuron_names:
        The model's neuron order (n names, e.g. the 279 of docs/equations.md §1).
    t_grid_s:
        Grid times (s), 1-D, length T.

    Returns
    -------
    jax.Array
        Shape ``(T, n)``, pA; column j is neuron ``neuron_names[j]`` (zero where not
        stimulated). Use ``numpy.asarray`` for a NumPy array. Works under ``jax.jit``
        with the stimulus as an argument (names are static).

    Raises
    ------
    UnknownNameError
        A stimulated neuron is not in ``neuron_names``.
    """
    ensure_x64()
    t = jnp.asarray(t_grid_s, dtype=float)
    if t.ndim != 1:
        raise ModwormError(
            f"`stimulus_on_grid`: `t_grid_s` must be a 1-D array of times (s); got shape {t.shape}."
        )
    n = len(neuron_names)
    out = jnp.zeros((t.shape[0], n))
    if stimulus is None:
        return out
    if not isinstance(stimulus, AbstractStimulus):
        raise ModwormError(
            "`stimulus_on_grid`: `stimulus` must be a protocol (Constant, SmoothStep, "
            f"preset('gentle_posterior'), ...) or None; got {type(stimulus).__name__}."
        )
    cols = neuron_columns(stimulus, neuron_names)
    return _place(stimulus, t, tuple(cols), n)


@eqx.filter_jit
def _place(stimulus, t, cols: tuple[int, ...], n: int):
    # one compiled program per protocol structure instead of one per eager operation
    return jnp.zeros((t.shape[0], n)).at[:, jnp.asarray(cols)].add(stimulus.current_pA(t))
