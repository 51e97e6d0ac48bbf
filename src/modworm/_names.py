"""The names of modworm's packaged datasets: connectomes and neuron-to-muscle maps.

The one list of each, read by the loaders (:func:`modworm.data.load_connectome`,
:func:`modworm.muscle.load_muscle_map`), the run specifications and the command line.
This module imports nothing, so that ``modworm --help`` lists the names without
loading NumPy, JAX or the data.
"""

__all__ = ["CONNECTOMES", "DEFAULT_CONNECTOME", "DEFAULT_MUSCLE_MAP", "MUSCLE_MAPS"]

#: Names accepted by :func:`modworm.data.load_connectome` (besides a path to a ``.npz``
#: file). The ``-adjusted`` ones are the paper's base-model connectomes
#: (``modworm/data/_adjustments.py``).
CONNECTOMES: tuple[str, ...] = (
    "varshney2011-adjusted",
    "cook2019-adjusted",
    "varshney2011",
    "cook2019",
)

#: The connectome of the paper's base model, the default everywhere.
DEFAULT_CONNECTOME = "varshney2011-adjusted"

#: Names accepted by :func:`modworm.muscle.load_muscle_map` (besides a path to a ``.npz``
#: file).
MUSCLE_MAPS: tuple[str, ...] = ("reference", "cook2019", "wormatlas")

#: The map of the paper's base model, the default everywhere.
DEFAULT_MUSCLE_MAP = "reference"
