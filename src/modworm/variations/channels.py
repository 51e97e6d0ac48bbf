"""Neurons with non-linear channels (paper §3.8.1 variation (1), Fig. 7, Table 1;
docs/equations.md §8.4): AWA (Liu et al. 2018) and AVL (Jiang et al. 2022) as Hodgkin–Huxley
membranes from :mod:`modworm.neural.channels` (docs/channels.md), attached with
:meth:`~modworm.neural.NervousSystem.with_channels`."""

from __future__ import annotations

from modworm.neural.channels import PRESETS
from modworm.variations.registry import Variation, register

__all__ = ["NONLINEAR_CHANNELS", "with_awa_avl"]


def with_awa_avl(system):
    """``system`` with the AWA and AVL channel models on AWAL, AWAR and AVL."""
    membranes = {}
    for _cls, (make, names) in PRESETS.items():
        for nm in names:
            membranes[nm] = make()
    return system.with_channels(membranes)


NONLINEAR_CHANNELS = register(
    Variation(
        name="channels",
        title="Non-linear channels (AWA, AVL)",
        source="paper §3.8.1 variation (1), Fig. 7, Table 1, SM Fig. S13C; models: Liu et al. "
        "2018 (AWA), Jiang et al. 2022 (AVL), docs/channels.md",
        description="AWAL, AWAR and AVL get their voltage-gated channels (modworm.neural."
        "channels.AWA, AVL); the integrator's substeps rise to resolve their spikes",
        system=with_awa_avl,
    )
)
