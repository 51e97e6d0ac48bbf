"""Canonical names of *C. elegans* neurons and body-wall muscles.

modworm prints numbered motor-neuron classes with two digits (``VB01``, ``DD06``,
``AS11``, ``VA12``) and reads both that form and the one-digit form cect and most
datasets use (``VB1``), in any letter case. Every other neuron name (``AVAL``,
``PLMR``, ``RIS``) is written as in WormAtlas and cect.

Body-wall muscles are named ``M`` + quadrant (``DL``, ``DR``, ``VL``, ``VR``: dorsal or
ventral, left or right) + a two-digit number from head (01) to tail (24).
:data:`MUSCLE_NAMES` lists the 96 names segment-major, the row order of the
neuron-to-muscle map (docs/equations.md §4). ``MVL24`` does not exist in the animal. It is
kept so that every segment has four rows; its row is always zero.

Nothing here reads files at import. :func:`canonical_name` without ``valid`` checks
against the 279 neurons of :func:`modworm.data.catalogue`, which reads cect's data
the first time it is called. The spelling rules live in ``modworm/data/_naming.py``
(the data files are named by them); this module adds the catalogue as the default.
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
