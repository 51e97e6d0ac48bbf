"""Build modworm's packaged data files (``modworm/data/files/``) from cect and c302.

Build-time only: run ``python scripts/build_data.py`` (needs cect 0.3.5, c302 0.12.1
and xlrd; see :mod:`modworm.data._cect`). Nothing here runs when modworm is used;
the run-time loaders read the files this module writes.

The output is byte-identical on every run: rows in a fixed order, no timestamps,
numbers written by :func:`format_number`. Each file's format is described in
``files/README.md`` and in its own ``#`` header lines. Only the files named in
:data:`OUTPUT_FILES` are written; other files of the folder (``adjustments/``,
``muscle_map_reference_edits.csv``, ``README.md``) are never touched.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError
from modworm.data import _cect
from modworm.data._cect import SourceDirs
from modworm.data._naming import MUSCLE_NAMES, two_digit_name

__all__ = [
    "OUTPUT_FILES",
    "BuiltData",
    "assign_group",
    "build",
    "collect",
    "format_number",
    "render",
]

#: The files this module writes, in ``modworm/data/files/``.
OUTPUT_FILES: tuple[str, ...] = (
    "catalogue.csv",
    "varshney2011.csv",
    "cook2019.csv",
    "cook2019_muscle.csv",
    "wormatlas_neurons_to_muscle.csv",
    "varshney_nmj.csv",
    "SOURCES.json",
)

#: Version of the file formats (first line of each CSV file).
FORMAT = 1

GENERATOR = "scripts/build_data.py (modworm.data._build)"

GROUPS = ("sensory", "inter", "motor")

#: Nodes of the Varshney data that are not among the model's 279 neurons: the one
#: body-wall-muscle node, and VC6, which the model leaves out (docs/equations.md §1).
NOT_MODEL_NEURONS = ("BWM", "VC6")
N_NEURONS = 279

GAP_CLASS = "Generic_GJ"
SYN_CLASS = "Generic_CS"

WORMATLAS_SHEET = "NeuronsToMuscle"
WORMATLAS_COLUMNS = ("Neuron", "Muscle", "Number of Connections", "Neurotransmitter")
NMJ_COLUMNS = ("Neuron 1", "Neuron 2", "Type", "Nbr")


# --- the group rule of the catalogue ---------------------------------------------------------


def natural_key(name: str) -> tuple:
    """Sort key that orders digits by value: ``AS2`` before ``AS10``."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"([0-9]+)", name))


def _first_role(description: str) -> str | None:
    """The role a WormAtlas type description names first (sensory, inter or motor)."""
    text = description.lower()
    found = {
        g: text.find(word)
        for g, word in (("sensory", "sensory"), ("inter", "interneuron"), ("motor", "motor"))
    }
    found = {g: p for g, p in found.items() if p >= 0}
    return min(found, key=found.__getitem__) if found else None


def assign_group(description: str, in_sensory_table: bool, in_muscle_table: bool) -> str:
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


# --- collecting the data -------------------------------------------------------------------


@dataclass(frozen=True)
class BuiltData:
    """Everything the packaged files hold, parsed from cect and c302 (before formatting).

    The run-time loaders must reproduce these values exactly (tested).
    """

    versions: dict[str, str]
    names: tuple[str, ...]  # catalogue order
    group: tuple[str, ...]
    neurotransmitter: tuple[str, ...]
    inhibitory: tuple[bool, ...]
    receptors: tuple[tuple[str, ...], ...]
    cell_type: tuple[str, ...]
    soma_um: np.ndarray  # (279, 3) x, y, z; NaN where unknown
    connectomes: dict[str, tuple[np.ndarray, np.ndarray]]  # name -> (gap, syn), catalogue order
    cook2019_muscle_counts: np.ndarray  # (96, 279)
    absent_muscles: tuple[str, ...]
    wormatlas: _cect.Sheet
    varshney_nmj: _cect.Sheet
    cook2019_spreadsheet: str
    used: dict[str, tuple[str, ...]]  # output file -> source files read for it


