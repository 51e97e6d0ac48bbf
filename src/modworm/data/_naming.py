"""Canonical names of *C. elegans* neurons and body-wall muscles: the spelling rules (private).

modworm prints numbered motor-neuron classes with two digits (``VB01``, ``DD06``,
``AS11``, ``VA12``) and reads both that form and the one-digit form cect and most
datasets use (``VB1``), in any letter case. Every other neuron name (``AVAL``,
``PLMR``, ``RIS``) is written as in WormAtlas and cect.

Body-wall muscles are named ``M`` + quadrant (``DL``, ``DR``, ``VL``, ``VR``: dorsal or
ventral, left or right) + a two-digit number from head (01) to tail (24).
:data:`MUSCLE_NAMES` lists the 96 names segment-major, the row order of the
neuron-to-muscle map (docs/equations.md §4). ``MVL24`` does not exist in the animal. It is
kept so that every segment has four rows; its row is always zero.

The rules themselves, without data: :mod:`modworm.data` spells the names of its files
with them, and :mod:`modworm.anatomy` (the public face) adds the default list of
valid neurons, the catalogue. Nothing here reads files.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from modworm._errors import NEURON_LISTING, UnknownNameError, name_hint

__all__ = [
    "MUSCLE_NAMES",
    "MUSCLE_QUADRANTS",
    "NUMBERED_CLASSES",
    "canonical_muscle_name",
    "canonical_name",
    "cect_name",
    "two_digit_name",
]

#: Neuron classes whose members are numbered along the body (VA1..VA12, DD1..DD6, ...).
NUMBERED_CLASSES: tuple[str, ...] = ("VA", "VB", "VC", "VD", "DA", "DB", "DD", "AS")

#: Muscle quadrants in the order used within each segment of :data:`MUSCLE_NAMES`.
MUSCLE_QUADRANTS: tuple[str, ...] = ("MDL", "MDR", "MVL", "MVR")

#: The 96 body-wall muscle names in segment-major order: MDL01, MDR01, MVL01, MVR01, MDL02, ...
MUSCLE_NAMES: tuple[str, ...] = tuple(
    f"{quadrant}{segment:02d}" for segment in range(1, 25) for quadrant in MUSCLE_QUADRANTS
)

_NUMBERED = re.compile(r"^(" + "|".join(NUMBERED_CLASSES) + r")0*([0-9]+)$", re.IGNORECASE)
_MUSCLE = re.compile(r"^(MDL|MDR|MVL|MVR)0*([0-9]+)$", re.IGNORECASE)


def two_digit_name(name: str) -> str:
    """Spell a neuron name in modworm's form, without checking that the neuron exists.

    Parameters
    ----------
    name : str
        A neuron name such as ``"VB1"``, ``"vb01"`` or ``"AVAL"``.

    Returns
    -------
    str
        For a numbered class (:data:`NUMBERED_CLASSES`): upper case with a two-digit
        number (``"VB1"`` → ``"VB01"``). Any other name is returned stripped of
        surrounding spaces but otherwise unchanged.
    """
    if not isinstance(name, str):
        raise UnknownNameError(f"a neuron name must be a string; got {name!r}.")
    s = name.strip()
    m = _NUMBERED.match(s)
    if m:
        return f"{m.group(1).upper()}{int(m.group(2)):02d}"
    return s


def cect_name(name: str) -> str:
    """The spelling cect (and most datasets) use: numbered classes without a leading zero.

    Parameters
    ----------
    name : str
        A neuron name in either spelling (``"VB01"`` or ``"VB1"``).

    Returns
    -------
    str
        ``"VB01"`` → ``"VB1"``, ``"AS11"`` → ``"AS11"``; other names unchanged (upper
        case for numbered classes).
    """
    s = two_digit_name(name)
    m = _NUMBERED.match(s)
    if m:
        return f"{m.group(1)}{int(m.group(2))}"
    return s


def _lookup(spelled: str, original: str, valid: Iterable[str], what: str) -> str:
    valid = tuple(valid)
    if spelled in valid:
        return spelled
    by_upper = {v.upper(): v for v in valid}
    hit = by_upper.get(spelled.upper())
    if hit is not None:
        return hit
    if what == "neuron":
        listing = NEURON_LISTING
    elif what == "body-wall muscle":
        listing = "the 96 names are modworm.anatomy.MUSCLE_NAMES (MDL01 … MVR24)"
    else:
        listing = ""
    hint = name_hint(spelled, valid, what=f"{what} name", listing=listing)
    raise UnknownNameError(f"unknown {what} {original!r}; {hint}")


def canonical_name(name: str, valid: Iterable[str], *, what: str = "neuron") -> str:
    """The entry of ``valid`` that ``name`` spells (:func:`modworm.anatomy.canonical_name`
    with the list given)."""
    return _lookup(two_digit_name(name), name, valid, what)


def canonical_muscle_name(name: str) -> str:
    """The canonical name of a body-wall muscle (``"mdl1"`` → ``"MDL01"``).

    Parameters
    ----------
    name : str
        A muscle name such as ``"MVR7"``, ``"mvr07"`` or ``"MDL24"``.

    Returns
    -------
    str
        An entry of :data:`MUSCLE_NAMES`.

    Raises
    ------
    UnknownNameError
        If the name is not one of the 96 body-wall muscles; lists the closest names.
    """
    if not isinstance(name, str):
        raise UnknownNameError(f"a muscle name must be a string; got {name!r}.")
    s = name.strip()
    m = _MUSCLE.match(s)
    if m:
        s = f"{m.group(1).upper()}{int(m.group(2)):02d}"
    return _lookup(s, name, MUSCLE_NAMES, "body-wall muscle")
