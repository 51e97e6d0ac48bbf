"""Muscle maps by name: the reference map (default), the public maps, or a file."""

from __future__ import annotations

import functools
import os
from pathlib import Path

from modworm._errors import ModwormError, UnknownNameError, closest_names
from modworm._names import DEFAULT_MUSCLE_MAP, MUSCLE_MAPS  # the one list (and --help's)
from modworm.muscle._map import MuscleMap

__all__ = ["DEFAULT_MUSCLE_MAP", "MUSCLE_MAPS", "load_muscle_map", "reference_map"]


@functools.cache
def reference_map() -> MuscleMap:
    """The reference map of the paper's base model, rebuilt from public data.

    Built by :func:`modworm.muscle._reference.reference_map_from_tables` from the
    packaged WormAtlas ``NeuronsToMuscle`` table and Varshney's NMJ counts, plus the
    documented residual edits (``modworm/data/files/muscle_map_reference_edits.csv``);
    see ``docs/muscles.md``.
    """
    from modworm.muscle._reference import packaged_reference_map

    return packaged_reference_map()


def load_muscle_map(spec: str | os.PathLike | MuscleMap = DEFAULT_MUSCLE_MAP) -> MuscleMap:
    """A neuron-to-muscle map by name, from a file, or as given.

    Parameters
    ----------
    spec : str, path-like or MuscleMap
        ``"reference"`` (default): the map of the paper's base model, rebuilt from
        public data. ``"cook2019"``, ``"wormatlas"``: the public maps of
        :func:`modworm.muscle.public_map` with their default scales. A path: a
        muscle-map ``.npz`` file (:meth:`MuscleMap.from_npz`). A :class:`MuscleMap` is
        returned as it is.

    Raises
    ------
    UnknownNameError
        If ``spec`` is neither a known name nor an existing file (closest names listed).
    """
    if isinstance(spec, MuscleMap):
        return spec
    if isinstance(spec, os.PathLike):
        return MuscleMap.from_npz(spec)
    if not isinstance(spec, str):
        raise ModwormError(
            f"load_muscle_map: expected a name ({', '.join(MUSCLE_MAPS)}), a .npz path or a "
            f"MuscleMap; got {type(spec).__name__}."
        )
    key = spec.strip().lower()
    if key == "reference":
        return reference_map()
    if key in MUSCLE_MAPS:
        return MuscleMap.public(key)  # type: ignore[arg-type]
    if key.endswith(".npz") or Path(spec).exists():
        return MuscleMap.from_npz(spec)
    near = closest_names(spec, MUSCLE_MAPS)
    hint = f" (did you mean {', '.join(repr(n) for n in near)}?)" if near else ""
    raise UnknownNameError(
        f"unknown muscle map {spec!r}{hint}; valid choices: "
        f"{', '.join(repr(n) for n in MUSCLE_MAPS)}, or the path of a muscle-map .npz file."
    )
