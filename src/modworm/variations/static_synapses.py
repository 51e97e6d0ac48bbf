"""Static nonlinear synapses (paper §3.8.3, SM §XIV, Table 1 row 1; docs/equations.md §8.1):
``s = σ(ΔV)`` replaces Eq. 4 (:class:`modworm.neural.static_synapse.StaticSynapses`)."""

from __future__ import annotations

from modworm.neural.static_synapse import with_static_synapses
from modworm.variations.registry import Variation, register

__all__ = ["STATIC_SYNAPSES"]


def _static(system):
    return with_static_synapses(system)


STATIC_SYNAPSES = register(
    Variation(
        name="static-synapses",
        title="Static Nonlinear Synapses",
        source="paper §3.8.3, SM §XIV (Eqs. 35-36), Table 1 row 1",
        description="the synapse module replaced by StaticSynapses: s = σ(β ΔV) from the "
        "presynaptic displacement, same weights and reversal potentials (β and the "
        "resting activity: docs/variations.md)",
        system=_static,
    )
)
