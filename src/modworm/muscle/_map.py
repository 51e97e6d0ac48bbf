"""The neuron-to-muscle map ``M`` (docs/equations.md §4): 96 body-wall muscles × n neurons."""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np

from modworm._errors import ModwormError, UnknownNameError
from modworm.anatomy import MUSCLE_NAMES, canonical_muscle_name, canonical_name

__all__ = ["MuscleMap", "MuscleMapSource", "MuscleMapStatistics"]

#: Public sources :meth:`MuscleMap.public` builds a map from.
MuscleMapSource = Literal["cook2019", "wormatlas"]

_ABSENT_MUSCLE = "MVL24"  # not in the animal; its row is kept and must be zero
_FILE_ARRAYS = ("neurons", "muscles", "map")


class MuscleMapStatistics(NamedTuple):
    """Summary numbers of a muscle map (see :meth:`MuscleMap.statistics`).

    Attributes
    ----------
    n_nonzero, n_positive, n_negative : int
        Number of non-zero, positive (excitatory) and negative (inhibitory) entries.
    mean_positive, mean_negative : float
        Mean of the positive and of the negative entries (NaN if there are none).
    mean_abs_row_sum : float
        Mean over the 96 rows (``MVL24`` included) of ``Σ_j |M_mj|``.
    max_abs_row_sum : float
        Largest ``Σ_j |M_mj|``.
    n_neurons_connected : int
        Number of neurons (columns) with at least one non-zero weight.
    """

    n_nonzero: int
    n_positive: int
    n_negative: int
    mean_positive: float
    mean_negative: float
    mean_abs_row_sum: float
    max_abs_row_sum: float
    n_neurons_connected: int


def _duplicates(names: Iterable[str]) -> list[str]:
    return sorted(n for n, c in Counter(names).items() if c > 1)


def _canonical_neurons(names: Iterable[object], where: str) -> tuple[str, ...]:
    out = []
    for name in names:
        try:
            out.append(canonical_name(str(name)))
        except UnknownNameError as e:
            raise UnknownNameError(
                f"{where}: {e} Neuron names must be among the 279 neurons of "
                "modworm.data.catalogue() (VB1 and VB01 are both accepted)."
            ) from None
    dup = _duplicates(out)
    if dup:
        raise ModwormError(
            f"{where}: neuron(s) {dup} appear more than once (after normalising VB1 ≡ VB01); "
            "each neuron must have exactly one column: merge or drop the duplicates."
        )
    return tuple(out)


def _muscle_rows(muscles: Iterable[object], where: str) -> tuple[list[int], list[str]]:
    """For each canonical muscle, the row it has in the input (``-1`` if absent)."""
    names = []
    for m in muscles:
        try:
            names.append(canonical_muscle_name(str(m)))
        except UnknownNameError as e:
            raise UnknownNameError(
                f"{where}: {e} Rows must be the 96 body-wall muscles "
                "(MDL01, MDR01, MVL01, MVR01, …, MVR24)."
            ) from None
    dup = _duplicates(names)
    if dup:
        raise ModwormError(
            f"{where}: muscle(s) {dup} name more than one row; each muscle needs exactly one row."
        )
    pos = {m: i for i, m in enumerate(names)}
    missing = [m for m in MUSCLE_NAMES if m not in pos and m != _ABSENT_MUSCLE]
    if missing:
        raise ModwormError(
            f"{where}: expected one row for each of the 96 body-wall muscles "
            f"(modworm.anatomy.MUSCLE_NAMES); got {len(names)} rows, missing {missing[:8]}"
            f"{' …' if len(missing) > 8 else ''}. Add zero rows for muscles without input."
        )
    return [pos.get(m, -1) for m in MUSCLE_NAMES], names


def pinv_weights(weights: np.ndarray, rcond: float | None = None) -> np.ndarray:
    """Read-only Moore–Penrose pseudo-inverse with the cut-off of :meth:`MuscleMap.pinv`."""
    w = np.asarray(weights, dtype=np.float64)
    if rcond is None:
        rcond = max(w.shape) * np.finfo(np.float64).eps
    if not (np.isfinite(rcond) and 0 <= rcond < 1):
        raise ModwormError(f"MuscleMap.pinv: rcond must be in [0, 1); got {rcond!r}.")
    p = np.linalg.pinv(w, rcond=rcond)
    p.setflags(write=False)
    return p


