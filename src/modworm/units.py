"""The one unit system of modworm.

Nervous system: time s, voltage mV, current pA, conductance nS, capacitance nF
(so nS·mV = pA and pA/nF = mV/s). Body: dimensionless body units (segment length 1;
one body length = 20.4 units), time s. Physical lengths for analysis use
``BODY_LENGTH_UM`` (1 mm by default). Field names carry their unit as a suffix
(``_mV``, ``_s``, ``_nS``, ``_pA``, ``_nF``); nothing converts units silently.
"""

from __future__ import annotations

TIME = "s"
VOLTAGE = "mV"
CURRENT = "pA"
CONDUCTANCE = "nS"
CAPACITANCE = "nF"
BODY_UNITS = "body units (segment length 1)"

#: Length of the model body in body units (20 segments of 1 plus 4 of 0.1).
BODY_LENGTH_UNITS = 20.4
#: Default physical body length used to report speeds in µm/s.
BODY_LENGTH_UM = 1000.0