def _model_neurons(varshney_nodes: Iterable[str], version: str) -> list[str]:
    names = [two_digit_name(n) for n in varshney_nodes if n not in NOT_MODEL_NEURONS]
    if len(names) != N_NEURONS or len(set(names)) != N_NEURONS:
        raise ModwormError(
            f"cect {version}'s Varshney data gives {len(set(names))} neurons after removing "
            f"{list(NOT_MODEL_NEURONS)}, expected {N_NEURONS}; {_cect.INSTALL_HINT}."
        )
    return names


def _catalogue(src: SourceDirs) -> dict:
    version = src.version("cect")
    ds = _cect.read_dataset_json(src, _cect.VARSHNEY_JSON)
    names = _model_neurons(ds.nodes, version)
    nts: dict[str, list[str]] = {n: [] for n in names}
    recs: dict[str, list[str]] = {n: [] for n in names}
    types: dict[str, list[str]] = {n: [] for n in names}
    for entity, relation, value in _cect.read_db_dump(src):
        name = two_digit_name(entity)
        if name not in nts:
            continue
        if relation == "Neurotransmitter":
            nts[name].append(value)
        elif relation == "Receptor":
            recs[name].append(value)
        elif relation == "type":
            types[name].append(value)
    where = f"cect/{_cect.NEURON_TABLES_XLS}"
    sensory = _cect.sheet_column(
        _cect.read_sheet(src, _cect.NEURON_TABLES_XLS, "Sensory"), "Neuron", where
    )
    to_muscle = _cect.sheet_column(
        _cect.read_sheet(src, _cect.NEURON_TABLES_XLS, WORMATLAS_SHEET), "Neuron", where
    )
    sensory_set = {two_digit_name(n) for n in sensory}
    muscle_set = {two_digit_name(n) for n in to_muscle}
    locations = {two_digit_name(k): v for k, v in _cect.read_nml_locations(src).items()}
    # c302 has a soma position for every neuron; it overrides the 39 of the network file
    locations.update({two_digit_name(k): v for k, v in _cect.read_c302_soma_positions(src).items()})

    cell_type = {n: "; ".join(_unique(types[n])) for n in names}
    group = {n: assign_group(cell_type[n], n in sensory_set, n in muscle_set) for n in names}
    order = sorted(names, key=lambda n: (GROUPS.index(group[n]), natural_key(n)))
    nt = tuple("+".join(sorted(_unique(nts[n]))) for n in order)
    return {
        "names": tuple(order),
        "group": tuple(group[n] for n in order),
        "neurotransmitter": nt,
        "inhibitory": tuple("GABA" in t.split("+") for t in nt),
        "receptors": tuple(tuple(_unique(recs[n])) for n in order),
        "cell_type": tuple(cell_type[n] for n in order),
        "soma_um": np.array(
            [locations.get(n, (np.nan, np.nan, np.nan)) for n in order], dtype=np.float64
        ),
    }


def _restrict(ds: _cect.CectDataset, names: Sequence[str], where: str):
    """gap and syn of ``names`` (two-digit), in that order."""
    pos = {two_digit_name(nd): i for i, nd in enumerate(ds.nodes)}
    for cls in (GAP_CLASS, SYN_CLASS):
        if cls not in ds.connections:
            raise ModwormError(
                f"{where}: no {cls!r} connections (has {sorted(ds.connections)}); "
                f"{_cect.INSTALL_HINT}."
            )
    absent = [nm for nm in names if nm not in pos]
    if absent:
        raise ModwormError(
            f"{where}: neurons {absent} are absent from the data; the packaged edge lists "
            f"hold every one of the {len(names)} neurons ({_cect.INSTALL_HINT})."
        )
    src = [pos[nm] for nm in names]
    gap = ds.connections[GAP_CLASS][np.ix_(src, src)].copy()
    syn = ds.connections[SYN_CLASS][np.ix_(src, src)].copy()
    if not np.array_equal(gap, gap.T):
        raise ModwormError(f"{where}: gap junction matrix is not symmetric in cect's data.")
    return gap, syn


def _cook_muscles(ds: _cect.CectDataset, names: Sequence[str]):
    pos = {nd: i for i, nd in enumerate(ds.nodes)}
    npos = {two_digit_name(nd): i for i, nd in enumerate(ds.nodes)}
    counts = np.zeros((len(MUSCLE_NAMES), len(names)))
    rows = [m for m, mu in enumerate(MUSCLE_NAMES) if mu in pos]
    block = ds.connections[SYN_CLASS][
        np.ix_([npos[nm] for nm in names], [pos[MUSCLE_NAMES[m]] for m in rows])
    ]
    counts[rows, :] = block.T  # (pre = neuron, post = muscle) -> (muscle, neuron)
    return counts, tuple(mu for mu in MUSCLE_NAMES if mu not in pos)


