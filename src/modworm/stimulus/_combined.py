"""Sum of several stimulation protocols (external currents add, paper SM §III;
docs/stimulus.md)."""

from __future__ import annotations

from collections.abc import Iterable

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._names import normalise_name

__all__ = ["Combined"]


class Combined(AbstractStimulus):
    r"""The sum of several protocols, :math:`I(t) = \sum_p I^{(p)}(t)`.

    Parameters
    ----------
    parts:
        The protocols to add (nested :class:`Combined` are flattened). ``a + b``
        builds ``Combined((a, b))``.

    Attributes
    ----------
    neurons:
        Every stimulated neuron once, in order of first appearance; a neuron named by
        several parts receives the sum of their currents (names are compared after
        normalising numbering, ``VB1`` ≡ ``VB01``; the first spelling is kept).
    """

    parts: tuple[AbstractStimulus, ...]
    neurons: tuple[str, ...] = eqx.field(static=True)
    _columns: tuple[tuple[int, ...], ...] = eqx.field(static=True)

    def __init__(self, parts: Iterable[AbstractStimulus]) -> None:
        if isinstance(parts, AbstractStimulus):
            parts = (parts,)
        flat: list[AbstractStimulus] = []
        for p in parts:
            if isinstance(p, Combined):
                flat.extend(p.parts)
            elif isinstance(p, AbstractStimulus):
                flat.append(p)
            else:
                raise ModwormError(
                    f"`Combined.parts` must be stimulation protocols (Constant, SmoothStep, "
                    f"...); got {type(p).__name__}: {p!r}."
                )
        if not flat:
            raise ModwormError("`Combined` needs at least one protocol; got none.")
        names: list[str] = []
        keys: dict[str, int] = {}
        columns = []
        for p in flat:
            cols = []
            for n in p.neurons:
                key = normalise_name(n)
                if key not in keys:
                    keys[key] = len(names)
                    names.append(n)
                cols.append(keys[key])
            columns.append(tuple(cols))
        self.parts = tuple(flat)
        self.neurons = tuple(names)
        self._columns = tuple(columns)

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)[..., 0]
        out = jnp.zeros(t.shape + (len(self.neurons),))
        for part, cols in zip(self.parts, self._columns, strict=True):
            out = out.at[..., jnp.asarray(cols)].add(part.current_pA(t))
        return out
