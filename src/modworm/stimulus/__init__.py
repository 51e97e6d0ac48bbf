"""External stimulation: currents into named neurons (docs/equations.md §3).

Every protocol is an immutable equinox module with the stimulated ``neurons`` and
parameters in pA and s; ``current_pA(t_s)`` gives the current of those neurons
(JAX, usable under ``jit``), :func:`stimulus_on_grid` places it in a model's neuron
order, and protocols add with ``+``.
"""

from modworm.stimulus._base import AbstractStimulus
from modworm.stimulus._combined import Combined
from modworm.stimulus._constant import Constant
from modworm.stimulus._grid import neuron_columns, stimulus_on_grid
from modworm.stimulus._off_ramp import OffRampPulse
from modworm.stimulus._periodic import Periodic
from modworm.stimulus._presets import PRESETS, PresetName, preset
from modworm.stimulus._pulse import Impulse, Pulse
from modworm.stimulus._sampled import Sampled
from modworm.stimulus._smooth_step import SmoothStep
from modworm.stimulus._windowed import Windowed

__all__ = [
    "PRESETS",
    "AbstractStimulus",
    "Combined",
    "Constant",
    "Impulse",
    "OffRampPulse",
    "Periodic",
    "PresetName",
    "Pulse",
    "Sampled",
    "SmoothStep",
    "Windowed",
    "neuron_columns",
    "preset",
    "stimulus_on_grid",
]
