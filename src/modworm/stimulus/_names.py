"""Neuron-name normalisation used to place stimulus currents in a neuron order.

Two spellings of numbered classes are in use: two-digit (``VB01``, the reference
order of docs/equations.md §1) and one-digit (``VB1``, cect). Names are matched by equality
after writing the class number with two digits, using :mod:`modworm.anatomy`.
"""

from __future__ import annotations

from modworm.anatomy import two_digit_name

__all__: list[str] = []


def normalise_name(name: str) -> str:
    """``name`` with a numbered class written with two digits (``VB1`` → ``VB01``)."""
    return two_digit_name(name)
