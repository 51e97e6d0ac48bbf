"""LGC-55, the tyramine-gated chloride channel (paper §3.8.1 variation (3), Fig. 7, Table 1;
docs/equations.md §8.3).

Synapses from the tyraminergic neurons (RIM) onto neurons that express LGC-55 become
inhibitory: their reversal potential is E_inh = -48 mV, per connection (``E[post,
pre]``); every other connection keeps its presynaptic-type reversal potential.

The expressing set
------------------
Pirri et al. 2009 (Neuron 62:526, "A tyramine-gated chloride channel coordinates
distinct motor programs of a C. elegans escape response") report that lgc-55 is
expressed in the neurons and muscle cells that receive direct synaptic input from the
tyraminergic RIM motor neurons, whose main synaptic outputs are the AVB forward command
interneurons, the RMD and SMD head motor neurons and the neck muscles (their Fig. 1
inset and abstract; WormAtlas' RIM page, citing Pirri et al. 2009 and Pirri & Alkema
2011, names the same: LGC-55 on AVB, RMD, SMD and the neck muscles). The cect tables
list ALM and ALN as lgc-55 expressing. The default set is the union, as classes:
AVB, RMD, SMD (Pirri et al. 2009) and ALM, ALN (cect); muscles are not neurons of the
model (the neck muscles' LGC-55 has no counterpart here). Only RIM → AVB/RMD/SMD
connections exist in the connectomes (ALM and ALN receive no RIM synapse), so the last
two change nothing. Ringstad, Abe & Horvitz 2009 (Science 325:96) identified LGC-55 as
a high-affinity tyramine receptor; we did not find a cell list in their text that we
could check. Override the set with ``lgc55(neurons=[...])``.
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from modworm._errors import ModwormError
from modworm.variations._names import expand
from modworm.variations.registry import Variation, register

__all__ = [
    "LGC55_EXPRESSING",
    "LGC55_SOURCE",
    "TYRAMINERGIC",
    "lgc55",
    "lgc55_polarity",
]

#: Neuron classes that express LGC-55 (see the module docstring for the sources).
LGC55_EXPRESSING = ("AVB", "RMD", "SMD", "ALM", "ALN")
#: Where the set comes from.
LGC55_SOURCE = (
    "AVB, RMD, SMD: Pirri et al. 2009, Neuron 62:526 (Fig. 1 inset, abstract: the "
    "neurons postsynaptic to RIM express lgc-55; WormAtlas RIM page); ALM, ALN: cect "
    "expression tables"
)
#: The tyraminergic neurons (Alkema et al. 2005, Neuron 46:247: RIM).
TYRAMINERGIC = ("RIML", "RIMR")


def lgc55_polarity(
    system,
    neurons: Sequence[str] | None = None,
    *,
    tyraminergic: Sequence[str] = TYRAMINERGIC,
    reversal_mV: float | None = None,
):
    """``system`` with the synapses tyraminergic → expressing set to ``reversal_mV``.

    ``neurons``: the LGC-55-expressing neurons or classes (default
    :data:`LGC55_EXPRESSING`); ``reversal_mV``: default the system's E_inh (its
    parameters, -48 mV in the base model). Only the reversal-potential entries
    ``E[post, pre]`` with ``pre`` tyraminergic and ``post`` expressing change; the
    weights do not.
    """
    syn = system.synapse
    if not hasattr(syn, "reversal_mV"):
        raise ModwormError(
            f"LGC-55: the synapse module {type(syn).__name__} has no per-connection "
            "`reversal_mV` (n×n, post × pre)."
        )
    if reversal_mV is None:
        params = system.config.get("parameters", {})
        reversal_mV = float(params.get("inhibitory_reversal_mV", -48.0))
    post = expand(LGC55_EXPRESSING if neurons is None else neurons, system.neurons)
    pre = expand(tyraminergic, system.neurons)
    ip, jp = system.indices(post), system.indices(pre)
    E = np.array(syn.reversal_mV, dtype=float)
    E[np.ix_(ip, jp)] = float(reversal_mV)
    W = np.asarray(syn.weights_nS)
    changed = [[system.neurons[j], system.neurons[i]] for i in ip for j in jp if W[i, j] != 0.0]
    cfg = dict(system.config)
    cfg["custom_polarity"] = True
    cfg["lgc55"] = {
        "tyraminergic": pre,
        "expressing": post,
        "reversal_mV": float(reversal_mV),
        "connections": changed,
    }
    return system.replace(
        synapse=eqx.tree_at(lambda s: s.reversal_mV, syn, jnp.asarray(E)), config=cfg
    )


def lgc55(
    neurons: Sequence[str] | None = None,
    *,
    tyraminergic: Sequence[str] = TYRAMINERGIC,
    reversal_mV: float | None = None,
) -> Variation:
    """The LGC-55 variation, optionally with another expressing set (a :class:`Variation`:
    call it on a model). ``lgc55()`` is the registered one."""
    default = neurons is None and tuple(tyraminergic) == TYRAMINERGIC and reversal_mV is None
    exp = LGC55_EXPRESSING if neurons is None else tuple(neurons)
    return Variation(
        name="lgc55" if default else f"lgc55[{','.join(exp)}]",
        title="LGC-55 (Tyramine)",
        source="paper §3.8.1 variation (3), Fig. 7, Table 1, SM Fig. S13D; expressing set: "
        + (LGC55_SOURCE if neurons is None else "user-given"),
        description=f"synapses {'/'.join(tyraminergic)} → {', '.join(exp)} inhibitory "
        "(E = E_inh, -48 mV): a per-connection polarity change",
        system=lambda s: lgc55_polarity(
            s, neurons, tyraminergic=tyraminergic, reversal_mV=reversal_mV
        ),
    )


register(lgc55())
