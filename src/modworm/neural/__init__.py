"""The nervous system (modules i–iii of the base model, docs/equations.md §2).

* :class:`LeakCurrent` — leak (Eq. 1)
* :class:`GapJunctions` — electrical coupling (Eq. 2)
* :class:`GradedSynapses` — graded chemical synapses with activity ``s`` (Eqs. 3–5)
* :class:`NervousSystem` — their composition, resting potentials ``Vth``, ablation
* :mod:`modworm.neural.channels` — neurons with non-linear channels (AWA, AVL, your own),
  attached with :meth:`NervousSystem.with_channels`
"""

from modworm.neural._abstract import AbstractLinearCurrent, AbstractSynapse, SynapticTerms
from modworm.neural.channels import AVL, AWA, Channel, CoupledChannel, Membrane
from modworm.neural.gap_junction import GapJunctions
from modworm.neural.leak import LeakCurrent
from modworm.neural.parameters import BASE_PARAMETERS, NeuralParameters
from modworm.neural.synapse import GradedSynapses
from modworm.neural.system import ChannelGroup, NervousSystem

__all__ = [
    "AVL",
    "AWA",
    "BASE_PARAMETERS",
    "Channel",
    "ChannelGroup",
    "CoupledChannel",
    "Membrane",
    "AbstractLinearCurrent",
    "AbstractSynapse",
    "GapJunctions",
    "GradedSynapses",
    "LeakCurrent",
    "NervousSystem",
    "NeuralParameters",
    "SynapticTerms",
]
