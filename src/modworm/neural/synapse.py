"""Graded chemical synapses (module iii): docs/equations.md §2, Eqs. 3–5."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from modworm.neural._abstract import AbstractSynapse, SynapticTerms

__all__ = ["GradedSynapses"]


class _GradedTerms(SynapticTerms):
    stacked_nS: Float[Array, "2n n"]  # [W ; W ∘ E]

    def __call__(self, s):
        n = s.shape[0]
        out = self.stacked_nS @ s
        return out[:n], out[n:]


class _SparseGradedTerms(SynapticTerms):
    """The same ``(W s, (W ∘ E) s)`` over the nonzero synapses only (sorted by row).

    ``rows``/``cols`` are post/pre indices; entries beyond the synapse count are padding
    (weight 0 on the last row), so that systems whose counts round to the same bucket
    share one compiled program.
    """

    rows: Int[Array, " nnz"]
    cols: Int[Array, " nnz"]
    w: Float[Array, " nnz"]
    we: Float[Array, " nnz"]
    n: int = eqx.field(static=True)

    def __call__(self, s):
        sg = s[self.cols]
        g = jax.ops.segment_sum(self.w * sg, self.rows, self.n, indices_are_sorted=True)
        j = jax.ops.segment_sum(self.we * sg, self.rows, self.n, indices_are_sorted=True)
        return g, j


class GradedSynapses(AbstractSynapse):
    r"""Graded (non-spiking) chemical synapses with a first-order activity variable.

    Notes
    -----
    .. math::
        I^{syn}_i = \sum_j W^s_{ij} s_j (V_i - E_{ij}) \qquad (Eq. 3)

        \dot s_i = a_r\,\phi(V_i - V^{th}_i)(1 - s_i) - a_d s_i, \quad
        \phi(x) = 1/(1 + e^{-\beta x}) \qquad (Eqs. 4–5)

    Fields map to symbols: ``weights_nS[i, j]`` = :math:`W^s_{ij} = g_{syn}\,
    \mathrm{syn}[j, i]` (post ``i``, pre ``j``), ``reversal_mV[i, j]`` = :math:`E_{ij}`
    (per connection, so a polarity change such as LGC-55 is a new value),
    ``rise_rate_per_s`` = :math:`a_r`, ``decay_rate_per_s`` = :math:`a_d`,
    ``sigmoid_slope_per_mV`` = :math:`\beta` (scalars or one per presynaptic neuron),
    ``resting_s`` = :math:`s_{eq}` used by the resting-potential solve.

    The resting terms reproduce the reference implementation: the diagonal
    :math:`d_i = s_{eq}\sum_{j \ne i} W^s_{ij}` excludes self-synapses while
    :math:`b_i = s_{eq} \sum_j W^s_{ij} E_{ij}` includes them (docs/equations.md §2).
    """

    weights_nS: Float[Array, "n n"]
    reversal_mV: Float[Array, "n n"]
    rise_rate_per_s: Float[Array, ...]
    decay_rate_per_s: Float[Array, ...]
    sigmoid_slope_per_mV: Float[Array, ...]
    resting_s: Float[Array, ...]

    def __check_init__(self):
        ws, es = jnp.shape(self.weights_nS), jnp.shape(self.reversal_mV)
        if len(ws) != 2 or ws[0] != ws[1] or ws != es:
            raise ValueError(
                "GradedSynapses: weights_nS and reversal_mV must both be square (n, n) of the "
                f"same shape; got {ws} and {es}."
            )

    def _phi(self, dV_mV):
        return jax.nn.sigmoid(self.sigmoid_slope_per_mV * dV_mV)

    def current_pA(self, V_mV, s):
        return V_mV * (self.weights_nS @ s) - (self.weights_nS * self.reversal_mV) @ s

    def prepare(self):
        return _GradedTerms(
            jnp.concatenate([self.weights_nS, self.weights_nS * self.reversal_mV], axis=0)
        )

    def prepare_sparse(self, bucket: int = 256, max_density: float = 0.25):
        """:meth:`prepare` as products over the nonzero synapses, or ``None``.

        For concrete (not traced) weights with at most ``max_density`` nonzeros: the
        connectomes have 2–4 % (2305 of 77 841 entries for the adjusted Varshney
        data), and the two dense ``(n, n)`` products per integration step were the
        largest memory traffic of the nervous system (``docs/integrator.md``, "Cost").
        The count is rounded up to a multiple of ``bucket`` (padding with zero weights),
        so ablations that remove a few synapses reuse the compiled program. Returns
        ``None`` when the weights are traced (inside ``jit``/``vmap``) or too dense; use
        :meth:`prepare` then.
        """
        w, e = self.weights_nS, self.reversal_mV
        if isinstance(w, jax.core.Tracer) or isinstance(e, jax.core.Tracer):
            return None
        W = np.asarray(w, dtype=float)
        WE = W * np.asarray(e, dtype=float)
        n = W.shape[0]
        rows, cols = np.nonzero(W)  # row-major: sorted by row
        nnz = rows.size
        if nnz > max_density * W.size:
            return None
        size = max(bucket, -(-nnz // bucket) * bucket)
        pad = size - nnz
        return _SparseGradedTerms(
            rows=jnp.asarray(np.concatenate([rows, np.full(pad, n - 1)]), dtype=jnp.int32),
            cols=jnp.asarray(np.concatenate([cols, np.zeros(pad, dtype=int)]), dtype=jnp.int32),
            w=jnp.asarray(np.concatenate([W[rows, cols], np.zeros(pad)])),
            we=jnp.asarray(np.concatenate([WE[rows, cols], np.zeros(pad)])),
            n=n,
        )

    def activity_derivative(self, s, dV_mV):
        return self.rise_rate_per_s * self._phi(dV_mV) * (1.0 - s) - self.decay_rate_per_s * s

    def advance_activity(self, s, dV_mV, dt_s):
        # Eq. 4 is linear in s for fixed dV: exact exponential update.
        r = self.rise_rate_per_s * self._phi(dV_mV)
        k = r + self.decay_rate_per_s
        s_inf = r / k
        return s_inf + (s - s_inf) * jnp.exp(-k * dt_s)

    def resting_activity(self):
        return jnp.broadcast_to(self.resting_s, (self.weights_nS.shape[0],))

    def resting_terms(self):
        s_eq = self.resting_activity()
        w = self.weights_nS
        d = w @ s_eq - jnp.diagonal(w) * s_eq
        b = (w * self.reversal_mV) @ s_eq
        return d, b
