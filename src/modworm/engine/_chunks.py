"""Run a jitted scan in fixed-size chunks: progress, blow-up detection, partial results."""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from modworm._errors import SimulationBlowUpError, SimulationInterrupted, Terminated
from modworm.engine.result import save_with_fallback

__all__ = [
    "Interrupted",
    "first_nonfinite",
    "interrupt_status",
    "report_blowup",
    "report_failure",
    "report_interrupt",
    "run_in_chunks",
    "run_with_startup",
]

ProgressFn = Callable[[float, float], None]


class Interrupted(str):
    """The failure label of a run stopped by Ctrl-C or SIGTERM between two chunks.

    A ``str`` (the label ``"interrupted"``) so that callers that only format failure
    labels keep working; ``exc`` is the ``KeyboardInterrupt`` (or its subclass
    :class:`~modworm._errors.Terminated`) that stopped the run. The failure row of an
    interrupt is the number of completed grid steps: every chunk finished before the
    signal is kept.
    """

    exc: BaseException

    def __new__(cls, exc: BaseException) -> Interrupted:
        self = super().__new__(cls, "interrupted")
        self.exc = exc
        return self

    @property
    def signal_name(self) -> str:
        """``"SIGTERM"`` or ``"SIGINT"``."""
        return "SIGTERM" if isinstance(self.exc, Terminated) else "SIGINT"

    @property
    def how(self) -> str:
        """``"SIGTERM"`` or ``"Ctrl-C"``, as messages and the ``status`` say it."""
        return "SIGTERM" if self.signal_name == "SIGTERM" else "Ctrl-C"


def _keep(v: np.ndarray, first_step: int, every: int) -> np.ndarray:
    """Rows of a chunk (grid steps ``first_step``, ``first_step + 1``, …) on the saved grid
    (steps that are multiples of ``every``)."""
    if every == 1:
        return v
    return v[(-first_step) % every :: every]


def first_nonfinite(arrays: dict[str, np.ndarray]) -> tuple[int, str] | None:
    """Earliest (row, variable[column]) holding a non-finite or exploding value."""
    best: tuple[int, str] | None = None
    for name, a in arrays.items():
        a = np.asarray(a)
        if a.size == 0:
            continue
        top = np.max(np.abs(a))  # NaN if any NaN: one pass for the usual, healthy case
        if np.isfinite(top) and top <= 1e12:
            continue
        bad = ~np.isfinite(a) | (np.abs(np.nan_to_num(a, nan=0.0)) > 1e12)
        if bad.any():
            rows = np.nonzero(bad.reshape(bad.shape[0], -1).any(axis=1))[0]
            r = int(rows[0])
            col = int(np.nonzero(bad[r].reshape(-1))[0][0]) if a.ndim > 1 else -1
            label = f"{name}[{col}]" if col >= 0 else name
            if best is None or r < best[0]:
                best = (r, label)
    return best


