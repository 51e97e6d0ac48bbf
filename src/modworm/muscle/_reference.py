"""The reference neuron-to-muscle map, rebuilt from public tables (docs/equations.md §4).

The reference closed-loop runs use a 96 × 279 map ``M`` (docs/equations.md §4) whose entries
follow from two public tables that cect ships, plus a short list of residual edits:

* ``support``: sheet ``NeuronsToMuscle`` of ``data/CElegansNeuronTables.xls``
  (WormAtlas, after Varshney et al. 2011): rows ``Neuron, Muscle, Number of
  Connections, Neurotransmitter``; 564 rows, 127 neurons.
* ``nmj``: the rows of Varshney et al.'s ``data/NeuronConnect.xls`` whose ``Type`` is
  ``NMJ`` (``Neuron 1``, ``Nbr``): one neuromuscular-junction total per neuron, with no
  muscle named.

The recipe (checked entry by entry against the reference ``muscle_map.npz``):

1. **Support.** Neuron j contacts muscle m iff the sheet has a row ``(j, m)``; the sheet
   has no ``MVL24`` row (that muscle does not exist, its row stays zero) and its head
   muscles are the body-wall muscles ``MDL01 … MVR04`` by name, so no muscle is renamed
   or merged. ``k_j`` is the number of the neuron's sheet rows, *including* its rows
   onto the non-body-wall muscles ``MVULVA`` and ``MANAL`` (VA07: 7 rows, 6 body wall).
2. **Sign.** ``σ_j = -1`` where the sheet's neurotransmitter is GABA (RME, DD, VD
   among the neurons kept), else ``+1``.
3. **Own weight.** ``NMJ_j`` = the sum of the neuron's NMJ rows (RMDDL has two, 1 + 7).
   Every contact of neuron j gets ``σ_j NMJ_j / k_j`` (VB05: 22/4 = 5.5; DD03: -32/6).
4. **Class weight.** In the numbered ventral-cord classes (AS, DA, DB, DD, VA, VB, VD,
   VC) a neuron whose NMJ total is missing or at most half its sheet total
   (``NMJ_j ≤ ½ Σ_m N_mj``: the NMJs were not fully reconstructed) gets the class value
   instead: ``σ Σ NMJ_i / Σ k_i`` summed over the class members that keep their own
   weight (DB: (3 + 24 + 25)/(4 + 8 + 8) = 2.6; VA: 173/37 = 4.6757 over VA01–VA08;
   VD: -247/43). Head neurons always keep their own weight (SMDDL 5/11).
5. **Neurons.** Every neuron with body-wall rows in the sheet and an NMJ total, or in
   a numbered class, gets a column; ADEL and CEPVL/R (no NMJ rows) get none.
6. **Residual edits** (``modworm/data/files/muscle_map_reference_edits.csv``), applied
   in this order: ``exclude`` (the neuron gets no column: sensory and interneurons
   IL1, AVF, AVK, PVN, and AVL, RID, RIV, which the reference leaves out), ``class``
   (the neuron takes the class value and does not enter the class mean: VA09, VA11,
   VB10, whose NMJ totals look complete), then ``set`` (one entry given: the four
   VA01/VA02 entries at MVL07/MVR07 and two dropped contacts, AS01→MDR08 and
   SMDDR→MDL05; ``k`` still counts dropped contacts).

With the edits the rebuilt map equals the reference in all 26784 entries (to the
reference's 9-digit rounding); without them 26708 agree (``docs/muscles.md``).

The inputs are plain rows as read from the files (:func:`packaged_tables`);
neuron names may use one or two digits (``VB5`` ≡ ``VB05``).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np

from modworm._errors import ModwormError, UnknownNameError
from modworm.anatomy import MUSCLE_NAMES, NUMBERED_CLASSES, canonical_muscle_name, two_digit_name
from modworm.muscle._map import MuscleMap

__all__ = [
    "EDITS_COLUMNS",
    "EDITS_FILE",
    "INCOMPLETE_NMJ_FRACTION",
    "NMJ_COLUMNS",
    "SUPPORT_COLUMNS",
    "ReferenceEdit",
    "ReferenceRecipe",
    "packaged_reference_map",
    "read_reference_edits",
    "reference_map_from_tables",
    "reference_recipe",
]

#: Columns of the ``support`` rows: sheet ``NeuronsToMuscle`` of ``CElegansNeuronTables.xls``.
SUPPORT_COLUMNS: tuple[str, ...] = ("Neuron", "Muscle", "Number of Connections", "Neurotransmitter")
#: Columns of ``NeuronConnect.xls``; ``nmj`` takes its ``Type == "NMJ"`` rows, or
#: ``(Neuron 1, Nbr)`` pairs.
NMJ_COLUMNS: tuple[str, ...] = ("Neuron 1", "Neuron 2", "Type", "Nbr")
#: Columns of the residual edits file.
EDITS_COLUMNS: tuple[str, ...] = ("neuron", "muscle", "action", "weight", "reason")
#: The residual edits file, in ``modworm/data/files/``.
EDITS_FILE = "muscle_map_reference_edits.csv"
#: A numbered ventral-cord neuron whose NMJ total is at most this fraction of its sheet
#: total (``Number of Connections`` summed) takes its class value.
INCOMPLETE_NMJ_FRACTION = 0.5

_SHEET = "NeuronsToMuscle"
_NEURON_TABLES_XLS = "CElegansNeuronTables.xls"
_NEURON_CONNECT_XLS = "NeuronConnect.xls"
_ACTIONS = ("exclude", "class", "set")
_ALL = "*"
_NUMBERED = re.compile(r"^(" + "|".join(NUMBERED_CLASSES) + r")[0-9]+$")

EditAction = Literal["exclude", "class", "set"]
Rule = Literal["own", "class", "excluded", "no data"]


class ReferenceEdit(NamedTuple):
    """One residual edit (a row of the edits file).

    Attributes
    ----------
    neuron : str
        Two-digit form (``VA01``).
    muscle : str
        A body-wall muscle for ``set``; ``"*"`` (the whole neuron) for ``exclude`` and
        ``class``.
    action : {"exclude", "class", "set"}
        ``exclude``: no column; ``class``: the class value, left out of the class mean;
        ``set``: entry ``(muscle, neuron)`` becomes ``weight`` (0 removes the contact).
    weight : float
        The entry for ``set`` (signed, as in the map); NaN otherwise.
    reason : str
        Why the reference differs from the recipe here.
    """

    neuron: str
    muscle: str
    action: EditAction
    weight: float = math.nan
    reason: str = ""


@dataclass(frozen=True)
class ReferenceRecipe:
    """What the recipe did, neuron by neuron (see :func:`reference_recipe`).

    Attributes
    ----------
    weights : dict
        ``{(neuron, muscle): weight}``: the non-zero entries, edits applied.
    rule : dict
        ``{neuron: "own" | "class" | "excluded" | "no data"}`` for every neuron of the
        sheet (``"no data"``: a neuron outside the numbered classes with no NMJ rows).
    class_values : dict
        ``{class: signed value}``, e.g. ``{"VB": 4.6829…, "DD": -4.7, …}``.
    n_contacts : dict
        ``{neuron: k}``: sheet rows of the neuron (all muscles, MVULVA/MANAL included).
    nmj : dict
        ``{neuron: NMJ total}`` for the neurons with NMJ rows.
    """

    weights: dict[tuple[str, str], float]
    rule: dict[str, Rule]
    class_values: dict[str, float]
    n_contacts: dict[str, int]
    nmj: dict[str, float]


# --- input rows -------------------------------------------------------------------------


def _number(value: object, where: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ModwormError(f"{where}: expected a number; got {value!r}.") from None
    if not math.isfinite(v):
        raise ModwormError(f"{where}: expected a finite number; got {value!r}.")
    return v


def _body_wall(muscle: str) -> str | None:
    """The canonical body-wall muscle name, or None (MVULVA, MANAL, …)."""
    try:
        m = canonical_muscle_name(muscle)
    except UnknownNameError:
        return None
    return m


def _numbered_class(neuron: str) -> str | None:
    m = _NUMBERED.match(neuron)
    return m.group(1) if m else None


def _support_rows(support: Iterable[Sequence[object]]):
    """``{neuron: {muscle as written: number}}``, ``{neuron: neurotransmitter}``."""
    contacts: dict[str, dict[str, float]] = {}
    transmitter: dict[str, str] = {}
    for i, row in enumerate(support):
        where = f"reference_map_from_tables: support row {i + 1} ({list(row)!r})"
        if len(row) < 4:
            raise ModwormError(
                f"{where}: expected the columns {list(SUPPORT_COLUMNS)} (4 fields); got "
                f"{len(row)}. Give the raw rows of sheet {_SHEET!r}."
            )
        neuron = two_digit_name(str(row[0]))
        if not neuron:
            continue
        muscle = str(row[1]).strip()
        number = _number(row[2], where)
        if number < 0:
            raise ModwormError(f"{where}: Number of Connections must be >= 0; got {number}.")
        c = contacts.setdefault(neuron, {})
        c[muscle] = c.get(muscle, 0.0) + number
        nt = str(row[3]).strip()
        if nt:
            transmitter.setdefault(neuron, nt)
    if not contacts:
        raise ModwormError("reference_map_from_tables: support has no rows.")
    return contacts, transmitter


def _nmj_totals(nmj: Iterable[Sequence[object]]) -> dict[str, float]:
    totals: dict[str, float] = {}
    for i, row in enumerate(nmj):
        where = f"reference_map_from_tables: nmj row {i + 1} ({list(row)!r})"
        if len(row) == 2:
            neuron, count = row
        elif len(row) >= 4:
            if str(row[2]).strip() != "NMJ":
                continue
            neuron, count = row[0], row[3]
        else:
            raise ModwormError(
                f"{where}: expected (neuron, count) or the NeuronConnect columns "
                f"{list(NMJ_COLUMNS)}; got {len(row)} fields."
            )
        name = two_digit_name(str(neuron))
        v = _number(count, where)
        if v < 0:
            raise ModwormError(f"{where}: an NMJ count must be >= 0; got {v}.")
        totals[name] = totals.get(name, 0.0) + v
    return totals


def _edit_rows(edits: Iterable[ReferenceEdit | Sequence[object]]) -> list[ReferenceEdit]:
    out = []
    for i, row in enumerate(edits):
        where = f"muscle-map edit {i + 1} ({list(row)!r})"
        if len(row) < 3:
            raise ModwormError(
                f"{where}: expected the columns {list(EDITS_COLUMNS)} (reason optional)."
            )
        neuron = two_digit_name(str(row[0]))
        action = str(row[2]).strip().lower()
        if action not in _ACTIONS:
            raise ModwormError(f"{where}: action must be one of {list(_ACTIONS)}; got {row[2]!r}.")
        muscle = str(row[1]).strip()
        weight_field = row[3] if len(row) > 3 else ""
        reason = str(row[4]) if len(row) > 4 else ""
        if action == "set":
            try:
                muscle = canonical_muscle_name(muscle)
            except UnknownNameError as e:
                raise UnknownNameError(f"{where}: {e}") from None
            weight = _number(weight_field, where)
        else:
            if muscle != _ALL:
                raise ModwormError(
                    f"{where}: {action!r} applies to the whole neuron; write muscle {_ALL!r}."
                )
            if str(weight_field).strip() not in ("", "nan"):
                raise ModwormError(f"{where}: {action!r} takes no weight; leave it empty.")
            weight = math.nan
        out.append(ReferenceEdit(neuron, muscle, action, weight, reason))  # type: ignore[arg-type]
    seen: dict[tuple[str, str], int] = {}
    for i, e in enumerate(out):
        key = (e.neuron, e.muscle if e.action == "set" else _ALL)
        if key in seen:
            raise ModwormError(
                f"muscle-map edits {seen[key] + 1} and {i + 1} both edit {key[0]} {key[1]}; "
                "keep one."
            )
        seen[key] = i
    return out


# --- the recipe ---------------------------------------------------------------------------


def reference_recipe(
    support: Iterable[Sequence[object]],
    nmj: Iterable[Sequence[object]],
    edits: Iterable[ReferenceEdit | Sequence[object]] = (),
) -> ReferenceRecipe:
    """Apply the recipe of the module docstring; the entries and the rule of each neuron.

    Parameters are those of :func:`reference_map_from_tables`.

    Returns
    -------
    ReferenceRecipe
    """
    contacts, transmitter = _support_rows(support)
    totals = _nmj_totals(nmj)
    edit_list = _edit_rows(edits)
    for e in edit_list:
        if e.neuron not in contacts:
            raise ModwormError(
                f"muscle-map edit {e.action} {e.neuron} {e.muscle}: {e.neuron} has no rows in "
                "the support table; drop the edit."
            )
        if e.action == "class" and _numbered_class(e.neuron) is None:
            raise ModwormError(
                f"muscle-map edit class {e.neuron}: only neurons of the numbered ventral-cord "
                f"classes {list(NUMBERED_CLASSES)} have a class value."
            )
    excluded = {e.neuron for e in edit_list if e.action == "exclude"}
    forced_class = {e.neuron for e in edit_list if e.action == "class"}

    k = {n: len(c) for n, c in contacts.items()}
    rule: dict[str, Rule] = {}
    for n, c in contacts.items():
        cls = _numbered_class(n)
        if n in excluded:
            rule[n] = "excluded"
        elif cls is None:
            rule[n] = "own" if n in totals else "no data"
        elif (
            n in forced_class
            or n not in totals
            or totals[n] <= INCOMPLETE_NMJ_FRACTION * sum(c.values())
        ):
            rule[n] = "class"
        else:
            rule[n] = "own"

    def sign(n: str) -> float:
        return -1.0 if "GABA" in transmitter.get(n, "").upper() else 1.0

    sums: dict[str, list[float]] = {}
    for n, r in rule.items():
        cls = _numbered_class(n)
        if r == "own" and cls is not None:
            s = sums.setdefault(cls, [0.0, 0.0])
            s[0] += totals[n]
            s[1] += k[n]
    class_values: dict[str, float] = {}
    for n, r in rule.items():
        if r != "class":
            continue
        cls = _numbered_class(n)
        assert cls is not None
        if cls not in sums:
            raise ModwormError(
                f"reference_map_from_tables: {n} takes its class value, but no neuron of class "
                f"{cls} keeps its own NMJ total, so the class value is undefined. Give NMJ rows "
                f"for some {cls} neurons."
            )
        class_values[cls] = sign(n) * sums[cls][0] / sums[cls][1]

    weights: dict[tuple[str, str], float] = {}
    for n, c in contacts.items():
        r = rule[n]
        if r in ("excluded", "no data"):
            continue
        cls = _numbered_class(n)
        value = sign(n) * totals[n] / k[n] if r == "own" else class_values[cls]  # type: ignore[index]
        for muscle in c:
            m = _body_wall(muscle)
            if m is None or m == "MVL24":  # MVULVA, MANAL (counted in k); MVL24 absent
                continue
            if value != 0.0:
                weights[(n, m)] = value
    for e in edit_list:
        if e.action != "set":
            continue
        if e.weight == 0.0:
            weights.pop((e.neuron, e.muscle), None)
        else:
            weights[(e.neuron, e.muscle)] = e.weight
    return ReferenceRecipe(
        weights=weights,
        rule=rule,
        class_values=class_values,
        n_contacts=k,
        nmj=totals,
    )


def reference_map_from_tables(
    support: Iterable[Sequence[object]],
    nmj: Iterable[Sequence[object]],
    edits: Iterable[ReferenceEdit | Sequence[object]] = (),
    *,
    neurons: Sequence[str] | None = None,
) -> MuscleMap:
    """The reference neuron-to-muscle map from the public tables (recipe: module docstring).

    Parameters
    ----------
    support : iterable of rows
        The raw rows of sheet ``NeuronsToMuscle`` of ``CElegansNeuronTables.xls``:
        ``(Neuron, Muscle, Number of Connections, Neurotransmitter)``
        (:data:`SUPPORT_COLUMNS`), every row, MVULVA and MANAL rows included (they count
        in ``k``).
    nmj : iterable of rows
        The NMJ totals: raw ``NeuronConnect.xls`` rows ``(Neuron 1, Neuron 2, Type, Nbr)``
        (rows whose Type is not ``NMJ`` are skipped), or ``(neuron, count)`` pairs. A
        neuron's rows are summed.
    edits : iterable of rows, optional
        Residual edits ``(neuron, muscle, action, weight[, reason])``
        (:class:`ReferenceEdit`, :func:`read_reference_edits`). Default: none, the bare
        recipe.
    neurons : sequence of str, optional
        Column order. Default: the 279 neurons of :func:`modworm.data.catalogue`.

    Returns
    -------
    MuscleMap
        96 × len(neurons).

    Raises
    ------
    ModwormError
        Malformed rows, an edit naming a neuron the support lacks, a class without any
        neuron that keeps its own NMJ total, or a weighted neuron missing from ``neurons``.
    """
    edits = tuple(edits)
    recipe = reference_recipe(support, nmj, edits)
    if neurons is None:
        from modworm.data import catalogue

        neurons = catalogue().names
    col = {two_digit_name(str(n)): j for j, n in enumerate(neurons)}
    row = {m: i for i, m in enumerate(MUSCLE_NAMES)}
    w = np.zeros((len(MUSCLE_NAMES), len(col)))
    missing = sorted({n for n, _ in recipe.weights if n not in col})
    if missing:
        raise ModwormError(
            f"reference_map_from_tables: neuron(s) {missing[:6]} have muscle weights but are "
            "not among the given neurons; add them or exclude them with an edit."
        )
    for (n, m), v in recipe.weights.items():
        w[row[m], col[n]] = v
    provenance = (
        f"muscle map 'reference' (the paper's base model) rebuilt from "
        f"{_source()}WormAtlas {_NEURON_TABLES_XLS} sheet {_SHEET} (support) and Varshney "
        f"{_NEURON_CONNECT_XLS} "
        "NMJ totals (weights NMJ/k, class values for incompletely reconstructed ventral-cord "
        f"neurons) with {len(edits)} residual edits; modworm.muscle._reference"
    )
    return MuscleMap(tuple(neurons), MUSCLE_NAMES, w, provenance)


def _source() -> str:
    """``"cect 0.3.5 "`` (the packaged tables' source), or ``""`` if unknown."""
    from modworm.data._packaged import source_version

    try:
        return f"cect {source_version('cect')}: "
    except (KeyError, OSError, ValueError):  # provenance only; never fail a map over it
        return ""


# --- files ----------------------------------------------------------------------------------


def _parse_edits_text(text: str, where: str) -> tuple[ReferenceEdit, ...]:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    if not rows or tuple(c.strip() for c in rows[0]) != EDITS_COLUMNS:
        raise ModwormError(
            f"{where}: expected the header {','.join(EDITS_COLUMNS)!r}; got "
            f"{','.join(rows[0]) if rows else 'nothing'!r}."
        )
    for i, r in enumerate(rows[1:]):
        if len(r) != len(EDITS_COLUMNS):
            raise ModwormError(
                f"{where}, data row {i + 1}: {len(r)} fields, expected {len(EDITS_COLUMNS)} "
                "(quote a reason that contains a comma)."
            )
    return tuple(_edit_rows(rows[1:]))


def read_reference_edits(path: str | Path | None = None) -> tuple[ReferenceEdit, ...]:
    """The residual edits: the packaged ``muscle_map_reference_edits.csv``, or ``path``.

    The file: ``#`` comment lines, a header ``neuron,muscle,action,weight,reason``, one
    row per edit (see the file's own header for the meaning of each action).
    """
    if path is None:
        where = f"modworm/data/files/{EDITS_FILE}"
        f = resources.files("modworm.data").joinpath("files", EDITS_FILE)
    else:
        where = str(path)
        f = Path(path)
    try:
        text = f.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ModwormError(f"muscle-map edits {where} cannot be read ({e}).") from None
    return _parse_edits_text(text, where)


def packaged_tables() -> tuple[tuple[tuple[object, ...], ...], tuple[tuple[object, ...], ...]]:
    """``(support, nmj)``: the raw rows of the two public tables, as packaged.

    ``support``: every row of sheet ``NeuronsToMuscle`` of cect's
    ``CElegansNeuronTables.xls`` (:data:`SUPPORT_COLUMNS`,
    :func:`modworm.data.wormatlas_neuron_muscle_table`); ``nmj``: the ``Type == "NMJ"``
    rows of Varshney's ``NeuronConnect.xls`` (:data:`NMJ_COLUMNS`,
    :func:`modworm.data.varshney_nmj_table`).
    """
    from modworm.data import varshney_nmj_table, wormatlas_neuron_muscle_table

    support, nmj = wormatlas_neuron_muscle_table(), varshney_nmj_table()
    for table, cols in ((support, SUPPORT_COLUMNS), (nmj, NMJ_COLUMNS)):
        if tuple(table.columns[: len(cols)]) != tuple(cols):
            raise ModwormError(
                f"packaged table {table.name}: expected the columns {list(cols)}; got "
                f"{list(table.columns)}. Reinstall modworm."
            )
    return tuple(support.rows), tuple(nmj.rows)


def packaged_reference_map() -> MuscleMap:
    """The rebuilt reference map: the packaged public tables and edits, catalogue order."""
    support, nmj = packaged_tables()
    return reference_map_from_tables(support, nmj, read_reference_edits())
