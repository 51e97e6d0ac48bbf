"""Muscles → neurons: proprioceptive feedback and inverse integration (docs/equations.md §6–7).

* :class:`ProprioceptiveFeedback`: ``V_E(t) = α M⁺ M ΔV(t - t_d)`` from ``t_init`` on
  (Eqs. 25, 27, 33), with whole-step timing and a :class:`DelayBuffer` for the scan.
* :func:`travelling_wave_forces`, :func:`forces_to_muscle_layout` (Eqs. 22–23) and
  :func:`forces_to_voltage` (Eq. 25): the inputs of inverse integration (Fig. 2–3).
"""

from modworm.feedback._delay import DelayBuffer
from modworm.feedback._inverse import (
    WAVE_AMPLITUDE,
    WaveDirection,
    forces_to_muscle_layout,
    forces_to_voltage,
    travelling_wave_forces,
)
from modworm.feedback._proprioception import (
    FeedbackSteps,
    ProprioceptiveFeedback,
    feedback_projection,
)

__all__ = [
    "WAVE_AMPLITUDE",
    "DelayBuffer",
    "FeedbackSteps",
    "ProprioceptiveFeedback",
    "WaveDirection",
    "feedback_projection",
    "forces_to_muscle_layout",
    "forces_to_voltage",
    "travelling_wave_forces",
]
