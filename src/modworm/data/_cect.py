"""Finding cect's shipped data files and reading them, without importing cect.

cect (the OpenWorm ConnectomeToolbox, MIT licence) ships the published datasets
modworm uses. Importing cect pulls pandas, plotly and more, and its readers print.
So modworm only locates the installed package (``importlib.util.find_spec`` does not
execute it) and parses the files itself with the standard library, NumPy and xlrd.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError

CECT_VERSION_TESTED = "0.3.5"
_INSTALL_HINT = (
    f"run `pip install --no-deps cect=={CECT_VERSION_TESTED}` (modworm reads cect's data files "
    "and needs none of its dependencies)"
)

#: Files used, relative to the installed ``cect`` package folder.
VARSHNEY_JSON = "cache/VarshneyDataReader.json"
COOK2019_HERM_JSON = "cache/Cook2019HermReader.json"
COOK2019_READER = "readers/Cook2019DataReader.py"
DB_DUMP_CSV = "data/Modified celegans db dump.csv"
NEURON_TABLES_XLS = "data/CElegansNeuronTables.xls"
C302_NETWORK_NML = "data/NeuroML/c302_C2_FW.net.nml"

_NEUROML_NS = "{http://www.neuroml.org/schema/neuroml2}"


def cect_dir() -> Path:
    """The folder of the installed ``cect`` package (without importing it).

    Raises
    ------
    ModwormError
        If cect is not installed.
    """
    try:
        spec = importlib.util.find_spec("cect")
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.submodule_search_locations:
        raise ModwormError(f"the connectome data package cect is not installed; {_INSTALL_HINT}.")
    return Path(list(spec.submodule_search_locations)[0])


def cect_version() -> str:
    """The installed cect version from its package metadata (``"unknown"`` if absent)."""
    import importlib.metadata

    try:
        return importlib.metadata.version("cect")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def cect_file(relative: str) -> Path:
    """The path of one of cect's data files; a clear error if it is missing."""
    path = cect_dir() / relative
    if not path.is_file():
        raise ModwormError(
            f"cect {cect_version()} at {str(cect_dir())!r} lacks the data file {relative!r}; "
            f"modworm was written against cect {CECT_VERSION_TESTED}: {_INSTALL_HINT}."
        )
    return path


@dataclass(frozen=True)
class CectDataset:
    """One of cect's cached ``ConnectomeDataset`` JSON files, parsed."""

    nodes: tuple[str, ...]
    connections: Mapping[str, np.ndarray]  # synapse class -> (n, n), row = pre, column = post
    summary: str


def read_dataset_json(relative: str) -> CectDataset:
    """Read a cect ``cache/*Reader.json`` file: ``nodes`` plus an n×n matrix per class."""
    path = cect_file(relative)
    try:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
        nodes = tuple(str(n) for n in d["nodes"])
        conns = {str(k): np.asarray(v, dtype=np.float64) for k, v in d["connections"].items()}
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ModwormError(f"cect data file {str(path)!r} could not be read: {e}") from None
    n = len(nodes)
    for k, a in conns.items():
        if a.shape != (n, n):
            raise ModwormError(
                f"cect data file {str(path)!r}: connection class {k!r} has shape {a.shape}, "
                f"expected ({n}, {n}) for its {n} nodes."
            )
    return CectDataset(nodes=nodes, connections=conns, summary=str(d.get("summary", "")))


def read_db_dump() -> list[tuple[str, str, str]]:
    """Rows ``(entity, relationship, value)`` of cect's ``Modified celegans db dump.csv``.

    Relationships in cect 0.3.5: ``Neurotransmitter``, ``Neuropeptide``, ``Receptor``,
    ``Innexin`` and ``type`` (the WormAtlas description of the cell type).
    """
    path = cect_file(DB_DUMP_CSV)
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header or [h.strip() for h in header[:3]] != ["Entity1", "Relationship", "Entity2"]:
            raise ModwormError(
                f"cect data file {str(path)!r} has an unexpected header {header!r}; "
                "expected Entity1,Relationship,Entity2,..."
            )
        for r in reader:
            if len(r) >= 3 and r[0].strip():
                rows.append((r[0].strip(), r[1].strip(), r[2].strip()))
    return rows


def read_neuron_tables() -> tuple[list[str], list[str]]:
    """Neuron columns of sheets ``Sensory`` and ``NeuronsToMuscle`` of the neuron tables."""
    import xlrd  # a declared dependency, imported only when needed

    path = cect_file(NEURON_TABLES_XLS)
    book = xlrd.open_workbook(str(path), on_demand=True)
    try:
        out = []
        for sheet_name in ("Sensory", "NeuronsToMuscle"):
            sheet = book.sheet_by_name(sheet_name)
            col = sheet.col_values(0)
            if not col or str(col[0]).strip() != "Neuron":
                raise ModwormError(
                    f"cect data file {str(path)!r}: sheet {sheet_name!r} does not start with a "
                    f"'Neuron' column (got {col[:1]!r})."
                )
            out.append([str(v).strip() for v in col[1:] if str(v).strip()])
    finally:
        book.release_resources()
    return out[0], out[1]


def read_nml_locations() -> dict[str, tuple[float, float, float]]:
    """Cell locations ``(x, y, z)`` in µm of the single-cell populations of c302_C2_FW.

    Each ``<population id=CELL size="1">`` of the c302-generated network holds one
    ``<instance>`` with a ``<location x y z>``; y is the anterior–posterior axis.
    """
    path = cect_file(C302_NETWORK_NML)
    root = ET.parse(path).getroot()
    out: dict[str, tuple[float, float, float]] = {}
    for pop in root.iter(f"{_NEUROML_NS}population"):
        instances = pop.findall(f"{_NEUROML_NS}instance")
        if len(instances) != 1:
            continue  # populations of several cells do not name the cell of each instance
        loc = instances[0].find(f"{_NEUROML_NS}location")
        if loc is None:
            continue
        try:
            xyz = tuple(float(loc.get(a, "nan")) for a in ("x", "y", "z"))
        except ValueError:
            continue
        if all(math.isfinite(v) for v in xyz):
            out[str(pop.get("id"))] = xyz  # type: ignore[assignment]
    return out


def c302_dir() -> Path | None:
    """The folder of the installed ``c302`` package, or ``None`` (never imported: its
    ``__init__`` pulls pyNeuroML)."""
    try:
        spec = importlib.util.find_spec("c302")
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0])


def c302_cell_files() -> list[Path]:
    """c302's per-neuron NeuroML files (``NeuroML2/<CELL>.cell.nml``); empty without c302."""
    d = c302_dir()
    if d is None:
        return []
    return sorted((d / "NeuroML2").glob("*.cell.nml"))


def read_c302_soma_positions() -> dict[str, tuple[float, float, float]]:
    """Soma positions ``(x, y, z)`` (µm) from c302's cell files: the proximal point of
    each cell's first segment (the soma); y is the anterior–posterior axis."""
    out: dict[str, tuple[float, float, float]] = {}
    for path in c302_cell_files():
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError:
            continue
        seg = next(root.iter(f"{_NEUROML_NS}segment"), None)
        prox = None if seg is None else seg.find(f"{_NEUROML_NS}proximal")
        if prox is None:
            continue
        try:
            xyz = tuple(float(prox.get(a, "nan")) for a in ("x", "y", "z"))
        except ValueError:
            continue
        if all(math.isfinite(v) for v in xyz):
            out[path.name.removesuffix(".cell.nml")] = xyz  # type: ignore[assignment]
    return out
