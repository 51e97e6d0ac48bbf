"""Pictures of modworm results: rasters, kymograph, trajectory and animations.

Every function takes the ``xarray.Dataset`` of a run and an output path, writes the
file atomically (a crash never leaves a truncated file under the final name) and
returns the path written. Rendering uses Matplotlib's Agg canvas directly, never
pyplot's global state, so it works headless and has no side effects at import.

* :func:`raster` — ΔV = V − Vth of the neurons against time (paper Fig. 3 style).
* :func:`muscle_raster` — dorsal and ventral muscle forces against time.
* :func:`kymograph` — body curvature φ_{k+1} − φ_k (head → tail) against time.
* :func:`trajectory` — centre-of-mass path with body postures along it.
* :func:`filmstrip` — a few frames of the crawling body side by side.
* :func:`animate` — MP4/GIF video of the crawling body.

Analyses (each also takes the result object of the matching ``modworm.analysis``
function instead of the Dataset):

* :func:`pca` — SVD of ΔV: energy per mode, mode time courses, PC trajectory.
* :func:`motor_wave` — motor neurons ordered head → tail, period and direction.
* :func:`turns` — signed speed with reversals, heading change per impulse.
* :func:`force_balance` — ventral − dorsal muscle force along the body.
* :func:`eigenworms` — eigenworm coefficients (vs reference), projections, modes.

A survey's velocity bars (Fig. 5A) are :func:`modworm.surveys.velocity_bars`, beside the
survey tables they draw.
"""

from modworm.plot._animate import animate, frame_count
from modworm.plot._eigenworms import eigenworms
from modworm.plot._filmstrip import filmstrip
from modworm.plot._force_balance import force_balance
from modworm.plot._kymograph import kymograph
from modworm.plot._motor_wave import motor_wave
from modworm.plot._muscle_raster import muscle_raster
from modworm.plot._pca import pca
from modworm.plot._raster import raster
from modworm.plot._trajectory import trajectory
from modworm.plot._turns import turns

__all__ = [
    "animate",
    "eigenworms",
    "filmstrip",
    "force_balance",
    "frame_count",
    "kymograph",
    "motor_wave",
    "muscle_raster",
    "pca",
    "raster",
    "trajectory",
    "turns",
]