def _check_sheet(sheet: _cect.Sheet, columns: tuple[str, ...], numeric: str, where: str) -> None:
    header, rows = sheet
    if header != columns:
        raise ModwormError(f"{where}: expected columns {list(columns)}; got {list(header)}.")
    k = header.index(numeric)
    for i, r in enumerate(rows, start=2):
        if not isinstance(r[k], float):
            raise ModwormError(f"{where}, row {i}: {numeric!r} is not a number ({r[k]!r}).")
        for j, v in enumerate(r):
            if j != k and isinstance(v, float):
                raise ModwormError(f"{where}, row {i}: {header[j]!r} is a number ({v!r}).")


def collect(src: SourceDirs) -> BuiltData:
    """Parse every source file the packaged data are made from."""
    used: dict[str, tuple[str, ...]] = {}

    def step(name, fn):
        start = len(src.read)
        out = fn()
        used[name] = tuple(sorted(set(src.read[start:])))
        return out

    cat = step("catalogue.csv", lambda: _catalogue(src))
    names = cat["names"]
    connectomes = {}
    varshney = step("varshney2011.csv", lambda: _cect.read_dataset_json(src, _cect.VARSHNEY_JSON))
    connectomes["varshney2011"] = _restrict(varshney, names, f"cect/{_cect.VARSHNEY_JSON}")

    def cook_step():
        ds = _cect.read_dataset_json(src, _cect.COOK2019_HERM_JSON)
        return ds, _cect.read_cook2019_spreadsheet(src)

    cook, spreadsheet = step("cook2019.csv", cook_step)
    connectomes["cook2019"] = _restrict(cook, names, f"cect/{_cect.COOK2019_HERM_JSON}")
    used["cook2019_muscle.csv"] = (f"cect/{_cect.COOK2019_HERM_JSON}",)
    counts, absent_muscles = _cook_muscles(cook, names)

    wormatlas = step(
        "wormatlas_neurons_to_muscle.csv",
        lambda: _cect.read_sheet(src, _cect.NEURON_TABLES_XLS, WORMATLAS_SHEET),
    )
    _check_sheet(
        wormatlas,
        WORMATLAS_COLUMNS,
        "Number of Connections",
        f"cect/{_cect.NEURON_TABLES_XLS}, sheet {WORMATLAS_SHEET!r}",
    )
    header, rows = step("varshney_nmj.csv", lambda: _cect.read_sheet(src, _cect.NEURON_CONNECT_XLS))
    nmj = (header, [r for r in rows if str(r[header.index("Type")]).strip() == "NMJ"])
    _check_sheet(nmj, NMJ_COLUMNS, "Nbr", f"cect/{_cect.NEURON_CONNECT_XLS}")
    return BuiltData(
        versions={"cect": src.version("cect"), "c302": src.version("c302")},
        names=names,
        group=cat["group"],
        neurotransmitter=cat["neurotransmitter"],
        inhibitory=cat["inhibitory"],
        receptors=cat["receptors"],
        cell_type=cat["cell_type"],
        soma_um=cat["soma_um"],
        connectomes=connectomes,
        cook2019_muscle_counts=counts,
        absent_muscles=absent_muscles,
        wormatlas=wormatlas,
        varshney_nmj=nmj,
        cook2019_spreadsheet=spreadsheet,
        used=used,
    )


# --- formatting ----------------------------------------------------------------------------


def format_number(x: float | None) -> str:
    """A number as the files write it: a whole number without a decimal point (``3``),
    any other finite value as Python's shortest round-trip ``repr`` (``0.13``,
    ``-271.35``); ``""`` for NaN or a missing cell."""
    if x is None:
        return ""
    x = float(x)
    if not np.isfinite(x):
        if np.isnan(x):
            return ""
        raise ModwormError(f"cannot write the infinite value {x!r} to a data file.")
    return str(int(x)) if x.is_integer() else repr(x)


