"""SVD/PCA of neural activity (docs/equations.md §9, SM §V)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._inputs import delta_v

__all__ = ["NeuralPCA", "neural_pca"]


@dataclasses.dataclass(frozen=True)
class NeuralPCA:
    """Result of :func:`neural_pca`.

    Attributes
    ----------
    singular_values:
        :math:`\\sigma_k` of ΔV (mV·√samples), all modes, decreasing.
    energies:
        :math:`\\sigma_k^2 / \\sum_j \\sigma_j^2` (dimensionless, sums to 1).
    modes:
        (n_neurons, n_modes) neuron weights of the first modes (orthonormal columns,
        dimensionless; each column's largest-magnitude entry is positive).
    projections:
        (T', n_modes) projections of ΔV on the modes over time (mV).
    time_s:
        (T',) times of the projections (s), after the discarded transient.
    neuron_names:
        Neuron names of the rows of :attr:`modes` (``None`` if not given).
    top_neurons:
        Per group label, the neurons with the largest :math:`|w_{i,1}|` (PC1 weight),
        largest first (empty without names and groups).
    """

    singular_values: np.ndarray
    energies: np.ndarray
    modes: np.ndarray
    projections: np.ndarray
    time_s: np.ndarray
    neuron_names: tuple[str, ...] | None
    top_neurons: Mapping[str, tuple[str, ...]]

    @property
    def cumulative_energies(self) -> np.ndarray:
        """Energy of the first k modes together (k = 1, 2, …): ``cumsum(energies)``."""
        return np.cumsum(self.energies)

    def summary(self, n_energies: int = 10) -> dict:
        """JSON-ready numbers: energies of the first modes, cumulative energies, top neurons."""
        k = min(n_energies, self.energies.size)
        return {
            "n_neurons": int(self.modes.shape[0]),
            "t0_s": float(self.time_s[0]),
            "t1_s": float(self.time_s[-1]),
            "energies": [float(e) for e in self.energies[:k]],
            "cumulative_energies": [float(e) for e in self.cumulative_energies[:k]],
            "pc1_energy": float(self.energies[0]),
            "pc1_pc2_energy": float(self.cumulative_energies[min(1, k - 1)]),
            "top_neurons_pc1": {g: list(v) for g, v in self.top_neurons.items()},
        }


def neural_pca(
    V: ArrayLike | xr.Dataset,
    Vth: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    neuron_names: Sequence[str] | None = None,
    groups: Sequence[str] | Mapping[str, str] | None = None,
    discard_s: float = 1.0,
    n_modes: int = 3,
    n_top: int = 5,
    center: bool = False,
    neurons: Sequence[str] | None = None,
    t1_s: float | None = None,
) -> NeuralPCA:
    r"""SVD of the voltage displacement from rest, :math:`\Delta V = V - V_{th}`.

    Parameters
    ----------
    V, Vth, t_s:
        Voltages and resting potentials (time × neurons, mV) and frame times (s); or a
        result Dataset with ``V``, ``Vth`` (dims ``time``, ``neuron``; neuron names from
        the ``neuron`` coordinate, groups from a ``group`` coordinate if present).
        ``Vth=None`` means ``V`` is already :math:`\Delta V`.
    neuron_names:
        Names of the n neurons (columns of V), for :attr:`NeuralPCA.top_neurons`.
    groups:
        The group of each neuron (``"sensory"``, ``"inter"``, ``"motor"``, …), as a
        sequence aligned with the neurons or a name → group mapping.
    discard_s:
        Transient dropped from the start (s), default 1 (docs/equations.md §2).
    n_modes:
        Modes whose weights and projections are returned (default 3).
    n_top:
        Neurons listed per group (default 5).
    center:
        Subtract each neuron's time mean before the SVD (classical PCA). Default
        ``False``: the SVD of ΔV itself, as in the paper.
    neurons:
        Decompose only these neurons: names and/or group labels (``["motor"]`` for
        the motor neurons of Fig. 3D/H; ``["VB", "DB"]``-style class prefixes are not
        expanded). Default all.
    t1_s:
        End of the analysed window (s, included); default the end of the run.

    Returns
    -------
    NeuralPCA

    Notes
    -----
    With :math:`X = \Delta V^\top` (neurons × time),
    :math:`X = U \Sigma W^\top`; energy :math:`E_k = \sigma_k^2/\sum_j\sigma_j^2`,
    projections :math:`p_k(t) = \sigma_k W_{tk} = (U^\top X)_{kt}`, weights
    :math:`U_{ik}`.
    """
    owner = "neural_pca"
    dv, t, names, ds_groups = delta_v(owner, V, Vth, t_s, neuron_names)
    labels = _group_labels(owner, groups if groups is not None else ds_groups, names, dv.shape[1])
    if neurons is not None:
        cols = _select_neurons(owner, neurons, names, labels)
        dv = dv[:, cols]
        names = None if names is None else tuple(names[i] for i in cols)
        labels = None if labels is None else [labels[i] for i in cols]
    if not np.isfinite(discard_s) or discard_s < 0:
        raise ModwormError(f"`{owner}.discard_s` must be >= 0 (s); got {discard_s!r}.")
    keep = t >= t[0] + float(discard_s) - 1e-9
    if t1_s is not None:
        keep &= t <= float(t1_s) + 1e-9
    if keep.sum() < 2:
        raise ModwormError(
            f"`{owner}`: after discarding {discard_s} s (and up to t1_s={t1_s}) fewer than two "
            "frames remain."
        )
    x = dv[keep].T  # neurons × time
    if center:
        x = x - x.mean(axis=1, keepdims=True)
    n = x.shape[0]
    if not 1 <= n_modes <= min(x.shape):
        raise ModwormError(
            f"`{owner}.n_modes` must be between 1 and {min(x.shape)}; got {n_modes}."
        )
    u, sv, _ = np.linalg.svd(x, full_matrices=False)
    total = float((sv**2).sum())
    if total == 0:
        raise ModwormError(f"`{owner}`: ΔV is zero everywhere; nothing to decompose.")
    u = u[:, :n_modes]
    idx = np.argmax(np.abs(u), axis=0)
    u = u * np.sign(u[idx, np.arange(n_modes)])
    proj = (u.T @ x).T

    top: dict[str, tuple[str, ...]] = {}
    if labels is not None and names is not None:
        w1 = np.abs(u[:, 0])
        for g in dict.fromkeys(labels):
            members = [i for i in range(n) if labels[i] == g]
            best = sorted(members, key=lambda i: -w1[i])[:n_top]
            top[g] = tuple(names[i] for i in best)
    return NeuralPCA(
        singular_values=sv,
        energies=sv**2 / total,
        modes=u,
        projections=proj,
        time_s=t[keep],
        neuron_names=names,
        top_neurons=top,
    )


def _select_neurons(owner, wanted, names, labels):
    """Column indices of the neurons named in ``wanted`` (names or group labels)."""
    if isinstance(wanted, str):
        wanted = [wanted]
    cols: list[int] = []
    for w in wanted:
        w = str(w)
        hit = [i for i, g in enumerate(labels or []) if g == w]
        if not hit and names is not None:
            hit = [i for i, nm in enumerate(names) if nm == w]
        if not hit:
            known = sorted(set(labels or []))
            raise ModwormError(
                f"`{owner}.neurons`: {w!r} is neither a neuron name nor a group label"
                + (f" (groups: {known})" if known else "")
                + "; list the neurons with `modworm neurons`."
            )
        cols.extend(i for i in hit if i not in cols)
    if len(cols) < 2:
        raise ModwormError(f"`{owner}.neurons` selects {len(cols)} neuron(s); need at least 2.")
    return sorted(cols)


def _group_labels(owner, groups, names, n):
    if groups is None:
        return None
    if isinstance(groups, Mapping):
        if names is None:
            raise ModwormError(f"`{owner}`: a name → group mapping needs `neuron_names`.")
        missing = [nm for nm in names if nm not in groups]
        if missing:
            raise ModwormError(
                f"`{owner}.groups` has no group for {len(missing)} neuron(s), e.g. {missing[:5]}."
            )
        return [str(groups[nm]) for nm in names]
    labels = [str(g) for g in groups]
    if len(labels) != n:
        raise ModwormError(f"`{owner}.groups` has {len(labels)} labels for {n} neurons.")
    return labels
