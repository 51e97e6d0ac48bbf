"""Canonical names of *C. elegans* neurons and body-wall muscles, checked against the
catalogue.

The spelling rules (two-digit motor-neuron classes such as ``VB01``, one-digit input
accepted; the 96 muscle names segment-major, docs/equations.md §4) live in
``modworm/data/_naming.py``, which names the data files by them; this module re-exports
them and adds the catalogue as the default list of valid names. Nothing here reads files
at import: :func:`canonical_name` without ``valid`` checks against the 279 neurons of
:func:`modworm.data.catalogue`, which reads the packaged data the first time it is called.
"""

from __future__ import annotations

from collections.abc import Iterable

from modworm.data import catalogue
from modworm.data._naming import (
    MUSCLE_NAMES,
    MUSCLE_QUADRANTS,
    NUMBERED_CLASSES,
    canonical_muscle_name,
    cect_name,
    two_digit_name,
)
from modworm.data._naming import canonical_name as _canonical_name

__all__ = [
    "MUSCLE_NAMES",
    "MUSCLE_QUADRANTS",
    "NUMBERED_CLASSES",
    "canonical_muscle_name",
    "canonical_name",
    "cect_name",
    "two_digit_name",
]


def canonical_name(name: str, valid: Iterable[str] | None = None, *, what: str = "neuron") -> str:
    """The canonical name of a neuron, checked against a list of valid names.

    Parameters
    ----------
    name : str
        A neuron name in any letter case, numbered classes with one or two digits
        (``"vb1"``, ``"VB01"``, ``"avaL"``).
    valid : iterable of str, optional
        The names to accept. Default: the 279 somatic neurons of
        :func:`modworm.data.catalogue` (reads cect's data on first use).
    what : str
        What the name denotes, used in the error message.

    Returns
    -------
    str
        The matching entry of ``valid`` (e.g. ``"VB01"``, ``"AVAL"``).

    Raises
    ------
    UnknownNameError
        If no valid name matches. The message lists the closest valid names, e.g.
        ``unknown neuron 'AVAX'; did you mean 'AVAL', 'AVAR', ...?``.
    """
    if valid is None:
        valid = catalogue().names  # read from the packaged files on first use
    return _canonical_name(name, valid, what=what)