def run_in_chunks(
    chunk_fn: Callable,
    carry,
    n_steps: int,
    chunk_len: int,
    inputs_for: Callable[[int, int], object],
    *,
    dt_s: float,
    progress: ProgressFn | None = None,
    t_offset_steps: int = 0,
    total_steps: int | None = None,
    collect: dict[str, list[np.ndarray]] | None = None,
    save_every: int = 1,
    lagged: frozenset[str] = frozenset(),
):
    """Call ``chunk_fn(carry, inputs) -> (carry, outputs_dict)`` over ``n_steps`` steps.

    ``inputs_for(start, length)`` gives the inputs of grid steps ``start … start+length``
    (the last chunk is padded to ``chunk_len`` so one compiled program serves all chunks).
    Stops at the first chunk whose outputs contain a non-finite value and returns what
    was computed up to the step before it, plus ``(row, variable)`` of the failure.

    ``collect``: a dict of lists to append the chunks' outputs to instead of joining
    them (then ``outputs`` is ``None``; the caller joins once).

    ``save_every``: keep only the rows of grid steps that are multiples of it (row ``j``
    of the chunk starting at ``done`` is grid step ``t_offset_steps + done + j + 1``);
    blow-ups are still looked for in every row. Outputs named in ``lagged`` belong to
    the start of each step (row ``j`` is grid step ``t_offset_steps + done + j``, e.g.
    the muscle forces applied over the step).

    A ``KeyboardInterrupt`` (Ctrl-C, or SIGTERM through the command line's handler)
    stops the loop: the chunks completed before it are kept and the failure is
    ``(completed steps, Interrupted(exc))``.

    Returns
    -------
    carry, outputs (dict of arrays with ``n_steps`` rows or fewer), failure or None
    """
    pieces: dict[str, list[np.ndarray]] = {} if collect is None else collect
    done = 0
    failure = None
    total = total_steps if total_steps is not None else n_steps
    base = {k: len(v) for k, v in pieces.items()}
    n_chunks = 0
    try:
        while done < n_steps:
            length = min(chunk_len, n_steps - done)
            new_carry, out = chunk_fn(carry, inputs_for(done, chunk_len))
            out = {k: np.asarray(v)[:length] for k, v in out.items()}
            first_step = t_offset_steps + done + 1
            bad = first_nonfinite(out)
            if bad is not None:
                row, label = bad
                kept = {
                    k: _keep(v[:row], first_step - (k in lagged), save_every)
                    for k, v in out.items()
                }
                for k, v in kept.items():
                    pieces.setdefault(k, []).append(v)
                n_chunks += 1
                failure = (done + row, label)
                break
            kept = {k: _keep(v, first_step - (k in lagged), save_every) for k, v in out.items()}
            for k, v in kept.items():
                pieces.setdefault(k, []).append(v)
            n_chunks += 1
            carry = new_carry
            done += length
            if progress is not None:
                progress((t_offset_steps + done) * dt_s, total * dt_s)
    except KeyboardInterrupt as e:
        # a signal may arrive between two appends: keep whole chunks only
        for k in list(pieces):
            pieces[k] = pieces[k][: base.get(k, 0) + n_chunks]
        failure = (done, Interrupted(e))
    if collect is not None:
        return carry, None, failure
    outputs = {k: np.concatenate(v, axis=0) for k, v in pieces.items()}
    return carry, outputs, failure


def _save_partial(ds, path):
    """Save a partial result where asked, else next to the working directory."""
    if path is None:
        return None, None
    try:
        return save_with_fallback(ds, path)
    except OSError as e:
        return None, f"{e}; nothing could be saved"


def report_blowup(ds, *, time_s: float, where: str, blowup_path, throw: bool, hint: str):
    """Save the partial result (if asked) and raise or log a blow-up message.

    ``ds`` holds the grid steps computed before the failure.
    """
    saved, why = _save_partial(ds, blowup_path)
    n = ds.sizes["time"]
    msg = (
        f"the simulation became non-finite at t = {time_s:.4f} s in {where}; the {n} grid "
        f"steps before (up to t = {float(ds.time[-1]):.4f} s) were kept"
        + (f" and saved to {str(saved)!r}" if saved else "")
        + (f" ({str(blowup_path)!r} could not be written: {why})" if why else "")
        + f". {hint}"
    )
    if throw:
        raise SimulationBlowUpError(msg, time_s=time_s, where=where, partial=ds, saved_to=saved)
    logging.getLogger("modworm").warning(msg)


def report_interrupt(ds, *, failure, dt_s: float, total_s: float, blowup_path):
    """Save the partial result of an interrupted run (if asked) and raise
    :class:`~modworm._errors.SimulationInterrupted` (a ``KeyboardInterrupt``).

    ``ds`` holds the grid steps completed before the signal; its ``status`` says
    ``"interrupted at t = … s"``.
    """
    label = failure[1]
    time_s = float(ds.time[-1]) if ds.sizes.get("time", 0) else 0.0
    saved, why = _save_partial(ds, blowup_path)
    msg = (
        f"interrupted ({label.how}) at "
        f"t = {failure[0] * dt_s:.4f} s of {total_s:g} s; the {ds.sizes.get('time', 0)} "
        f"saved grid steps up to t = {time_s:.4f} s were kept"
        + (f" and saved (marked partial) to {str(saved)!r}" if saved else "")
        + (f" ({str(blowup_path)!r} could not be written: {why})" if why else "")
    )
    raise SimulationInterrupted(
        msg, time_s=time_s, partial=ds, saved_to=saved, signal_name=label.signal_name
    ) from label.exc


