"""The 279 somatic neurons of the model: names, groups, transmitters, positions."""

from __future__ import annotations

import functools
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from modworm._errors import ModwormError, UnknownNameError
from modworm.anatomy import canonical_name, two_digit_name
from modworm.data import _cect
from modworm.data._cache import cached_arrays

__all__ = ["GROUPS", "Group", "NeuronCatalogue", "catalogue"]

Group = Literal["sensory", "inter", "motor"]

#: The neuron groups, in the order used by :func:`catalogue`.
GROUPS: tuple[Group, ...] = ("sensory", "inter", "motor")

#: Nodes of the Varshney data that are not among the model's 279 neurons: the one
#: body-wall-muscle node, and VC6, which the model leaves out (MODEL.md §1).
_NOT_MODEL_NEURONS = ("BWM", "VC6")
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
        Anterior–posterior soma position (µm, head ≈ -270, the y coordinate of cect's
        c302 network). NaN where no source gives one.
    receptors : tuple of tuple of str
        Receptors each neuron expresses (WormAtlas via cect), e.g. ``"LGC-55"``.
    cell_type : tuple of str
        WormAtlas description of the cell type (e.g. ``"Motor neuron, interneuron"``).
    provenance : str
        The files and rules the catalogue was built from.
    """

    names: tuple[str, ...]
    group: tuple[Group, ...]
    neurotransmitter: tuple[str, ...]
    inhibitory: np.ndarray
    position_um: np.ndarray
    receptors: tuple[tuple[str, ...], ...]
    cell_type: tuple[str, ...]
    provenance: str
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


# --- building the catalogue from cect's files ------------------------------------------


def _first_role(description: str) -> Group | None:
    """The role a WormAtlas type description names first (sensory, inter or motor)."""
    text = description.lower()
    found = {
        g: text.find(word)
        for g, word in (("sensory", "sensory"), ("inter", "interneuron"), ("motor", "motor"))
    }
    found = {g: p for g, p in found.items() if p >= 0}
    return min(found, key=found.__getitem__) if found else None  # type: ignore[return-value]


def assign_group(description: str, in_sensory_table: bool, in_muscle_table: bool) -> Group:
    """The group rule of the catalogue (documented in ``docs/data.md``).

    1. The role named first in the WormAtlas description of the neuron's type.
    2. Except: a neuron whose description calls it sensory anywhere and which is in
       sheet ``Sensory`` of ``CElegansNeuronTables.xls`` is sensory.
    3. Without a usable description: sensory if in sheet ``Sensory``, motor if it
       makes neuromuscular junctions (sheet ``NeuronsToMuscle``), else inter.
    """
    role = _first_role(description)
    if role is None:
        return "sensory" if in_sensory_table else "motor" if in_muscle_table else "inter"
    if in_sensory_table and "sensory" in description.lower():
        return "sensory"
    return role


def _unique(values: Iterable[str]) -> list[str]:
    out: list[str] = []
    for v in values:
        if v and v not in out:
            out.append(v)
    return out


def _model_neurons(varshney_nodes: Iterable[str]) -> list[str]:
    names = [two_digit_name(n) for n in varshney_nodes if n not in _NOT_MODEL_NEURONS]
    if len(names) != _N_NEURONS or len(set(names)) != _N_NEURONS:
        raise ModwormError(
            f"cect {_cect.cect_version()}'s Varshney data gives {len(set(names))} neurons after "
            f"removing {list(_NOT_MODEL_NEURONS)}, expected {_N_NEURONS}; install cect "
            f"{_cect.CECT_VERSION_TESTED} with `pip install --no-deps "
            f"cect=={_cect.CECT_VERSION_TESTED}`."
        )
    return names


def _build_arrays() -> dict[str, np.ndarray]:
    names = _model_neurons(_cect.read_dataset_json(_cect.VARSHNEY_JSON).nodes)
    nts: dict[str, list[str]] = {n: [] for n in names}
    recs: dict[str, list[str]] = {n: [] for n in names}
    types: dict[str, list[str]] = {n: [] for n in names}
    for entity, relation, value in _cect.read_db_dump():
        name = two_digit_name(entity)
        if name not in nts:
            continue
        if relation == "Neurotransmitter":
            nts[name].append(value)
        elif relation == "Receptor":
            recs[name].append(value)
        elif relation == "type":
            types[name].append(value)
    sensory, to_muscle = _cect.read_neuron_tables()
    sensory_set = {two_digit_name(n) for n in sensory}
    muscle_set = {two_digit_name(n) for n in to_muscle}
    locations = {two_digit_name(k): v for k, v in _cect.read_nml_locations().items()}
    # c302 (optional, `pip install --no-deps c302`) has a soma position for every neuron
    locations.update({two_digit_name(k): v for k, v in _cect.read_c302_soma_positions().items()})

    cell_type = {n: "; ".join(_unique(types[n])) for n in names}
    group = {n: assign_group(cell_type[n], n in sensory_set, n in muscle_set) for n in names}
    order = sorted(names, key=lambda n: (GROUPS.index(group[n]), natural_key(n)))
    return {
        "names": np.array(order, dtype=str),
        "group": np.array([group[n] for n in order], dtype=str),
        "neurotransmitter": np.array(["+".join(sorted(_unique(nts[n]))) for n in order], dtype=str),
        "receptors": np.array([";".join(_unique(recs[n])) for n in order], dtype=str),
        "cell_type": np.array([cell_type[n] for n in order], dtype=str),
        "position_um": np.array(
            [locations[n][1] if n in locations else np.nan for n in order], dtype=np.float64
        ),
    }


_CATALOGUE_ARRAYS = (
    "names",
    "group",
    "neurotransmitter",
    "receptors",
    "cell_type",
    "position_um",
)
_SOURCES = (
    _cect.VARSHNEY_JSON,
    _cect.DB_DUMP_CSV,
    _cect.NEURON_TABLES_XLS,
    _cect.C302_NETWORK_NML,
)


def _provenance() -> str:
    d = _cect.cect_dir()
    files = "; ".join(f"cect/{s}" for s in _SOURCES)
    return (
        f"cect {_cect.cect_version()} ({d}), files: {files}. Neurons: the Varshney 2011 nodes "
        "without BWM and VC6. Neurotransmitters, receptors, cell types: WormAtlas rows of the "
        "db dump (inhibitory = GABA). Groups: first role in the WormAtlas type description; "
        "sensory if also described as sensory and in sheet 'Sensory' of "
        "CElegansNeuronTables.xls. Positions: y of the soma in c302's NeuroML2/*.cell.nml "
        "when c302 is installed, else of the single-cell populations of cect's "
        "c302_C2_FW.net.nml (NaN elsewhere)."
    )


@functools.cache
def catalogue() -> NeuronCatalogue:
    """The catalogue of the model's 279 somatic neurons (parsed once per process).

    Returns
    -------
    NeuronCatalogue
        Names, groups, neurotransmitters, inhibitory flags and positions, read from
        cect's data files (cached on disk, see ``docs/data.md``).

    Raises
    ------
    ModwormError
        If cect is not installed (``pip install --no-deps cect==0.3.5``).
    """
    sources = [_cect.cect_file(s) for s in _SOURCES] + _cect.c302_cell_files()[:1]
    a = cached_arrays("catalogue", sources, _build_arrays, required=_CATALOGUE_ARRAYS)
    nt = tuple(str(x) for x in a["neurotransmitter"])
    return NeuronCatalogue(
        names=tuple(str(x) for x in a["names"]),
        group=tuple(str(x) for x in a["group"]),  # type: ignore[arg-type]
        neurotransmitter=nt,
        inhibitory=np.array(["GABA" in t.split("+") for t in nt], dtype=bool),
        position_um=a["position_um"],
        receptors=tuple(tuple(r for r in str(x).split(";") if r) for x in a["receptors"]),
        cell_type=tuple(str(x) for x in a["cell_type"]),
        provenance=_provenance(),
    )
