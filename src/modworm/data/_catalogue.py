"""The 279 somatic neurons of the model: names, groups, transmitters, positions."""

from __future__ import annotations

import functools
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from modworm._errors import ModwormError, UnknownNameError
from modworm.data._naming import canonical_name, two_digit_name
from modworm.data._packaged import packaged_csv, source_version

__all__ = ["GROUPS", "Group", "NeuronCatalogue", "catalogue"]

Group = Literal["sensory", "inter", "motor"]

#: The neuron groups, in the order used by :func:`catalogue`.
GROUPS: tuple[Group, ...] = ("sensory", "inter", "motor")

_N_NEURONS = 279


def natural_key(name: str) -> tuple:
    """Sort key that orders digits by value: ``AS2`` before ``AS10``."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"([0-9]+)", name))


def _as_tuple(a: Iterable) -> tuple[str, ...]:
    return tuple(str(x) for x in a)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)  # a private copy
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class NeuronCatalogue:
    """The model's 279 somatic neurons and what is known about each.

    All per-neuron fields follow the order of :attr:`names`: by group (sensory,
    inter, motor), then natural name order within a group (``AS01``, ``AS02``, …).
    Get the catalogue with :func:`catalogue`; it is immutable (arrays are read-only).

    Attributes
    ----------
    names : tuple of str
        Canonical names (two-digit numbering: ``VB01``).
    group : tuple of {"sensory", "inter", "motor"}
        Group of each neuron (rule in ``docs/data.md``).
    neurotransmitter : tuple of str
        Neurotransmitter(s) from WormAtlas via cect, sorted and joined with ``"+"``
        when there are several (``"Glutamate+Serotonin"``); ``""`` where none is listed.
    inhibitory : ndarray of bool, shape (n,)
        GABAergic neurons: the inhibitory (E = -48 mV) set of the base model.
    position_um : ndarray of float64, shape (n,)
        Anterior–posterior soma position (µm, head ≈ -270: the y coordinate of the
        soma in c302's NeuroML cell files). NaN where no source gives one (none, with
        the packaged data).
    receptors : tuple of tuple of str
        Receptors each neuron expresses (WormAtlas via cect), e.g. ``"LGC-55"``.
    cell_type : tuple of str
        WormAtlas description of the cell type (e.g. ``"Motor neuron, interneuron"``).
    provenance : str
        The files and rules the catalogue was built from.
    soma_um : ndarray of float64, shape (n, 3), or None
        The soma's position in c302's NeuroML cell files (µm; columns x left–right,
        y anterior–posterior as :attr:`position_um`, z dorsoventral); None when not given.
    """

    names: tuple[str, ...]
    group: tuple[Group, ...]
    neurotransmitter: tuple[str, ...]
    inhibitory: np.ndarray
    position_um: np.ndarray
    receptors: tuple[tuple[str, ...], ...]
    cell_type: tuple[str, ...]
    provenance: str
    soma_um: np.ndarray | None = None
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = len(self.names)
        set_ = functools.partial(object.__setattr__, self)
        set_("names", _as_tuple(self.names))
        set_("group", _as_tuple(self.group))
        set_("neurotransmitter", _as_tuple(self.neurotransmitter))
        set_("cell_type", _as_tuple(self.cell_type))
        set_("receptors", tuple(_as_tuple(r) for r in self.receptors))
        set_("inhibitory", _readonly(np.asarray(self.inhibitory, dtype=bool)))
        set_("position_um", _readonly(np.asarray(self.position_um, dtype=np.float64)))
        if self.soma_um is not None:
            set_("soma_um", _readonly(np.asarray(self.soma_um, dtype=np.float64)))
            if self.soma_um.shape != (n, 3):
                raise ModwormError(
                    f"NeuronCatalogue.soma_um must have shape ({n}, 3); got {self.soma_um.shape}."
                )
        for fname in ("group", "neurotransmitter", "cell_type", "receptors"):
            if len(getattr(self, fname)) != n:
                raise ModwormError(f"NeuronCatalogue.{fname} must have {n} entries.")
        for fname in ("inhibitory", "position_um"):
            if getattr(self, fname).shape != (n,):
                raise ModwormError(
                    f"NeuronCatalogue.{fname} must have shape ({n},); "
                    f"got {getattr(self, fname).shape}."
                )
        bad = sorted(set(self.group) - set(GROUPS))
        if bad:
            raise ModwormError(f"NeuronCatalogue.group has unknown groups {bad}; use {GROUPS}.")
        if len(set(self.names)) != n:
            raise ModwormError("NeuronCatalogue.names has duplicates.")
        set_("_index", {name: i for i, name in enumerate(self.names)})

    @property
    def n(self) -> int:
        """Number of neurons (279)."""
        return len(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        try:
            self.canonical(name)
        except UnknownNameError:
            return False
        return True

    def __repr__(self) -> str:
        counts = ", ".join(f"{g} {self.group.count(g)}" for g in GROUPS)
        return (
            f"NeuronCatalogue({self.n} neurons: {counts}; {int(self.inhibitory.sum())} inhibitory)"
        )

    def canonical(self, name: str) -> str:
        """The catalogue's spelling of ``name`` (``"vb1"`` → ``"VB01"``).

        Raises
        ------
        UnknownNameError
            If it is not one of the 279 neurons; the message lists the closest names.
        """
        spelled = two_digit_name(name)
        if spelled in self._index:
            return spelled
        return canonical_name(name, valid=self.names)

    def index(self, name: str) -> int:
        """Position of neuron ``name`` in :attr:`names` (any accepted spelling)."""
        return self._index[self.canonical(name)]

    def indices(self, names: Iterable[str]) -> np.ndarray:
        """Positions of several neurons in :attr:`names` (int array, in the given order)."""
        if isinstance(names, str):
            names = [names]
        return np.array([self.index(n) for n in names], dtype=np.intp)

    def in_group(self, group: Group) -> tuple[str, ...]:
        """Names of the neurons of one group, in catalogue order."""
        if group not in GROUPS:
            raise ModwormError(f"group must be one of {GROUPS}; got {group!r}.")
        return tuple(n for n, g in zip(self.names, self.group, strict=True) if g == group)

    def expressing(self, receptor: str) -> tuple[str, ...]:
        """Names of the neurons listed as expressing ``receptor`` (e.g. ``"LGC-55"``)."""
        r = receptor.strip().upper()
        return tuple(
            n
            for n, rs in zip(self.names, self.receptors, strict=True)
            if r in (x.upper() for x in rs)
        )


# --- reading the packaged catalogue ---------------------------------------------------------

CATALOGUE_FILE = "catalogue.csv"
_HEADER = (
    "name",
    "group",
    "neurotransmitter",
    "inhibitory",
    "receptors",
    "cell_type",
    "soma_x_um",
    "soma_y_um",
    "soma_z_um",
)


def _provenance() -> str:
    cect, c302 = source_version("cect"), source_version("c302")
    return (
        f"cect {cect} and c302 {c302} (via modworm/data/files/{CATALOGUE_FILE}, made by "
        "scripts/build_data.py; see SOURCES.json), files: cect/cache/VarshneyDataReader.json; "
        "cect/data/Modified celegans db dump.csv; cect/data/CElegansNeuronTables.xls; "
        "c302/NeuroML2/*.cell.nml. Neurons: the Varshney 2011 nodes without BWM and VC6. "
        "Neurotransmitters, receptors, cell types: WormAtlas rows of the db dump "
        "(inhibitory = GABA). Groups: first role in the WormAtlas type description; sensory "
        "if also described as sensory and in sheet 'Sensory' of CElegansNeuronTables.xls. "
        "Positions: y of the soma (proximal point of the first segment) in c302's "
        "NeuroML2/<CELL>.cell.nml."
    )


def _float(s: str) -> float:
    return float(s) if s else np.nan


@functools.cache
def catalogue() -> NeuronCatalogue:
    """The catalogue of the model's 279 somatic neurons (read once per process).

    Returns
    -------
    NeuronCatalogue
        Names, groups, neurotransmitters, inhibitory flags and positions, read from
        the packaged ``modworm/data/files/catalogue.csv`` (made from cect and c302 by
        ``scripts/build_data.py``; see ``docs/data.md``).
    """
    rows = packaged_csv(CATALOGUE_FILE, _HEADER)
    if len(rows) != _N_NEURONS:
        raise ModwormError(
            f"modworm/data/files/{CATALOGUE_FILE} lists {len(rows)} neurons, expected "
            f"{_N_NEURONS}; reinstall modworm."
        )
    return NeuronCatalogue(
        names=tuple(r[0] for r in rows),
        group=tuple(r[1] for r in rows),  # type: ignore[arg-type]
        neurotransmitter=tuple(r[2] for r in rows),
        inhibitory=np.array([r[3] == "1" for r in rows], dtype=bool),
        position_um=np.array([_float(r[7]) for r in rows], dtype=np.float64),
        receptors=tuple(tuple(x for x in r[4].split(";") if x) for r in rows),
        cell_type=tuple(r[5] for r in rows),
        provenance=_provenance(),
        soma_um=np.array([[_float(x) for x in r[6:9]] for r in rows], dtype=np.float64),
    )