def interrupt_status(failure, dt_s: float) -> str:
    """The ``status`` attribute of an interrupted run."""
    return f"interrupted ({failure[1].how}) at t = {failure[0] * dt_s:.4f} s: partial result"


def report_failure(ds, failure, plan, *, where: str, time_s: float, blowup_path, throw, hint):
    """After a run of ``plan`` that ended with ``failure`` (or None): raise
    :class:`~modworm._errors.SimulationInterrupted` for an interrupt, report a blow-up
    (:func:`report_blowup`); nothing after a complete run."""
    if failure is None:
        return
    if isinstance(failure[1], Interrupted):
        report_interrupt(
            ds, failure=failure, dt_s=plan.dt_s, total_s=plan.duration_s, blowup_path=blowup_path
        )
    report_blowup(ds, time_s=time_s, where=where, blowup_path=blowup_path, throw=throw, hint=hint)


def run_with_startup(
    fine_chunk: Callable,
    main_chunk: Callable,
    fine_init: Callable,
    to_main: Callable,
    *,
    n_steps: int,
    n_startup: int,
    chunk_len: int,
    dt_s: float,
    progress: ProgressFn | None = None,
    first: dict[str, np.ndarray] | None = None,
    save_every: int = 1,
    lagged: frozenset[str] = frozenset(),
):
    """The two phases of a run: a start-up phase with a finer integrator, then chunks.

    ``fine_chunk(carry, start, length)`` and ``main_chunk(carry, start, length)`` advance
    ``length`` grid steps from grid step ``start`` and return ``(carry, outputs)`` (at
    least ``length`` rows; the rest are dropped).
    ``fine_init()`` builds the start-up carry; ``to_main(carry, outputs)`` turns the
    start-up's final carry and outputs (both ``None`` when there is no start-up phase)
    into the carry of the main phase.

    ``first``: rows put before the outputs of the same names (e.g. the initial state),
    so that the outputs are joined only once.

    ``save_every``, ``lagged``: as :func:`run_in_chunks` (``first`` is grid step 0,
    always kept).
    An interrupt (``KeyboardInterrupt``) during the start-up phase returns ``first``
    alone with the failure ``(0, Interrupted(exc))``.

    Returns
    -------
    outputs (dict of arrays, one row per completed grid step on the saved grid, after
    ``first``), failure or None
    """
    pieces: dict[str, list[np.ndarray]] = {k: [np.asarray(v)] for k, v in (first or {}).items()}
    done = 0
    carry, out = None, None
    joined = lambda: {k: np.concatenate(v, axis=0) for k, v in pieces.items()}  # noqa: E731
    if progress is not None:
        progress(0.0, n_steps * dt_s)  # inputs checked: compiling the first chunk now
    if n_startup > 0:
        try:
            carry, out = fine_chunk(fine_init(), 0, n_startup)
            # a chunk may return more rows (padded to the others' length): keep the phase's
            out = {k: np.asarray(v)[:n_startup] for k, v in out.items()}
        except KeyboardInterrupt as e:
            return joined(), (0, Interrupted(e))
        bad = first_nonfinite(out)
        if bad is not None:
            for k, v in out.items():
                pieces.setdefault(k, []).append(_keep(v[: bad[0]], 1 - (k in lagged), save_every))
            return joined(), bad
        done = n_startup
        for k, v in out.items():
            pieces.setdefault(k, []).append(_keep(v, 1 - (k in lagged), save_every))
        try:
            if progress is not None:
                progress(done * dt_s, n_steps * dt_s)
        except KeyboardInterrupt as e:
            return joined(), (done, Interrupted(e))
    failure = None
    if done < n_steps:
        start0 = done
        _, _, fail = run_in_chunks(
            lambda c, start: main_chunk(c, start, chunk_len),
            to_main(carry, out),
            n_steps - done,
            chunk_len,
            lambda st, _length: start0 + st,
            dt_s=dt_s,
            progress=progress,
            t_offset_steps=done,
            total_steps=n_steps,
            collect=pieces,
            save_every=save_every,
            lagged=lagged,
        )
        if fail is not None:
            failure = (done + fail[0], fail[1])
    return joined(), failure
