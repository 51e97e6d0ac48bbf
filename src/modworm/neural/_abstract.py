"""Interfaces of the nervous-system modules (docs/equations.md §2).

Every current of the base model is *linear in the membrane voltage given the synaptic
state* ``s``::

    I(V) = K V + g(s) ∘ V - j(s)                         (pA)

with a constant matrix ``K`` (gap-junction Laplacian), a state-dependent diagonal
conductance ``g(s)`` (leak, synapses) and an offset ``j(s)``. The engine's
integrator exploits exactly this structure, so a module describes itself by these
three terms and, for the network at rest, by its resting terms (used by the
resting-potential solve ``Vth``). Replacing a module means providing another class
with the same methods.
"""

from __future__ import annotations

import abc

import equinox as eqx
from jaxtyping import Array, Float

__all__ = ["AbstractLinearCurrent", "AbstractSynapse", "SynapticTerms"]


class AbstractLinearCurrent(eqx.Module):
    """A membrane current ``I = K V + g ∘ V - j`` with constant ``K``, ``g`` and ``j``."""

    @abc.abstractmethod
    def current_pA(self, V_mV: Float[Array, " n"]) -> Float[Array, " n"]:
        """The current (pA, positive outward) at voltage ``V_mV``."""

    @abc.abstractmethod
    def matrix_nS(self) -> Float[Array, "n n"] | None:
        """The constant coupling matrix ``K`` (nS), or ``None`` if the current has none."""

    @abc.abstractmethod
    def diagonal_nS(self) -> Float[Array, " n"]:
        """The diagonal conductance ``g`` (nS)."""

    @abc.abstractmethod
    def offset_pA(self) -> Float[Array, " n"]:
        """The offset ``j`` (pA)."""


class SynapticTerms(eqx.Module):
    """Precomputed operators of a synapse module (returned by ``AbstractSynapse.prepare``).

    Calling it with the synaptic state gives the diagonal conductance ``g(s)`` (nS) and
    the offset ``j(s)`` (pA) of the synaptic current ``I = g(s) ∘ V - j(s)``.
    """

    @abc.abstractmethod
    def __call__(self, s: Float[Array, " n"]) -> tuple[Float[Array, " n"], Float[Array, " n"]]:
        """``(g(s), j(s))``."""


class AbstractSynapse(eqx.Module):
    """A chemical-synapse module: its current and the dynamics of its activity ``s``.

    The abstract methods are required. Three optional hooks let a module change how the
    engine integrates it; the defaults below mean "nothing special", and
    ``tests/test_module_interface.py`` checks every module class against them:

    - :attr:`max_step_s`: the longest step (s) the default integrators may take with
      this module (``None``: no limit); e.g. the static synapses' 1.25 ms.
    - :meth:`prepare_sparse`: :meth:`prepare` as products over the nonzero synapses, for
      the single-run drivers (``None``: use :meth:`prepare`).
    - :attr:`voltage_substep`: ``None``, or a method that replaces the integrator's
      linear voltage solve by an implicit one (signature of
      :meth:`StaticSynapses.voltage_substep <modworm.neural.StaticSynapses.voltage_substep>`).
    """

    #: Longest step (s) the default integrators take with this module; None: no limit.
    max_step_s = None
    #: None, or a method ``(ops, V, V_prev, I0, I1, Vth0, Vth1, V_E, KVE, tol,
    #: channels=None) -> (V_next, ok)`` used instead of the integrator's voltage solve.
    voltage_substep = None

    def prepare_sparse(
        self, bucket: int = 256, max_density: float = 0.25
    ) -> SynapticTerms | None:
        """:meth:`prepare` over the nonzero synapses, or ``None`` (the default: the
        engine then uses :meth:`prepare`). ``bucket``: pad the count to a multiple of
        it; ``max_density``: the largest share of nonzeros worth it."""
        return None

    @abc.abstractmethod
    def current_pA(self, V_mV: Float[Array, " n"], s: Float[Array, " n"]) -> Float[Array, " n"]:
        """Synaptic current (pA) into each postsynaptic neuron (Eq. 3)."""

    @abc.abstractmethod
    def prepare(self) -> SynapticTerms:
        """Operators reused at every step (computed once per simulation)."""

    @abc.abstractmethod
    def activity_derivative(
        self, s: Float[Array, " n"], dV_mV: Float[Array, " n"]
    ) -> Float[Array, " n"]:
        """``ds/dt`` (1/s) given the displacement from rest ``dV = V - Vth`` (Eq. 4)."""

    @abc.abstractmethod
    def advance_activity(
        self, s: Float[Array, " n"], dV_mV: Float[Array, " n"], dt_s: float
    ) -> Float[Array, " n"]:
        """``s`` after ``dt_s`` with ``dV`` held fixed (the integrator's activity update)."""

    @abc.abstractmethod
    def resting_activity(self) -> Float[Array, " n"]:
        """The activity of every synapse at network rest (``s_eq``)."""

    @abc.abstractmethod
    def resting_terms(self) -> tuple[Float[Array, " n"], Float[Array, " n"]]:
        """``(d, b)`` of the resting-potential solve (docs/equations.md §2, Vth)."""