def _cell(v: str | float | None) -> str:
    return v if isinstance(v, str) else format_number(v)


def _csv_text(comments: Sequence[str], header: Sequence[str], rows: Iterable[Sequence]) -> bytes:
    buf = io.StringIO()
    for c in comments:
        buf.write(f"# {c}\n" if c else "#\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue().encode("utf-8")


def _first_line(name: str) -> str:
    return f"modworm data file {name} (format {FORMAT}); do not edit"


def _made_from(d: BuiltData, what: str) -> str:
    return (
        f"made by {GENERATOR} from {what}; cect {d.versions['cect']}, c302 "
        f"{d.versions['c302']}; sources and checksums in SOURCES.json, format in README.md"
    )


def _catalogue_csv(d: BuiltData) -> bytes:
    rows = [
        (
            d.names[i],
            d.group[i],
            d.neurotransmitter[i],
            "1" if d.inhibitory[i] else "0",
            ";".join(d.receptors[i]),
            d.cell_type[i],
            *(format_number(v) for v in d.soma_um[i]),
        )
        for i in range(len(d.names))
    ]
    comments = [
        _first_line("catalogue.csv"),
        _made_from(
            d,
            f"cect {_cect.VARSHNEY_JSON} (neurons), {_cect.DB_DUMP_CSV} (transmitters, "
            f"receptors, types), {_cect.NEURON_TABLES_XLS} (groups), c302 "
            f"{_cect.C302_CELLS}/*.cell.nml (soma positions)",
        ),
        "the 279 neurons in catalogue order: group (sensory, inter, motor), then natural "
        "name order",
    ]
    header = (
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
    return _csv_text(comments, header, rows)


def _edges(names: Sequence[str], gap: np.ndarray, syn: np.ndarray) -> list[tuple]:
    rows = []
    for i, j in zip(*np.nonzero(np.triu(gap)), strict=True):
        rows.append(("gap", names[i], names[j], format_number(gap[i, j])))
    for i, j in zip(*np.nonzero(syn), strict=True):
        rows.append(("syn", names[i], names[j], format_number(syn[i, j])))
    return rows


def _connectome_csv(d: BuiltData, name: str, what: str) -> bytes:
    gap, syn = d.connectomes[name]
    comments = [
        _first_line(f"{name}.csv"),
        _made_from(d, what),
        "gap rows: an unordered pair once, pre first in catalogue order (pre == post: a "
        "self-junction); syn rows: pre -> post; weight: count; pairs not listed: 0",
    ]
    return _csv_text(comments, ("kind", "pre", "post", "weight"), _edges(d.names, gap, syn))


def _muscle_csv(d: BuiltData) -> bytes:
    c = d.cook2019_muscle_counts
    rows = [
        (d.names[j], MUSCLE_NAMES[m], format_number(c[m, j]))
        for j in range(len(d.names))
        for m in range(len(MUSCLE_NAMES))
        if c[m, j] != 0
    ]
    comments = [
        _first_line("cook2019_muscle.csv"),
        _made_from(
            d, f"cect {_cect.COOK2019_HERM_JSON} ({SYN_CLASS}, neuron rows, muscle columns)"
        ),
        "neuron -> body-wall muscle chemical weights (EM serial sections), rows in catalogue "
        "order then muscle order; pairs not listed: 0; muscles absent from the data: "
        + (", ".join(d.absent_muscles) or "none"),
    ]
    return _csv_text(comments, ("neuron", "muscle", "weight"), rows)


def _sheet_csv(d: BuiltData, name: str, sheet: _cect.Sheet, what: str) -> bytes:
    header, rows = sheet
    comments = [
        _first_line(name),
        _made_from(d, what),
        "raw rows in the sheet's order, the sheet's own header; text cells as stored, "
        "numbers as in README.md, empty cells empty",
    ]
    return _csv_text(comments, header, ([_cell(v) for v in r] for r in rows))


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _source_list(files: Iterable[str]) -> list[str]:
    """Source files, c302's per-cell files folded into one pattern."""
    out, cells = [], f"c302/{_cect.C302_CELLS}/"
    for f in sorted(files):
        if f.startswith(cells):
            pattern = f"{cells}*.cell.nml"
            if pattern not in out:
                out.append(pattern)
        else:
            out.append(f)
    return out


def render(d: BuiltData, src: SourceDirs) -> dict[str, bytes]:
    """The bytes of every file of :data:`OUTPUT_FILES`."""
    out = {
        "catalogue.csv": _catalogue_csv(d),
        "varshney2011.csv": _connectome_csv(
            d,
            "varshney2011",
            f"cect {_cect.VARSHNEY_JSON} (Varshney et al. 2011; {GAP_CLASS} = gap, "
            f"{SYN_CLASS} = syn), restricted to the 279 neurons",
        ),
        "cook2019.csv": _connectome_csv(
            d,
            "cook2019",
            f"cect {_cect.COOK2019_HERM_JSON} (Cook et al. 2019 hermaphrodite, "
            f"{d.cook2019_spreadsheet}; {GAP_CLASS} = gap, {SYN_CLASS} = syn), restricted to "
            "the 279 neurons",
        ),
        "cook2019_muscle.csv": _muscle_csv(d),
        "wormatlas_neurons_to_muscle.csv": _sheet_csv(
            d,
            "wormatlas_neurons_to_muscle.csv",
            d.wormatlas,
            f"cect {_cect.NEURON_TABLES_XLS}, sheet {WORMATLAS_SHEET}, every row",
        ),
        "varshney_nmj.csv": _sheet_csv(
            d,
            "varshney_nmj.csv",
            d.varshney_nmj,
            f"cect {_cect.NEURON_CONNECT_XLS}, every row whose Type is NMJ",
        ),
    }
    files: dict[str, dict[str, str]] = {"cect": {}, "c302": {}}
    for key in sorted(set(src.read)):
        package, _, relative = key.partition("/")
        files[package][relative] = _sha256(getattr(src, package).joinpath(relative).read_bytes())
    meta = {
        "format": FORMAT,
        "generator": GENERATOR,
        "note": (
            "Made from the installed (or given) cect and c302 packages; rerunning the "
            "generator gives the same bytes. Paths are relative to each package folder."
        ),
        "sources": {p: {"version": d.versions[p], "files": files[p]} for p in ("cect", "c302")},
        "cook2019_spreadsheet": d.cook2019_spreadsheet,
        "outputs": {
            name: {"sha256": _sha256(data), "sources": _source_list(d.used[name])}
            for name, data in out.items()
        },
    }
    out["SOURCES.json"] = (json.dumps(meta, indent=2, sort_keys=True) + "\n").encode("utf-8")
    assert tuple(out) == OUTPUT_FILES
    return out


# --- writing -------------------------------------------------------------------------------


def default_out_dir() -> Path:
    """``src/modworm/data/files`` of this checkout (where the packaged files live)."""
    return Path(__file__).resolve().parent / "files"


def generate(
    cect: str | os.PathLike | None = None, c302: str | os.PathLike | None = None
) -> tuple[dict[str, bytes], list[str]]:
    """The bytes of every output file and warnings (e.g. an untested source version)."""
    src = SourceDirs.find(cect, c302)
    warnings = []
    for package, tested in (
        ("cect", _cect.CECT_VERSION_TESTED),
        ("c302", _cect.C302_VERSION_TESTED),
    ):
        v = src.version(package)
        if v != tested:
            warnings.append(
                f"{package} at {str(getattr(src, package))!r} is version {v}, not {tested}: "
                "the files will differ from the packaged ones"
            )
    return render(collect(src), src), warnings


def build(
    out_dir: str | os.PathLike,
    cect: str | os.PathLike | None = None,
    c302: str | os.PathLike | None = None,
    *,
    check: bool = False,
) -> tuple[list[str], list[str]]:
    """Write (or with ``check``, only compare) every output file in ``out_dir``.

    Returns
    -------
    (changed, warnings)
        The names of the files that were written because they differed (with
        ``check``: that differ or are missing), and warnings.
    """
    out = Path(out_dir)
    files, warnings = generate(cect, c302)
    changed = []
    for name, data in files.items():
        p = out / name
        if p.is_file() and p.read_bytes() == data:
            continue
        changed.append(name)
        if not check:
            out.mkdir(parents=True, exist_ok=True)
            tmp = p.with_name(p.name + ".tmp")
            tmp.write_bytes(data)
            os.replace(tmp, p)
    return changed, warnings
