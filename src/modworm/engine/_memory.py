"""How much memory a run needs, checked before anything is allocated or compiled.

A run holds its inputs on the whole time grid (the stimulus, T × n currents) and its
outputs on the saved grid (every ``save_every``-th step): voltages, synaptic
activities and thresholds (n columns each), and for the closed loop the muscle forces
(48), the body state (52) and the centre-line positions the result derives from it.
The outputs are gathered chunk by chunk and joined once, so they briefly exist twice.
:func:`check_memory` refuses a run whose estimate exceeds the memory available now,
with the estimate and the fixes (docs/engine.md, "Memory").
"""

from __future__ import annotations

import math
import operator
import os

from modworm._errors import ModwormError

__all__ = ["available_memory_bytes", "check_memory", "check_save_every", "run_memory_bytes"]

_F64 = 8  # bytes per float64

#: Share of the available memory a run may plan to use (the rest: Python, JAX, XLA's
#: buffers and compiled programs, the writers' copies).
_USABLE = 0.9


def _saved_columns(n: int, kind: str) -> int:
    """float64 values held per saved grid step at the peak (the chunks' outputs and
    their join; then the result's variables).

    Neural: V, s, Vth gathered and joined (2 × 3 n) plus the stimulus in the result (n).
    Closed loop: V, s, Vth, V_E, muscle forces (48) and body state (52) gathered and
    joined (2 × (4 n + 100)), the stimulus (n), segment points and angles (3 × 24) and
    the smoothed midline (2 × 192).
    """
    if kind == "neural":
        return 7 * n
    return 2 * (4 * n + 100) + n + 72 + 384


def run_memory_bytes(T: int, n: int, *, kind: str, save_every: int = 1) -> tuple[int, int]:
    """``(inputs, outputs)`` bytes of a run of ``T`` grid steps of ``n`` neurons.

    ``kind``: ``"neural"`` or ``"closed-loop"``. Inputs: the stimulus grid (T × n).
    Outputs: :func:`_saved_columns` values per step of the saved grid.
    """
    T_saved = (T - 1) // max(1, int(save_every)) + 1
    return T * n * _F64, T_saved * _saved_columns(n, kind) * _F64


def available_memory_bytes() -> int | None:
    """Memory available to a new allocation now (Linux: ``MemAvailable``), or ``None``."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def _size(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.3g} {unit}"
        b /= 1024
    return f"{b:.3g} PiB"  # pragma: no cover


def check_memory(
    duration_s: float,
    dt_s: float,
    n: int,
    *,
    kind: str,
    save_every: int = 1,
    available: int | None = None,
) -> None:
    """Refuse a run that cannot fit in memory, before its grid is allocated.

    ``available`` (bytes): default :func:`available_memory_bytes`; when that is unknown
    nothing is checked. The message gives the estimate and the fixes: a shorter run,
    saving every k-th step (the smallest k that fits, when one does), or a survey store
    with traces off.
    """
    try:
        T = int(round(float(duration_s) / float(dt_s)))
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        return  # time_grid names the bad value
    if T < 2:
        return
    avail = available_memory_bytes() if available is None else int(available)
    if avail is None:
        return
    avail = int(_USABLE * avail)
    inputs, outputs = run_memory_bytes(T, n, kind=kind, save_every=save_every)
    need = inputs + outputs
    if need <= avail:
        return
    fixes = []
    longest = avail / ((n + _saved_columns(n, kind) / max(1, save_every)) * _F64)
    fixes.append(
        f"a shorter run: at most about {longest * dt_s:.3g} s at dt = {dt_s:g} s "
        "(duration_s, --duration)"
    )
    if inputs < avail:
        per_row = outputs / ((T - 1) // max(1, save_every) + 1)
        k = math.ceil(per_row * T / (avail - inputs))
        if k > save_every:
            fixes.append(
                f"save every k-th grid step with k >= {k} (output.save_every, --save-every {k})"
            )
    fixes.append(
        "or, for many runs, a survey store without traces (modworm survey … with no "
        "--traces, the default), which keeps only each run's summary row"
    )
    raise ModwormError(
        f"this run needs about {_size(need)} of memory ({T:,} grid steps × {n} neurons: "
        f"inputs {_size(inputs)}, outputs {_size(outputs)} saving every "
        f"{'' if save_every == 1 else f'{save_every}-th '}step), more than the "
        f"{_size(avail)} it may use ({100 * _USABLE:.0f} % of the memory available now). Choose "
        + "; ".join(fixes)
        + "."
    )


def check_save_every(save_every) -> int:
    """``save_every`` as a whole number >= 1, or an error naming the value."""
    try:
        k = operator.index(save_every) if not isinstance(save_every, bool) else 0
    except TypeError:
        k = 0
    if k < 1:
        raise ModwormError(
            f"save_every must be a whole number >= 1 (keep every k-th grid step; 1 keeps "
            f"all); got {save_every!r}."
        )
    return k
