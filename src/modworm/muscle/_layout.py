"""Muscle layout: the 96 body-wall muscles and the 48 forces the body receives
(docs/equations.md §4).

Rows of the neuron-to-muscle map follow :data:`modworm.anatomy.MUSCLE_NAMES`
(segment-major ``MDL01, MDR01, MVL01, MVR01, MDL02, …``). The body takes 48 forces:
the 24 dorsal segments (head → tail) then the 24 ventral ones. The index arrays below
say which rows make up each quadrant; they are computed from the names, not assumed.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from modworm.anatomy import MUSCLE_NAMES

__all__ = [
    "DORSAL_LEFT",
    "DORSAL_RIGHT",
    "N_FORCES",
    "N_MUSCLES",
    "N_SEGMENTS",
    "VENTRAL_LEFT",
    "VENTRAL_RIGHT",
    "side_inputs",
]

#: Number of body-wall muscle rows of the map (``MVL24`` included, as a zero row).
N_MUSCLES = len(MUSCLE_NAMES)
#: Number of muscle segments per side (head → tail).
N_SEGMENTS = 24
#: Number of forces the body receives: dorsal 24 then ventral 24.
N_FORCES = 2 * N_SEGMENTS


def _rows(quadrant: str) -> np.ndarray:
    rows = np.array([MUSCLE_NAMES.index(f"{quadrant}{k:02d}") for k in range(1, N_SEGMENTS + 1)])
    rows.setflags(write=False)
    return rows


#: Rows of ``MDL01..MDL24`` in :data:`~modworm.anatomy.MUSCLE_NAMES` (head → tail).
DORSAL_LEFT = _rows("MDL")
#: Rows of ``MDR01..MDR24``.
DORSAL_RIGHT = _rows("MDR")
#: Rows of ``MVL01..MVL24`` (``MVL24`` does not exist: its row is zero).
VENTRAL_LEFT = _rows("MVL")
#: Rows of ``MVR01..MVR24``.
VENTRAL_RIGHT = _rows("MVR")


def side_inputs(u: Float[Array, "... 96"]) -> Float[Array, "... 48"]:
    r"""Rectified left + right muscle inputs per segment, dorsal 24 then ventral 24.

    .. math:: c_{D,k} = \max(u_{DL,k}, 0) + \max(u_{DR,k}, 0), \quad
              c_{V,k} = \max(u_{VL,k}, 0) + \max(u_{VR,k}, 0)

    (docs/equations.md §4). ``u`` is the muscle input ``M ΔV`` in the row order of
    :data:`~modworm.anatomy.MUSCLE_NAMES`; leading axes broadcast.
    """
    p = jnp.maximum(u, 0.0)
    dorsal = p[..., DORSAL_LEFT] + p[..., DORSAL_RIGHT]
    ventral = p[..., VENTRAL_LEFT] + p[..., VENTRAL_RIGHT]
    return jnp.concatenate([dorsal, ventral], axis=-1)
