"""Updated connectome (paper §3.8.1 variation (2), Fig. 7, Table 1; docs/equations.md §8.2):
Cook et al. 2019 hermaphrodite gap and chemical adjacency (SI 5, corrected July 2020),
restricted to the 279 neurons, with the authors' adjustments (``cook2019-adjusted``).
In the paper's ensembles every trial's synaptic weights vary by ±10 % (Fig. 7B/C)."""

from __future__ import annotations

from modworm.variations.registry import Variation, register

__all__ = ["UPDATED_CONNECTOME"]

UPDATED_CONNECTOME = register(
    Variation(
        name="updated-connectome",
        title="Updated connectomes",
        source="paper §3.8.1 variation (2), Fig. 7, Table 1, SM Fig. S13B; data: Cook et al. "
        "2019 (modworm.data 'cook2019-adjusted')",
        description="the nervous system built on cook2019-adjusted (same parameters); "
        "ensembles add ±10 % noise on every connection weight per trial",
        spec_changes={"model.connectome": "cook2019-adjusted"},
        trial_weight_noise=0.10,
    )
)
