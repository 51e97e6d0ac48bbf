"""Parameters of the base nervous-system model (docs/equations.md §2, table of parameters).

All values carry their unit in the field name: time s, voltage mV, current pA,
conductance nS, capacitance nF.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

from modworm._errors import ModwormError

__all__ = ["NeuralParameters", "BASE_PARAMETERS"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class NeuralParameters:
    """Scalar parameters of the base model, the same for every neuron (docs/equations.md §2).

    Per-neuron or per-connection variation is done on the assembled
    :class:`~modworm.neural.NervousSystem` (its modules hold arrays).

    Attributes
    ----------
    capacitance_nF:
        Membrane capacitance C (0.0015 nF).
    leak_conductance_nS:
        Leak conductance G_c (0.01 nS).
    leak_reversal_mV:
        Leak potential E_c (-35 mV).
    gap_conductance_nS:
        Conductance of one gap junction g_gap (0.1 nS).
    synapse_conductance_nS:
        Maximal conductance of one chemical synapse g_syn (0.1 nS).
    excitatory_reversal_mV, inhibitory_reversal_mV:
        Synaptic reversal potentials E_exc (0 mV) and E_inh (-48 mV), chosen by the
        presynaptic neuron's type.
    rise_rate_per_s, decay_rate_per_s:
        Synaptic activity rise a_r (1/1.5 s⁻¹) and decay a_d (5/1.5 s⁻¹) rates (Eq. 4).
    sigmoid_slope_per_mV:
        β of the synaptic sigmoid φ (0.125 mV⁻¹, Eq. 5).
    resting_activity_decimals:
        The resting synaptic activity s_eq = a_r / (a_r + 2 a_d) is rounded to this many
        decimals, as in the reference implementation (4 → 0.0909). ``None`` keeps it exact.
    """

    capacitance_nF: float = 0.0015
    leak_conductance_nS: float = 0.01
    leak_reversal_mV: float = -35.0
    gap_conductance_nS: float = 0.1
    synapse_conductance_nS: float = 0.1
    excitatory_reversal_mV: float = 0.0
    inhibitory_reversal_mV: float = -48.0
    rise_rate_per_s: float = 1.0 / 1.5
    decay_rate_per_s: float = 5.0 / 1.5
    sigmoid_slope_per_mV: float = 0.125
    resting_activity_decimals: int | None = 4

    def __post_init__(self) -> None:
        positive = (
            "capacitance_nF",
            "leak_conductance_nS",
            "rise_rate_per_s",
            "decay_rate_per_s",
            "sigmoid_slope_per_mV",
        )
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "resting_activity_decimals":
                if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 0):
                    raise ModwormError(
                        f"NeuralParameters.resting_activity_decimals must be None or an integer "
                        f">= 0; got {v!r}."
                    )
                continue
            if not isinstance(v, numbers.Real) or isinstance(v, bool) or not math.isfinite(v):
                raise ModwormError(f"NeuralParameters.{f.name} must be a finite number; got {v!r}.")
            if f.name in positive and v <= 0:
                raise ModwormError(f"NeuralParameters.{f.name} must be > 0; got {v!r}.")
            if f.name.endswith("_nS") and v < 0:
                raise ModwormError(f"NeuralParameters.{f.name} must be >= 0; got {v!r}.")

    @property
    def resting_activity(self) -> float:
        """s_eq = a_r / (a_r + 2 a_d), rounded as the reference does (docs/equations.md §2)."""
        s = self.rise_rate_per_s / (self.rise_rate_per_s + 2.0 * self.decay_rate_per_s)
        return (
            s
            if self.resting_activity_decimals is None
            else round(s, self.resting_activity_decimals)
        )


#: The base model of Kim et al. (docs/equations.md §2).
BASE_PARAMETERS = NeuralParameters()
