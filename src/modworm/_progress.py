"""A small progress reporter for long runs (stderr, one updating line)."""

from __future__ import annotations

import sys
import time
import weakref
from typing import TextIO

__all__ = ["TextProgress", "end_line"]

#: Reporters whose line is open (written with ``\r``, not yet ended by a newline).
_OPEN: weakref.WeakSet[TextProgress] = weakref.WeakSet()

#: Units of simulated time: their first update comes after the compilation.
_TIME_UNITS = ("s", "worm-s")


def end_line() -> None:
    """End every open progress line with a newline, so that what is printed next (an
    error, "interrupted", "saved to …") starts on its own line; nothing when none is
    open. The command line calls it before its error messages."""
    for p in list(_OPEN):
        p.end_line()


class TextProgress:
    """Callable ``progress(done, total)`` that prints ``label  43%  6.0/14.0 s  eta 3 s``.

    Writes to ``stream`` (stderr by default); silent when ``enabled`` is False.

    A first call with ``done == 0`` (the engine makes it once the run's inputs are
    checked, just before compiling) shows ``label  compiling…`` until the next update
    (for units of simulated time: the first chunk of a run includes compiling its
    program, which takes longer than the chunk itself); so a run refused before
    compiling prints no progress line. The first update therefore shows no ETA
    (``eta …``); later ones estimate it from the speed measured since the first
    update, so the compile time does not inflate it.

    Parameters
    ----------
    label:
        What is being done (``"neural"``, ``"frames"``).
    unit:
        Unit of ``done`` and ``total``: ``"s"`` of simulated time (default, shown with
        one decimal, ``6.0/14.0 s``) or a count such as ``"frames"`` (shown as whole
        numbers, ``351/351 frames``).
    decimals:
        Decimals of ``done``/``total``; by default 1 for ``"s"`` and 0 otherwise.
    compiling:
        Show ``label  compiling…`` on the call with ``done == 0`` (:meth:`start`);
        default True for the units of simulated time (``"s"``, ``"worm-s"``), False for
        counts.
    """

    def __init__(
        self,
        label: str,
        *,
        stream: TextIO | None = None,
        enabled: bool = True,
        unit: str = "s",
        decimals: int | None = None,
        compiling: bool | None = None,
    ):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.unit = unit
        self.decimals = (1 if unit == "s" else 0) if decimals is None else int(decimals)
        self._t0 = time.perf_counter()
        self._last = 0.0
        self._first: tuple[float, float] | None = None  # (time, done) of the first update
        self._width = 0
        self._compiling = compiling if compiling is not None else unit in _TIME_UNITS

    def start(self) -> None:
        """Show ``label  compiling…`` until the first update (and restart the clock)."""
        self._t0 = time.perf_counter()
        self._write(f"{self.label}  compiling…")

    def __call__(self, done: float, total: float) -> None:
        if not self.enabled or total <= 0:
            return
        if done == 0 and self._first is None and self._compiling:
            self.start()  # the run's inputs are checked; its program is compiling now
            return
        now = time.perf_counter()
        first = self._first is None or done < self._first[1]  # none yet, or a new round
        if not first and done < total and now - self._last < 0.2:
            return
        self._last = now
        frac = min(1.0, done / total)
        elapsed = now - self._t0
        if first:
            self._first = (now, done)
        if done >= total:
            eta = "done"
        else:
            t1, d1 = self._first
            rate = (done - d1) / (now - t1) if now > t1 and done > d1 else 0.0
            eta = f"eta {(total - done) / rate:.0f} s" if rate > 0 else "eta …"
        d = self.decimals
        self._write(
            f"{self.label}  {100 * frac:3.0f}%  {done:.{d}f}/{total:.{d}f} {self.unit}"
            f"  elapsed {elapsed:.1f} s  {eta}",
            end=done >= total,
        )

    def end_line(self) -> None:
        """End the current progress line with a newline (nothing if it is not open), so
        that the next message starts on its own line."""
        if self in _OPEN:
            _OPEN.discard(self)
            self.stream.write("\n")
            self.stream.flush()

    def _write(self, text: str, *, end: bool = False) -> None:
        if not self.enabled:
            return
        pad = " " * max(0, self._width - len(text))  # blank what a longer line left
        self._width = len(text)
        self.stream.write(f"\r{text}{pad}" + ("\n" if end else ""))
        self.stream.flush()
        if end:
            _OPEN.discard(self)
            self._width = 0
        else:
            _OPEN.add(self)
