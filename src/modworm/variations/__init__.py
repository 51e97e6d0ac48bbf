"""Model variations (paper §3.8, Fig. 7, Table 1; docs/equations.md §8).

Each variation is a named function ``WormModel → WormModel`` with its source, kept in a
registry (:func:`variations`, ``modworm variations list``):

* ``static-synapses`` — ``s = σ(ΔV)`` instead of Eq. 4 (SM §XIV)
* ``updated-connectome`` — Cook et al. 2019 (a spec change, ±10 % weights per trial)
* ``lgc55`` — RIM → LGC-55-expressing synapses inhibitory (per-connection polarity)
* ``channels`` — AWA and AVL with non-linear channels
* ``all`` — updated-connectome + lgc55 + channels

:func:`optimized_connectome` makes the variation "updated connectome × fitted scale
factors" (Table 1 row 2) from a fit's result; :class:`ConnectionScales`
(``variations/scales.py``) is how such factors apply to a model (:mod:`modworm.fitting`
fits them). The Table 1 comparison runs ensembles: it is
:mod:`modworm.surveys.compare`.

>>> from modworm.variations import get_variation, lgc55   # doctest: +SKIP
>>> model = get_variation("lgc55")(default_model())
>>> model = lgc55(neurons=["AVB"])(default_model())
"""

# each variation module registers its variation on import (the registry's built-ins)
from modworm.variations import (  # noqa: F401
    all_variations,
    channels,
    static_synapses,
    updated_connectome,
)
from modworm.variations.lgc55 import LGC55_EXPRESSING, TYRAMINERGIC, lgc55, lgc55_polarity
from modworm.variations.optimized import optimized_connectome
from modworm.variations.registry import (
    Variation,
    apply_variations,
    get_variation,
    register,
    variation_names,
    variations,
)
from modworm.variations.scales import ConnectionScales

__all__ = [
    "LGC55_EXPRESSING",
    "TYRAMINERGIC",
    "ConnectionScales",
    "Variation",
    "apply_variations",
    "get_variation",
    "lgc55",
    "lgc55_polarity",
    "optimized_connectome",
    "register",
    "variation_names",
    "variations",
]
