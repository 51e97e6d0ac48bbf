"""Measurements of runs: locomotion, posture and neural activity (MODEL.md §9).

Every function takes NumPy arrays or a closed-loop result ``xarray.Dataset`` (dims
``time``, ``segment``, ``neuron``, …; variables ``x``, ``y``, ``phi``, ``V``,
``Vth``). Time series come back as NumPy arrays for array input and as
``xarray.DataArray`` (with ``units``) for a Dataset. Lengths are in body units
(segment length 1, body length 20.4 units) unless a ``unit`` says otherwise:
``"body_lengths"`` or ``"um"`` (``body_length_um`` = 1000 µm per body length).
Nothing is modified in place.
"""

from modworm.analysis._curvature import curvature_kymograph, joint_angles
from modworm.analysis._eigenworms import (
    N_BODY_ANGLES,
    body_angles,
    eigenworm_basis_pca,
    eigenworm_coefficients,
    eigenworm_error,
    eigenworm_projections,
    load_eigenworm_basis,
)
from modworm.analysis._heading import heading, turning_angle
from modworm.analysis._inputs import DEFAULT_SEGMENT_LENGTHS, LengthUnit
from modworm.analysis._neural_pca import NeuralPCA, neural_pca
from modworm.analysis._path import center_of_mass, distance_travelled, net_displacement, path_length
from modworm.analysis._undulation import (
    Undulation,
    undulation,
    undulation_frequency,
    undulation_wavelength,
)
from modworm.analysis._velocity import (
    head_direction,
    locomotion_direction,
    mean_signed_speed,
    signed_velocity,
)

__all__ = [
    "DEFAULT_SEGMENT_LENGTHS",
    "N_BODY_ANGLES",
    "LengthUnit",
    "NeuralPCA",
    "Undulation",
    "body_angles",
    "center_of_mass",
    "curvature_kymograph",
    "distance_travelled",
    "eigenworm_basis_pca",
    "eigenworm_coefficients",
    "eigenworm_error",
    "eigenworm_projections",
    "head_direction",
    "heading",
    "joint_angles",
    "load_eigenworm_basis",
    "locomotion_direction",
    "mean_signed_speed",
    "net_displacement",
    "neural_pca",
    "path_length",
    "signed_velocity",
    "turning_angle",
    "undulation",
    "undulation_frequency",
    "undulation_wavelength",
]
