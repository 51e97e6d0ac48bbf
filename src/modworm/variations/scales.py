"""Per-connection scale factors α (SM §XIII): one factor per existing connection.

A model change like the other variations (the fitted connectome of Table 1 row 2,
:func:`~modworm.variations.optimized_connectome`, is α applied); :mod:`modworm.fitting`
fits α.

The paper optimises a factor :math:`\\alpha_{ij}` on every existing synapse weight and
every existing gap junction of the connectome (5146 factors for its data), each in
``[0.5, 1.5]``. :class:`ConnectionScales` fixes which connections those are for one
nervous system (the nonzero synapse weights, post × pre, and the nonzero gap junctions
of the upper triangle: one factor per junction, so the gap matrix stays symmetric) and
applies a vector ``α`` of that length to a :class:`~modworm.model.WormModel`.
:meth:`ConnectionScales.apply` is made of JAX operations only, so it can be traced:
``jax.grad`` of a loss of ``apply(model, α)`` is the gradient with respect to ``α``, and
a population of models built from different ``α`` runs as one batched ensemble
(:func:`modworm.engine.batch.simulate_batch` stacks the differing weight arrays).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from modworm._errors import ModwormError
from modworm.neural.gap_junction import GapJunctions

__all__ = ["DEFAULT_RANGE", "ConnectionScales"]

#: The paper's range of the scale factors (SM §XIII).
DEFAULT_RANGE = (0.5, 1.5)


def _gap_weights(system):
    found = [c for c in system.currents if isinstance(c, GapJunctions)]
    if len(found) != 1:
        raise ModwormError(
            f"ConnectionScales: the nervous system must have exactly one GapJunctions current; "
            f"it has {len(found)}."
        )
    return np.asarray(found[0].weights_nS, dtype=float)


@dataclasses.dataclass(frozen=True, eq=False)
class ConnectionScales:
    """Which connections of a nervous system carry a scale factor, and how α applies.

    Attributes
    ----------
    syn_post, syn_pre:
        Indices (post, pre) of the nonzero chemical-synapse weights, row-major order.
    gap_a, gap_b:
        Indices ``a < b`` of the nonzero gap junctions (upper triangle, row-major);
        the factor scales both ``W[a, b]`` and ``W[b, a]``.
    low, high:
        The factors' range (default the paper's ``[0.5, 1.5]``).

    ``α`` is one vector: the synapse factors first (``n_syn``), then the gap factors
    (``n_gap``); ``α = 1`` is the unchanged model.
    """

    syn_post: np.ndarray
    syn_pre: np.ndarray
    gap_a: np.ndarray
    gap_b: np.ndarray
    n_neurons: int
    low: float = DEFAULT_RANGE[0]
    high: float = DEFAULT_RANGE[1]

    @classmethod
    def of(cls, model, *, low: float = DEFAULT_RANGE[0], high: float = DEFAULT_RANGE[1]):
        """The connections of ``model`` (a WormModel or a NervousSystem)."""
        if not (np.isfinite(low) and np.isfinite(high) and 0 <= low < 1 < high):
            raise ModwormError(
                f"ConnectionScales: the range must satisfy 0 <= low < 1 < high; "
                f"got [{low}, {high}]."
            )
        system = getattr(model, "nervous_system", model)
        syn = getattr(system.synapse, "weights_nS", None)
        if syn is None:
            raise ModwormError(
                f"ConnectionScales: the synapse module {type(system.synapse).__name__} has no "
                "`weights_nS` field (n×n, post × pre), so its weights cannot be scaled."
            )
        W = np.asarray(syn, dtype=float)
        G = _gap_weights(system)
        post, pre = np.nonzero(W)
        a, b = np.nonzero(np.triu(G, 1))
        return cls(post, pre, a, b, int(system.n), float(low), float(high))

    @property
    def n_syn(self) -> int:
        return int(self.syn_post.size)

    @property
    def n_gap(self) -> int:
        return int(self.gap_a.size)

    @property
    def size(self) -> int:
        """Number of factors (``n_syn + n_gap``)."""
        return self.n_syn + self.n_gap

    def ones(self) -> np.ndarray:
        """α of the unchanged model."""
        return np.ones(self.size)

    def random(self, rng: np.random.Generator) -> np.ndarray:
        """α uniform in the range (one draw per factor)."""
        return rng.uniform(self.low, self.high, size=self.size)

    def clip(self, alpha):
        """α clipped to the range (NumPy or JAX arrays)."""
        mod = np if isinstance(alpha, np.ndarray) else jnp
        return mod.clip(alpha, self.low, self.high)

    def check(self, alpha) -> None:
        shape = np.shape(alpha)
        if shape != (self.size,):
            raise ModwormError(
                f"ConnectionScales: α must have shape ({self.size},) ({self.n_syn} synapse + "
                f"{self.n_gap} gap factors); got {shape}."
            )

    def factor_matrices(self, alpha):
        """``(syn, gap)`` factor matrices (n × n; ones off the connections; gap symmetric)."""
        self.check(alpha)
        alpha = jnp.asarray(alpha)
        n = self.n_neurons
        syn = jnp.ones((n, n)).at[self.syn_post, self.syn_pre].set(alpha[: self.n_syn])
        ag = alpha[self.n_syn :]
        gap = jnp.ones((n, n)).at[self.gap_a, self.gap_b].set(ag).at[self.gap_b, self.gap_a].set(ag)
        return syn, gap

    def apply(self, model, alpha):
        """A copy of ``model`` (WormModel or NervousSystem) with the weights times α.

        Traceable (``jit``, ``grad``, ``vmap``): only array operations on the weights.
        """
        system = getattr(model, "nervous_system", model)
        if system.n != self.n_neurons:
            raise ModwormError(
                f"ConnectionScales: made for {self.n_neurons} neurons; this system has {system.n}."
            )
        syn_f, gap_f = self.factor_matrices(alpha)
        currents = tuple(
            eqx.tree_at(lambda c: c.weights_nS, c, c.weights_nS * gap_f)
            if isinstance(c, GapJunctions)
            else c
            for c in system.currents
        )
        synapse = eqx.tree_at(
            lambda c: c.weights_nS, system.synapse, system.synapse.weights_nS * syn_f
        )
        scaled = system.replace(currents=currents, synapse=synapse)
        return scaled if model is system else model.replace(nervous_system=scaled)

    def describe(self) -> dict:
        return {
            "n_syn": self.n_syn,
            "n_gap": self.n_gap,
            "low": self.low,
            "high": self.high,
        }