@dataclass(frozen=True, eq=False)
class MuscleMap:
    """Neuron-to-muscle map ``M`` (docs/equations.md §4): ``u = M ΔV`` gives the 96 muscle inputs.

    Immutable: ``weights`` is a read-only copy. Rows are matched to
    :data:`~modworm.anatomy.MUSCLE_NAMES` by name (``MDL1`` ≡ ``MDL01``) and put in that
    order (a missing ``MVL24`` row is added as zeros); columns follow ``neurons``.

    Parameters
    ----------
    neurons : iterable of str
        Column names (canonical two-digit form is stored: ``VB1`` → ``VB01``).
    muscles : iterable of str
        Row names: the 96 body-wall muscles in any order (``MVL24`` may be omitted).
    weights : array_like, shape (len(muscles), len(neurons))
        ``weights[m, j]``: weight of neuron j onto muscle m (dimensionless; negative for
        inhibitory neurons). Must be finite; the ``MVL24`` row must be zero.
    provenance : str
        Where the weights come from.

    Attributes
    ----------
    neurons : tuple of str
    muscles : tuple of str
        Always :data:`~modworm.anatomy.MUSCLE_NAMES`.
    weights : ndarray, shape (96, n)
    provenance : str

    Notes
    -----
    The muscle modules use ``u = M ΔV`` with ΔV in the map's neuron order; use
    :meth:`reorder` to put the columns in a nervous system's neuron order first.
    Build a map with :meth:`from_npz` (a user file) or :meth:`public` (published data).
    """

    neurons: tuple[str, ...]
    muscles: tuple[str, ...]
    weights: np.ndarray
    provenance: str = ""

    def __post_init__(self) -> None:
        where = "MuscleMap"
        neurons = _canonical_neurons(self.neurons, where)
        muscles_in = list(self.muscles)
        w = np.asarray(self.weights)
        if w.dtype == object or not (
            np.issubdtype(w.dtype, np.floating)
            or np.issubdtype(w.dtype, np.integer)
            or w.dtype == bool
        ):
            raise ModwormError(
                f"{where}: weights must be a numeric array; got dtype {w.dtype}. "
                "Give a float array of shape (96, n_neurons)."
            )
        expected = (len(muscles_in), len(neurons))
        if w.shape != expected:
            hint = ""
            if w.ndim == 2 and w.shape == expected[::-1]:
                hint = " It looks transposed: store weights.T (rows = muscles)."
            raise ModwormError(
                f"{where}: weights must have shape (n_muscles, n_neurons) = {expected} "
                f"(expected (96, n) for the 96 body-wall muscles); got {w.shape}.{hint}"
            )
        w = w.astype(np.float64)
        bad = np.argwhere(~np.isfinite(w))
        if bad.size:
            m, j = bad[0]
            raise ModwormError(
                f"{where}: weights must be finite; got {float(w[m, j])!r} at muscle "
                f"{muscles_in[m]!r}, neuron {neurons[j]!r} ({len(bad)} non-finite entries). "
                "Replace NaN/inf by 0 where there is no connection."
            )
        rows, _ = _muscle_rows(muscles_in, where)
        full = np.zeros((len(MUSCLE_NAMES), len(neurons)))
        for r, src in enumerate(rows):
            if src >= 0:
                full[r] = w[src]
        absent = MUSCLE_NAMES.index(_ABSENT_MUSCLE)
        if np.any(full[absent] != 0):
            cols = [neurons[j] for j in np.flatnonzero(full[absent])]
            raise ModwormError(
                f"{where}: muscle {_ABSENT_MUSCLE} does not exist in the animal, so its row must "
                f"be zero; got non-zero weights from {cols[:5]}. Set that row to 0."
            )
        full.setflags(write=False)
        object.__setattr__(self, "neurons", neurons)
        object.__setattr__(self, "muscles", MUSCLE_NAMES)
        object.__setattr__(self, "weights", full)
        object.__setattr__(self, "provenance", str(self.provenance))

    # --- basic properties ----------------------------------------------------------------

    @property
    def n_neurons(self) -> int:
        """Number of neurons (columns)."""
        return len(self.neurons)

    @property
    def shape(self) -> tuple[int, int]:
        """``(96, n_neurons)``."""
        return self.weights.shape

    def __repr__(self) -> str:
        s = self.statistics()
        return (
            f"MuscleMap(96 muscles × {self.n_neurons} neurons, {s.n_nonzero} non-zero "
            f"({s.n_negative} negative), mean |row| sum {s.mean_abs_row_sum:.3g})"
        )

    def index(self, name: str) -> int:
        """Column of a neuron (``VB1`` ≡ ``VB01``)."""
        name = canonical_name(name, self.neurons)
        return self.neurons.index(name)

    def statistics(self) -> MuscleMapStatistics:
        """Counts, mean positive/negative weight and row sums (see :class:`MuscleMapStatistics`)."""
        w = self.weights
        pos, neg = w[w > 0], w[w < 0]
        rows = np.abs(w).sum(axis=1)
        return MuscleMapStatistics(
            n_nonzero=int(np.count_nonzero(w)),
            n_positive=int(pos.size),
            n_negative=int(neg.size),
            mean_positive=float(pos.mean()) if pos.size else float("nan"),
            mean_negative=float(neg.mean()) if neg.size else float("nan"),
            mean_abs_row_sum=float(rows.mean()),
            max_abs_row_sum=float(rows.max()),
            n_neurons_connected=int(np.count_nonzero(np.any(w != 0, axis=0))),
        )

    # --- derived maps ----------------------------------------------------------------------

    def reorder(self, neurons: Iterable[str]) -> MuscleMap:
        """The same map with columns in the order of ``neurons`` (matched by name).

        Parameters
        ----------
        neurons : iterable of str
            A nervous system's neuron order (``VB1`` ≡ ``VB01``). Neurons the map lacks
            get zero columns (no muscle contacts).

        Raises
        ------
        ModwormError
            If a name is unknown or repeated, or if the map has non-zero weights from
            neurons not in ``neurons`` (they would be dropped silently).
        """
        target = _canonical_neurons(neurons, "MuscleMap.reorder")
        pos = {n: j for j, n in enumerate(self.neurons)}
        tset = set(target)
        lost = [n for j, n in enumerate(self.neurons) if n not in tset and self.weights[:, j].any()]
        if lost:
            raise ModwormError(
                f"MuscleMap.reorder: {len(lost)} neuron(s) with muscle weights are not in the "
                f"target order, e.g. {lost[:6]}; their contacts would be lost. Include them, or "
                "zero their columns first."
            )
        w = np.zeros((len(MUSCLE_NAMES), len(target)))
        have = [j for j, n in enumerate(target) if n in pos]
        w[:, have] = self.weights[:, [pos[target[j]] for j in have]]
        return MuscleMap(target, MUSCLE_NAMES, w, self.provenance)

    def pinv(self, rcond: float | None = None) -> np.ndarray:
        """Moore–Penrose pseudo-inverse ``M⁺`` (n × 96), paper Eq. 25.

        Parameters
        ----------
        rcond : float, optional
            Singular values below ``rcond · σ_max`` are treated as zero. Default
            ``max(96, n) · eps`` (NumPy's ``matrix_rank`` tolerance). ``M`` is
            rank-deficient (rank 61 for the reference map), so this cut matters; the
            reference map has a gap of 14 orders of magnitude below its rank.

        Returns
        -------
        ndarray, shape (n, 96)
            Satisfies ``M M⁺ M = M``; ``M⁺ M`` is the orthogonal projection onto the
            row space of ``M`` (docs/equations.md §6).
        """
        return pinv_weights(self.weights, rcond)

    # --- files ------------------------------------------------------------------------------

    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write ``neurons``, ``muscles``, ``map`` and ``provenance`` to ``path`` (atomically).

        The file reads back with :meth:`from_npz` (and has the layout of the reference
        ``muscle_map.npz``).
        """
        from modworm.io import save_npz_atomic

        return save_npz_atomic(
            path,
            neurons=np.array(self.neurons, dtype=str),
            muscles=np.array(self.muscles, dtype=str),
            map=np.array(self.weights),
            provenance=np.array(self.provenance, dtype=str),
        )

    @classmethod
    def from_npz(cls, path: str | os.PathLike) -> MuscleMap:
        """Read a map from a ``.npz`` file with arrays ``neurons``, ``muscles`` and ``map``.

        ``map`` has shape ``(len(muscles), len(neurons))``; rows are matched to the 96
        body-wall muscles by name and reordered; ``provenance`` (a string) is optional.
        The file is never unpickled.

        Raises
        ------
        ModwormError
            Missing arrays, wrong shape ("expected (96, n) … got …"), unknown or repeated
            neuron/muscle names, missing muscles, non-finite weights, a non-zero ``MVL24``.
        """
        from modworm.io import load_npz

        what = "muscle-map file"
        z = load_npz(path, what=what, required=_FILE_ARRAYS)
        where = f"{what} {str(path)!r}"
        neurons = [str(x) for x in np.asarray(z["neurons"]).reshape(-1)]
        muscles = [str(x) for x in np.asarray(z["muscles"]).reshape(-1)]
        prov = z.get("provenance")
        provenance = (
            str(np.asarray(prov).reshape(-1)[0]) if prov is not None and np.size(prov) else ""
        )
        if not provenance:
            provenance = f"read from {Path(path).name}"
        try:
            return cls(neurons, muscles, z["map"], provenance)
        except UnknownNameError as e:
            raise UnknownNameError(str(e).replace("MuscleMap:", f"{where}:", 1)) from None
        except ModwormError as e:
            raise ModwormError(str(e).replace("MuscleMap:", f"{where}:", 1)) from None

    @classmethod
    def public(
        cls,
        source: MuscleMapSource = "cook2019",
        *,
        scale: float | None = None,
        inhibitory_scale: float | None = None,
        motor_only: bool = True,
    ) -> MuscleMap:
        """A map built from published connectivity (see :func:`modworm.muscle.public_map`)."""
        from modworm.muscle._public import public_map

        return public_map(
            source, scale=scale, inhibitory_scale=inhibitory_scale, motor_only=motor_only
        )
