"""The published connectomes and muscle counts, read from modworm's packaged files.

The files (``modworm/data/files/varshney2011.csv``, ``cook2019.csv``,
``cook2019_muscle.csv``) are made from cect's data by ``scripts/build_data.py``;
formats in ``files/README.md``.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np

from modworm._errors import ModwormError, UnknownNameError, closest_names
from modworm._names import CONNECTOMES, DEFAULT_CONNECTOME
from modworm.data._adjustments import ADJUSTED_CONNECTOMES, packaged_adjustments
from modworm.data._catalogue import catalogue
from modworm.data._connectome import Connectome
from modworm.data._naming import MUSCLE_NAMES
from modworm.data._packaged import packaged_csv, source_version, sources

__all__ = [
    "CONNECTOMES",
    "DEFAULT_CONNECTOME",
    "MuscleCounts",
    "cook2019_muscle_counts",
    "load_connectome",
]

ConnectomeName = Literal["varshney2011-adjusted", "cook2019-adjusted", "varshney2011", "cook2019"]

VARSHNEY_FILE = "varshney2011.csv"
COOK2019_FILE = "cook2019.csv"
COOK2019_MUSCLE_FILE = "cook2019_muscle.csv"
_EDGE_HEADER = ("kind", "pre", "post", "weight")
_MUSCLE_HEADER = ("neuron", "muscle", "weight")


class MuscleCounts(NamedTuple):
    """Neuron → body-wall-muscle connection weights (unscaled, unsigned).

    Attributes
    ----------
    neurons : tuple of str
        The 279 neurons (columns), in catalogue order.
    muscles : tuple of str
        The 96 muscles (rows), :data:`modworm.anatomy.MUSCLE_NAMES`.
    counts : ndarray, shape (96, 279)
        ``counts[m, j]``: weight of the chemical connections from neuron j to muscle m.
    """

    neurons: tuple[str, ...]
    muscles: tuple[str, ...]
    counts: np.ndarray


# --- reading the packaged files -----------------------------------------------------------


def cook2019_source_spreadsheet() -> str:
    """The spreadsheet cect's Cook 2019 reader reads, as recorded in ``SOURCES.json``.

    The build (``scripts/build_data.py``) reads it from cect's
    ``readers/Cook2019DataReader.py`` with ``ast`` (the last ``filename`` assignment).
    """
    return str(sources().get("cook2019_spreadsheet", ""))


def _index(name: str, where: str, row: int) -> int:
    cat = catalogue()
    try:
        return cat._index[name]
    except KeyError:
        raise ModwormError(
            f"modworm/data/files/{where}, data row {row}: unknown neuron {name!r}; "
            "reinstall modworm."
        ) from None


def _edge_arrays(fname: str) -> tuple[np.ndarray, np.ndarray]:
    """``(gap, syn)`` in catalogue order from a packaged edge list."""
    n = catalogue().n
    gap = np.zeros((n, n))
    syn = np.zeros((n, n))
    for k, (kind, pre, post, w) in enumerate(packaged_csv(fname, _EDGE_HEADER), start=1):
        i, j = _index(pre, fname, k), _index(post, fname, k)
        if kind == "syn":
            syn[i, j] = float(w)
        elif kind == "gap":
            gap[i, j] = gap[j, i] = float(w)
        else:
            raise ModwormError(
                f"modworm/data/files/{fname}, data row {k}: kind must be 'gap' or 'syn'; "
                f"got {kind!r}; reinstall modworm."
            )
    return gap, syn


# --- public loaders ------------------------------------------------------------------------


def _in_catalogue_order(c: Connectome) -> Connectome:
    cat = catalogue()
    if c.neurons == cat.names:
        return c
    order = sorted(c.neurons, key=cat.index)
    return c.reorder(order)


def _packaged_note(fname: str) -> str:
    return (
        f"; read from modworm/data/files/{fname} (made by scripts/build_data.py from "
        f"cect {source_version('cect')}; see SOURCES.json)"
    )


def _provenance_varshney() -> str:
    return (
        f"Varshney et al. 2011 (PLoS Comput Biol 7:e1001066) as shipped by cect "
        f"{source_version('cect')}: cect/cache/VarshneyDataReader.json (built by cect from "
        "data/NeuronConnect.xls), classes Generic_GJ (gap, symmetric counts) and Generic_CS "
        "(syn, row = presynaptic; number of synaptic contacts), restricted to the 279 "
        "model neurons (BWM and VC6 dropped); self-gap junctions kept; "
        "inhibitory = GABAergic (catalogue)" + _packaged_note(VARSHNEY_FILE)
    )


def _provenance_cook() -> str:
    sheet = cook2019_source_spreadsheet() or "(source spreadsheet not verified)"
    return (
        f"Cook et al. 2019 (Nature 571:63) hermaphrodite, as shipped by cect "
        f"{source_version('cect')}: cect/cache/Cook2019HermReader.json, built by cect's "
        f"readers/Cook2019HermReader.py from data/{sheet} (sheets 'hermaphrodite chemical' "
        "and 'hermaphrodite gap jn symmetric'); weights = number of EM serial sections of "
        "contact (synapse number and size), restricted to the 279 model neurons; "
        "inhibitory = GABAergic (catalogue)" + _packaged_note(COOK2019_FILE)
    )


@functools.cache
def _named(name: str) -> Connectome:
    if name == "varshney2011":
        gap, syn = _edge_arrays(VARSHNEY_FILE)
        prov = _provenance_varshney()
    else:
        gap, syn = _edge_arrays(COOK2019_FILE)
        prov = _provenance_cook()
    cat = catalogue()
    return Connectome(
        name=name,
        neurons=cat.names,
        gap=gap,
        syn=syn,
        inhibitory=cat.inhibitory,
        provenance=prov,
    )


@functools.cache
def adjusted_connectome(name: str) -> Connectome:
    """An adjusted connectome by name (``varshney2011-adjusted``, ``cook2019-adjusted``)."""
    if name not in ADJUSTED_CONNECTOMES:
        raise UnknownNameError(
            f"unknown adjusted connectome {name!r}; valid: {', '.join(ADJUSTED_CONNECTOMES)}."
        )
    adj = packaged_adjustments(name)
    return adj.apply(load_connectome(adj.base))


def load_connectome(
    spec: ConnectomeName | str | os.PathLike = DEFAULT_CONNECTOME,
) -> Connectome:
    """Load a published connectome or a connectome file, neurons in catalogue order.

    Parameters
    ----------
    spec : str or path-like
        ``"varshney2011-adjusted"`` (default): the paper's base model, Varshney et
        al. 2011 with the authors' adjustments after Haspel & O'Donovan 2011;
        ``"cook2019-adjusted"``: the authors' Cook 2019 matrices (their "updated
        connectome"). ``"varshney2011"``: Varshney et al. 2011 as published (no
        adjustments). ``"cook2019"``: Cook et al. 2019 hermaphrodite (SI 5, corrected
        July 2020), restricted to the 279 neurons. Or the path of a ``.npz`` file
        (format in :meth:`Connectome.to_npz`, read with :meth:`Connectome.from_npz`).

    Returns
    -------
    Connectome
        Counts with neurons in the order of :func:`modworm.data.catalogue`;
        ``inhibitory`` = the catalogue's GABAergic neurons (for a file: its own
        ``inhibitory`` array if present).

    Raises
    ------
    UnknownNameError
        If ``spec`` is neither a known name nor an existing file.
    """
    if isinstance(spec, os.PathLike):
        return _in_catalogue_order(Connectome.from_npz(spec))
    if not isinstance(spec, str):
        raise ModwormError(
            f"load_connectome: spec must be a name ({', '.join(CONNECTOMES)}) or a path; "
            f"got {spec!r}."
        )
    key = spec.strip().lower()
    if key in ADJUSTED_CONNECTOMES:
        return _in_catalogue_order(adjusted_connectome(key))
    if key in CONNECTOMES:
        return _named(key)
    if key.endswith(".npz") or Path(spec).exists():
        return _in_catalogue_order(Connectome.from_npz(spec))
    near = closest_names(spec, CONNECTOMES)
    hint = f" (did you mean {', '.join(repr(n) for n in near)}?)" if near else ""
    raise UnknownNameError(
        f"unknown connectome {spec!r}{hint}; valid choices: "
        f"{', '.join(repr(n) for n in CONNECTOMES)}, or the path of a .npz connectome file."
    )


def cook2019_muscle_counts() -> MuscleCounts:
    """Cook et al. 2019 neuron → body-wall-muscle connection weights.

    Returns
    -------
    MuscleCounts
        ``(neurons, muscles, counts)``: the 279 neurons in catalogue order, the 96
        :data:`~modworm.anatomy.MUSCLE_NAMES`, and ``counts`` (96 × 279, read-only),
        where ``counts[m, j]`` is the weight of the chemical connections
        (``Generic_CS``) from neuron j to muscle m in cect's Cook 2019 hermaphrodite
        data: the number of EM serial sections showing the neuromuscular contact
        (synapse number and size). ``MVL24``, which the data (and the animal) lack,
        is a zero row. The numbers are not scaled or signed.
    """
    return MuscleCounts(neurons=catalogue().names, muscles=MUSCLE_NAMES, counts=_muscle_counts())


@functools.cache
def _muscle_counts() -> np.ndarray:
    fname = COOK2019_MUSCLE_FILE
    row = {m: i for i, m in enumerate(MUSCLE_NAMES)}
    counts = np.zeros((len(MUSCLE_NAMES), catalogue().n))
    for k, (neuron, muscle, w) in enumerate(packaged_csv(fname, _MUSCLE_HEADER), start=1):
        if muscle not in row:
            raise ModwormError(
                f"modworm/data/files/{fname}, data row {k}: unknown muscle {muscle!r}; "
                "reinstall modworm."
            )
        counts[row[muscle], _index(neuron, fname, k)] = float(w)
    counts.setflags(write=False)
    return counts


def _clear_memory_caches() -> None:
    """Forget what this process has read; for tests."""
    _named.cache_clear()
    _muscle_counts.cache_clear()
    adjusted_connectome.cache_clear()
    catalogue.cache_clear()
