"""Exceptions raised by modworm.

User mistakes raise :class:`ModwormError` (a :class:`ValueError`) with a message that
names the problem and the fix. Our own bugs raise :class:`ModwormInternalError`.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "ModwormError",
    "ModwormInternalError",
    "SimulationBlowUpError",
    "SimulationInterrupted",
    "Terminated",
    "UnknownNameError",
    "closest_names",
    "name_hint",
]

#: Where a user finds the valid neuron names (used in "unknown neuron" messages).
NEURON_LISTING = (
    "list the neurons with `modworm neurons` (or modworm.data.catalogue().names in Python)"
)


class ModwormError(ValueError):
    """Bad input from the user: the message says what is wrong and how to fix it."""


class ModwormInternalError(RuntimeError):
    """A bug in modworm itself (please report it)."""


class UnknownNameError(ModwormError, KeyError):
    """An unknown neuron/muscle/preset name; the message lists the closest valid names."""

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return str(self.args[0]) if self.args else ""


class SimulationBlowUpError(ModwormError):
    """The integration produced non-finite or exploding values.

    Attributes
    ----------
    time_s:
        Simulated time (s) of the first grid step with a non-finite value.
    where:
        Which state variable(s) blew up (e.g. ``"V[AVAL]"``).
    partial:
        The result computed up to that time (an ``xarray.Dataset``), or ``None``.
    saved_to:
        Path where the partial result was saved, if any.
    """

    def __init__(self, message: str, *, time_s: float, where: str, partial=None, saved_to=None):
        super().__init__(message)
        self.time_s = time_s
        self.where = where
        self.partial = partial
        self.saved_to = saved_to


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception by the command line's handler so that a run
    stops between two chunks as on Ctrl-C (and the command exits with 143)."""


class SimulationInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (SIGINT) or SIGTERM; what was computed is kept.

    A ``KeyboardInterrupt``, so code that stops on Ctrl-C still stops.

    Attributes
    ----------
    time_s:
        Simulated time (s) of the last kept grid step.
    partial:
        The result up to that time (an ``xarray.Dataset``; ``attrs['status']`` says
        ``"interrupted …"``).
    saved_to:
        Path where the partial result was saved, if any.
    signal_name:
        ``"SIGINT"`` or ``"SIGTERM"``.
    """

    def __init__(self, message: str, *, time_s: float, partial=None, saved_to=None,
                 signal_name: str = "SIGINT"):  # fmt: skip
        super().__init__(message)
        self.time_s = time_s
        self.partial = partial
        self.saved_to = saved_to
        self.signal_name = signal_name

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def closest_names(name: str, valid: Iterable[str], n: int = 5) -> list[str]:
    """The valid names closest to ``name`` (case-insensitive), best first."""
    valid = list(valid)
    upper = {v.upper(): v for v in valid}
    hits = difflib.get_close_matches(name.upper(), list(upper), n=n, cutoff=0.4)
    if not hits:
        hits = [u for u in upper if u.startswith(name.upper()[:2])][:n]
    return [upper[h] for h in hits]


def name_hint(name: str, valid: Iterable[str], *, what: str = "name", listing: str = "") -> str:
    """The hint of an "unknown name" message, never empty.

    ``did you mean 'AVAL', 'AVAR'?`` when some valid names are close to ``name``;
    otherwise ``no neuron name is close to 'FOO'; <listing>.`` (``what`` names the kind
    of name, ``listing`` says where the valid names are listed).
    """
    near = closest_names(name, valid)
    if near:
        return f"did you mean {', '.join(repr(n) for n in near)}?"
    tail = f"; {listing}" if listing else ""
    return f"no {what} is close to {name!r}{tail}."
