"""Neuron-to-muscle maps built from published data (modworm's packaged copies of cect's).

Two sources of neuron → body-wall-muscle connections:

* ``"cook2019"``: Cook et al. 2019 (Nature 571:63), hermaphrodite, via
  :func:`modworm.data.cook2019_muscle_counts`. The weights are EM section counts
  (synapse number × size, ≈ 5.8 per connection), so they need scaling.
* ``"wormatlas"``: sheet ``NeuronsToMuscle`` of cect's ``data/CElegansNeuronTables.xls``
  (WormAtlas neuron tables after Varshney et al. 2011; column ``Number of Connections``),
  the source of the reference map's connection pattern; its rows are packaged as
  ``modworm/data/files/wormatlas_neurons_to_muscle.csv``
  (:func:`modworm.data.wormatlas_neuron_muscle_table`).

Sign rule (as in the reference map): columns of GABAergic neurons
(``catalogue().inhibitory``) are negative, all others positive.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from modworm._errors import NEURON_LISTING, ModwormError, UnknownNameError, closest_names, name_hint
from modworm.anatomy import MUSCLE_NAMES, two_digit_name
from modworm.muscle._map import MuscleMap, MuscleMapSource

__all__ = ["COOK2019_SCALE", "MUSCLE_MAP_SOURCES", "WORMATLAS_SCALE", "public_map"]

#: Sources accepted by :func:`public_map`.
MUSCLE_MAP_SOURCES: tuple[str, ...] = ("cook2019", "wormatlas")

#: Default factor on Cook 2019 counts. Chosen so that the mean absolute row sum
#: ``mean_m Σ_j |M_mj|`` of the signed, motor-only map equals that of the reference map
#: used for the published closed-loop runs (17.6; motor-only signed Cook counts: 38.1;
#: 17.6 / 38.1 = 0.462, rounded). The row sum sets the muscle input u = M ΔV that the
#: activation (15 c)² / (1 + (15 c)²) saturates on. Matching the mean positive weight
#: instead (2.90 vs 4.96) would give 0.585. See docs/muscles.md.
COOK2019_SCALE = 0.46

#: Default factor on the WormAtlas ``Number of Connections``: none is needed. The
#: signed, motor-only table already has the reference map's statistics (mean |row| sum
#: 17.5 vs 17.6, mean positive weight 2.96 vs 2.90, mean negative -4.92 vs -4.86).
WORMATLAS_SCALE = 1.0

_DEFAULT_SCALE = {"cook2019": COOK2019_SCALE, "wormatlas": WORMATLAS_SCALE}
_SHEET = "NeuronsToMuscle"
_XLS = "data/CElegansNeuronTables.xls"


def _check_scale(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModwormError(f"public_map: {name} must be a number; got {value!r}.") from None
    if not (math.isfinite(v) and v > 0):
        raise ModwormError(
            f"public_map: {name} must be a finite number > 0; got {value!r}. "
            "It multiplies the connection counts (the sign comes from the neuron type)."
        )
    return v


@functools.lru_cache(maxsize=1)
def _wormatlas_counts() -> tuple[np.ndarray, tuple[str, ...], str]:
    """``(counts 96 × 279 in catalogue order, skipped entries, source)``.

    From the rows of the WormAtlas ``NeuronsToMuscle`` sheet
    (:func:`modworm.data.wormatlas_neuron_muscle_table`).
    """
    from modworm.data import catalogue, wormatlas_neuron_muscle_table
    from modworm.data._packaged import source_version

    table = wormatlas_neuron_muscle_table()
    cat = catalogue()
    col = {n: j for j, n in enumerate(cat.names)}
    row = {m: i for i, m in enumerate(MUSCLE_NAMES)}
    counts = np.zeros((len(MUSCLE_NAMES), cat.n))
    skipped = []
    for neuron, muscle, number, _ in table.rows:
        neuron, muscle = two_digit_name(str(neuron)), str(muscle).strip()
        if not neuron:
            continue
        if muscle not in row:  # MANAL, MVULVA: not body-wall muscles
            skipped.append(f"{neuron}->{muscle}")
            continue
        if neuron not in col:
            hint = name_hint(neuron, cat.names, what="neuron name", listing=NEURON_LISTING)
            raise UnknownNameError(f"{table.provenance}: unknown neuron {neuron!r}; {hint}")
        counts[row[muscle], col[neuron]] += float(number)
    return counts, tuple(skipped), f"cect {source_version('cect')} {_XLS}"


def public_map(
    source: MuscleMapSource = "cook2019",
    *,
    scale: float | None = None,
    inhibitory_scale: float | None = None,
    motor_only: bool = True,
) -> MuscleMap:
    r"""A neuron-to-muscle map from published connectivity (docs/equations.md §4).

    .. math:: M_{mj} = \sigma_j \, s_j \, N_{mj}, \qquad
              \sigma_j = -1 \text{ if neuron } j \text{ is GABAergic, else } +1

    with ``N`` the connection numbers of the source, ``s_j`` = ``inhibitory_scale`` for
    GABAergic neurons and ``scale`` otherwise.

    Parameters
    ----------
    source : {"cook2019", "wormatlas"}
        ``"cook2019"``: Cook et al. 2019 EM section counts
        (:func:`modworm.data.cook2019_muscle_counts`). ``"wormatlas"``: the
        ``NeuronsToMuscle`` sheet of cect's ``CElegansNeuronTables.xls`` (its vulval
        and anal muscle rows are skipped).
    scale : float, optional
        Factor on the counts (dimensionless, > 0). Default per source:
        :data:`COOK2019_SCALE` (0.46) or :data:`WORMATLAS_SCALE` (1.0), chosen so the
        map's mean absolute row sum matches the reference map (docs/muscles.md).
    inhibitory_scale : float, optional
        Factor for GABAergic columns (default: ``scale``).
    motor_only : bool
        Keep only neurons of group ``"motor"`` of :func:`modworm.data.catalogue`
        (default, as docs/equations.md §4 says). ``False`` keeps every contact, e.g. Cook's
        SAB, SIA, SIB, IL1 and URA contacts (a third of its total weight).

    Returns
    -------
    MuscleMap
        96 × 279, neurons in catalogue order (use :meth:`MuscleMap.reorder`).

    Examples
    --------
    >>> M = public_map("cook2019")            # doctest: +SKIP
    >>> M.reorder(nervous_system.names)        # doctest: +SKIP
    """
    from modworm.data import catalogue, cook2019_muscle_counts
    from modworm.data._packaged import source_version

    if source not in MUSCLE_MAP_SOURCES:
        near = closest_names(str(source), MUSCLE_MAP_SOURCES)
        raise UnknownNameError(
            f"public_map: unknown source {source!r}; expected one of {list(MUSCLE_MAP_SOURCES)}"
            + (f" (did you mean {near[0]!r}?)" if near else "")
            + ". Use MuscleMap.from_npz for a map of your own."
        )
    if not isinstance(motor_only, bool):
        raise ModwormError(f"public_map: motor_only must be True or False; got {motor_only!r}.")
    exc = _check_scale("scale", _DEFAULT_SCALE[source] if scale is None else scale)
    inh = _check_scale("inhibitory_scale", exc if inhibitory_scale is None else inhibitory_scale)
    cat = catalogue()
    if source == "cook2019":
        mc = cook2019_muscle_counts()
        if tuple(mc.neurons) != cat.names:
            raise ModwormError("public_map: Cook 2019 counts are not in catalogue order.")
        counts = np.array(mc.counts, dtype=np.float64)
        origin = (
            "Cook et al. 2019 neuron->muscle EM section counts "
            f"(cect {source_version('cect')} Cook2019HermReader)"
        )
    else:
        counts, skipped, fname = _wormatlas_counts()
        counts = counts.copy()
        origin = (
            f"WormAtlas 'Number of Connections' ({fname}, sheet {_SHEET}; "
            f"{len(skipped)} non-body-wall entries skipped)"
        )
    inhibitory = np.asarray(cat.inhibitory, dtype=bool)
    factor = np.where(inhibitory, -inh, exc)
    weights = counts * factor[None, :]
    if motor_only:
        motor = np.array([g == "motor" for g in cat.group])
        weights[:, ~motor] = 0.0
    provenance = (
        f"{origin}; GABAergic columns negative; scale {exc:g} (inhibitory {inh:g}); "
        f"{'motor neurons only' if motor_only else 'all neurons'}"
    )
    return MuscleMap(cat.names, MUSCLE_NAMES, weights, provenance)
