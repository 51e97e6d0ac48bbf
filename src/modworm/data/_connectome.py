"""An immutable connectome: gap-junction and chemical-synapse counts between named neurons."""

from __future__ import annotations

import collections
import dataclasses
import functools
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from modworm._errors import ModwormError, UnknownNameError
from modworm.data._catalogue import catalogue
from modworm.data._naming import canonical_name, two_digit_name
from modworm.io._files import load_npz, save_npz_atomic

__all__ = ["Connectome"]

ConnectionKind = Literal["syn", "gap", "both"]
_KINDS: tuple[str, ...] = ("syn", "gap", "both")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _duplicates(names: Iterable[str]) -> list[str]:
    return sorted(n for n, k in collections.Counter(names).items() if k > 1)


def _pair(neurons: tuple[str, ...], i: int, j: int) -> str:
    return f"[{neurons[i]!r}, {neurons[j]!r}]"


def _check_counts(what: str, a: np.ndarray, neurons: tuple[str, ...], where: str) -> np.ndarray:
    """Check one count matrix; return it as a new float64 array."""
    n = len(neurons)
    if a.dtype.kind not in "biuf":
        raise ModwormError(
            f"{where}: {what} must hold numbers (connection counts); got dtype {a.dtype}."
        )
    if a.shape != (n, n):
        raise ModwormError(
            f"{where}: wrong shape of {what}: expected (n, n) with n = len(neurons) = {n}, "
            f"got {a.shape}."
        )
    out = np.array(a, dtype=np.float64)
    bad = ~np.isfinite(out)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ModwormError(
            f"{where}: {what} has {int(bad.sum())} NaN or infinite entries, e.g. "
            f"{what}{_pair(neurons, i, j)} = {out[i, j]}; counts must be finite."
        )
    neg = out < 0
    if neg.any():
        i, j = np.argwhere(neg)[0]
        raise ModwormError(
            f"{where}: {what} has {int(neg.sum())} negative entries, e.g. "
            f"{what}{_pair(neurons, i, j)} = {out[i, j]}; counts must be >= 0 "
            "(the sign of a synapse comes from `inhibitory`, not from the counts)."
        )
    return out


def _check_gap_symmetric(gap: np.ndarray, neurons: tuple[str, ...], where: str) -> None:
    diff = np.abs(gap - gap.T)
    tol = 1e-9 * max(1.0, float(np.abs(gap).max(initial=0.0)))
    if (diff > tol).any():
        i, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
        raise ModwormError(
            f"{where}: gap must be symmetric (gap junctions have no direction), but "
            f"gap{_pair(neurons, i, j)} = {gap[i, j]} and gap{_pair(neurons, j, i)} = "
            f"{gap[j, i]} ({int((diff > tol).sum()) // 2} asymmetric pairs). If the file "
            "stores one direction only, use gap + gap.T."
        )


def _check_inhibitory(a: np.ndarray, n: int, where: str) -> np.ndarray:
    if a.shape != (n,):
        raise ModwormError(
            f"{where}: wrong shape of inhibitory: expected (n,) with n = len(neurons) = {n}, "
            f"got {a.shape}."
        )
    if a.dtype.kind == "b":
        return np.array(a, dtype=bool)
    if a.dtype.kind in "iuf" and np.isin(a, (0, 1)).all():
        return np.array(a, dtype=bool)
    raise ModwormError(
        f"{where}: inhibitory must be booleans (True = inhibitory presynaptic neuron); "
        f"got dtype {a.dtype} with values other than 0/1."
    )


@dataclass(frozen=True, eq=False, kw_only=True)
class Connectome:
    """Gap-junction and chemical-synapse counts between named neurons (immutable).

    Parameters
    ----------
    name : str
        Short name of the dataset, e.g. ``"varshney2011"``.
    neurons : tuple of str
        Neuron names; numbered classes are stored with two digits (``VB01``).
    gap : ndarray, shape (n, n)
        ``gap[i, j]`` = number of gap junctions between neurons i and j (symmetric;
        the diagonal holds self-junctions where the data has them).
    syn : ndarray, shape (n, n)
        ``syn[j, i]`` = number of chemical synapses from presynaptic j (row) to
        postsynaptic i (column).
    inhibitory : ndarray of bool, shape (n,)
        Presynaptic type: True where a neuron's synapses are inhibitory.
    provenance : str
        Where the data come from and what was done to them.

    Notes
    -----
    docs/equations.md §2 turns the counts into conductances, :math:`W^g_{ij} = g_{gap}\\,
    \\mathrm{gap}_{ij}` and :math:`W^s_{ij} = g_{syn}\\, \\mathrm{syn}_{ji}`. Arrays are
    copied to float64 and made read-only; change a connectome with :meth:`ablate`,
    :meth:`ablate_connections`, :meth:`reorder` or :func:`dataclasses.replace`.
    """

    name: str
    neurons: tuple[str, ...]
    gap: np.ndarray
    syn: np.ndarray
    inhibitory: np.ndarray
    provenance: str = ""
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        where = f"Connectome {self.name!r}"
        if isinstance(self.neurons, str):
            raise ModwormError(f"{where}: neurons must be a sequence of names, not one string.")
        neurons = tuple(two_digit_name(str(n)) for n in self.neurons)
        if len(set(neurons)) != len(neurons):
            raise ModwormError(f"{where}: neurons has duplicate names {_duplicates(neurons)}.")
        gap = _check_counts("gap", np.asarray(self.gap), neurons, where)
        syn = _check_counts("syn", np.asarray(self.syn), neurons, where)
        _check_gap_symmetric(gap, neurons, where)
        inh = _check_inhibitory(np.asarray(self.inhibitory), len(neurons), where)
        set_ = functools.partial(object.__setattr__, self)
        set_("name", str(self.name))
        set_("neurons", neurons)
        set_("gap", _readonly(gap))
        set_("syn", _readonly(syn))
        set_("inhibitory", _readonly(inh))
        set_("provenance", str(self.provenance))
        set_("_index", {nm: i for i, nm in enumerate(neurons)})

    # --- basic queries ------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of neurons."""
        return len(self.neurons)

    def __repr__(self) -> str:
        return (
            f"Connectome({self.name!r}, {self.n} neurons, {self.syn.sum():g} synapses, "
            f"{self._gap_junctions():g} gap junctions)"
        )

    def index(self, name: str) -> int:
        """Position of neuron ``name`` in :attr:`neurons` (``"VB1"`` and ``"vb01"`` work).

        Raises
        ------
        UnknownNameError
            If the neuron is not in this connectome; lists the closest names.
        """
        spelled = two_digit_name(name)
        i = self._index.get(spelled)
        if i is None:
            i = self._index[canonical_name(name, valid=self.neurons)]
        return i

    def indices(self, names: Iterable[str]) -> np.ndarray:
        """Positions of several neurons (int array, in the given order)."""
        if isinstance(names, str):
            names = [names]
        return np.array([self.index(nm) for nm in names], dtype=np.intp)

    def _gap_junctions(self) -> float:
        return float(np.triu(self.gap, 1).sum() + np.trace(self.gap))

    def summary(self) -> str:
        """A few lines of text: neurons, synapses, edges, gap junctions."""
        syn_self = float(np.trace(self.syn))
        up = np.triu(self.gap, 1)
        diag = np.diag(self.gap)
        lines = [
            f"Connectome {self.name!r}: {self.n} neurons ({int(self.inhibitory.sum())} inhibitory)",
            f"  chemical synapses: {self.syn.sum():g} in {int(np.count_nonzero(self.syn))} "
            f"directed connections (self-synapses: {syn_self:g})",
            f"  gap junctions: {self._gap_junctions():g} = {up.sum():g} between "
            f"{int(np.count_nonzero(up))} neuron pairs + {diag.sum():g} self-junctions on "
            f"{int(np.count_nonzero(diag))} neurons (sum of the symmetric matrix: "
            f"{self.gap.sum():g})",
        ]
        if self.provenance:
            lines.append(f"  provenance: {self.provenance}")
        return "\n".join(lines)

    # --- derived connectomes ------------------------------------------------------------

    def reorder(self, names: Iterable[str]) -> Connectome:
        """The same connectome with neurons in the order ``names``.

        Parameters
        ----------
        names : iterable of str
            Every neuron of this connectome exactly once, in the wanted order.

        Raises
        ------
        UnknownNameError
            If a name is not in this connectome.
        ModwormError
            If names repeat or some neurons are left out.
        """
        idx = self.indices(list(names))
        if len(set(idx.tolist())) != len(idx):
            dup = _duplicates(self.neurons[i] for i in idx)
            raise ModwormError(f"reorder: names repeat neurons {dup}; give each once.")
        if len(idx) != self.n:
            missing = [nm for i, nm in enumerate(self.neurons) if i not in set(idx.tolist())]
            raise ModwormError(
                f"reorder needs all {self.n} neurons of {self.name!r}; missing {missing[:10]}"
                f"{' ...' if len(missing) > 10 else ''} ({len(missing)} in all)."
            )
        return dataclasses.replace(
            self,
            neurons=tuple(self.neurons[i] for i in idx),
            gap=self.gap[np.ix_(idx, idx)],
            syn=self.syn[np.ix_(idx, idx)],
            inhibitory=self.inhibitory[idx],
        )

    def ablate(self, neurons: Iterable[str]) -> Connectome:
        """A copy in which the given neurons lose every gap junction and synapse.

        Rows and columns of ``gap`` and ``syn`` of these neurons are set to zero
        (docs/equations.md §2); the neurons stay in the connectome.

        Parameters
        ----------
        neurons : iterable of str
            Names of the neurons to ablate (e.g. ``["AVAL", "AVAR"]``).
        """
        if isinstance(neurons, str):
            neurons = [neurons]
        idx = self.indices(neurons)
        gap = self.gap.copy()
        syn = self.syn.copy()
        gap[idx, :] = 0.0
        gap[:, idx] = 0.0
        syn[idx, :] = 0.0
        syn[:, idx] = 0.0
        names = ", ".join(self.neurons[i] for i in idx)
        return dataclasses.replace(
            self, gap=gap, syn=syn, provenance=self._more_provenance(f"ablated neurons {names}")
        )

    def ablate_connections(
        self, pairs: Iterable[tuple[str, str]], kind: ConnectionKind = "syn"
    ) -> Connectome:
        """A copy without the given connections.

        Parameters
        ----------
        pairs : iterable of (str, str)
            ``(pre, post)`` neuron pairs.
        kind : {"syn", "gap", "both"}
            ``"syn"`` zeroes the chemical synapses ``syn[pre, post]`` (one direction);
            ``"gap"`` zeroes the gap junctions ``gap[pre, post]`` and
            ``gap[post, pre]``; ``"both"`` does both. Pairs without such a connection
            are left as they are.
        """
        if kind not in _KINDS:
            raise ModwormError(
                f"ablate_connections: kind must be one of {list(_KINDS)}; got {kind!r}."
            )
        gap = self.gap.copy()
        syn = self.syn.copy()
        done = []
        for pair in pairs:
            if isinstance(pair, str) or len(tuple(pair)) != 2:
                raise ModwormError(
                    f"ablate_connections: each pair must be (pre, post); got {pair!r}."
                )
            pre, post = (self.index(nm) for nm in pair)
            if kind in ("syn", "both"):
                syn[pre, post] = 0.0
            if kind in ("gap", "both"):
                gap[pre, post] = 0.0
                gap[post, pre] = 0.0
            done.append(f"{self.neurons[pre]}->{self.neurons[post]}")
        note = f"ablated {kind} connections {', '.join(done)}"
        return dataclasses.replace(self, gap=gap, syn=syn, provenance=self._more_provenance(note))

    def _more_provenance(self, note: str) -> str:
        return f"{self.provenance}; {note}" if self.provenance else note

    # --- files --------------------------------------------------------------------------

    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write the connectome to a ``.npz`` file (atomically).

        The file holds ``neurons`` (str array), ``gap`` and ``syn`` (float64, n × n),
        ``inhibitory`` (bool, n), and ``name`` and ``provenance`` (0-d str arrays).
        It is read back with :meth:`from_npz`. Returns the path written.
        """
        return save_npz_atomic(
            path,
            neurons=np.array(self.neurons, dtype=str),
            gap=np.asarray(self.gap),
            syn=np.asarray(self.syn),
            inhibitory=np.asarray(self.inhibitory),
            name=np.array(self.name),
            provenance=np.array(self.provenance),
        )

    @classmethod
    def from_npz(cls, path: str | os.PathLike, *, name: str | None = None) -> Connectome:
        """Read a connectome ``.npz`` file and check it thoroughly.

        Parameters
        ----------
        path : str or path-like
            A ``.npz`` archive with ``neurons`` (str array of n names, either
            numbering style), ``gap`` and ``syn`` (n × n counts; row = presynaptic for
            ``syn``) and optionally ``inhibitory`` (bool, n). Without ``inhibitory``
            the GABAergic neurons of :func:`modworm.data.catalogue` are inhibitory.
            Optional 0-d string arrays ``name`` and ``provenance`` are kept.
        name : str, optional
            Name of the connectome; default the file's ``name`` array, else its stem.

        Raises
        ------
        ModwormError
            If arrays are missing, have the wrong shape or type, ``gap`` is not
            symmetric, counts are negative or not finite, names repeat, or the file
            holds pickled objects.
        UnknownNameError
            If a neuron is not one of the model's 279 neurons (lists the closest names).
        """
        p = Path(path)
        where = f"connectome file {str(p)!r}"
        z = load_npz(p, what="connectome file", required=("neurons", "gap", "syn"))
        raw = np.asarray(z["neurons"])
        if raw.dtype.kind == "S":
            raw = raw.astype(str)
        if raw.dtype.kind != "U" or raw.ndim != 1:
            raise ModwormError(
                f"{where}: neurons must be a 1-D array of names (numpy.array(names, dtype=str)); "
                f"got dtype {raw.dtype}, shape {raw.shape}."
            )
        cat = catalogue()
        neurons = []
        for nm in raw.tolist():
            try:
                neurons.append(cat.canonical(nm))
            except UnknownNameError as e:
                raise UnknownNameError(f"{where}: {e}") from None
        if len(set(neurons)) != len(neurons):
            raise ModwormError(f"{where}: neurons has duplicate names {_duplicates(neurons)}.")
        nt = tuple(neurons)
        gap = _check_counts("gap", np.asarray(z["gap"]), nt, where)
        syn = _check_counts("syn", np.asarray(z["syn"]), nt, where)
        _check_gap_symmetric(gap, nt, where)
        if "inhibitory" in z:
            inh = _check_inhibitory(np.asarray(z["inhibitory"]), len(nt), where)
            inh_note = "inhibitory from the file"
        else:
            inh = cat.inhibitory[cat.indices(nt)]
            inh_note = "inhibitory = GABAergic neurons of the catalogue"
        if name is None:
            name = str(z["name"]) if "name" in z and z["name"].ndim == 0 else p.stem
        prov = str(z["provenance"]) if "provenance" in z and z["provenance"].ndim == 0 else ""
        prov = f"{prov}; " if prov else ""
        return cls(
            name=name,
            neurons=nt,
            gap=gap,
            syn=syn,
            inhibitory=inh,
            provenance=f"{prov}read from {p} ({inh_note})",
        )
