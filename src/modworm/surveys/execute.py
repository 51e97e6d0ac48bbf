"""Run a survey into its store, resuming what an earlier run of it left.

:func:`run_survey` opens the store (refusing another survey's), asks the survey which
variants exist given the rows already there (a line search adds rounds as earlier
rounds finish), hands the missing ones to a backend and writes each finished run as it
comes back. Killing it at any moment loses at most the runs in progress; running it
again does only what is missing.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Callable
from pathlib import Path

from modworm._errors import ModwormError
from modworm.surveys.backends import AbstractBackend, LocalBackend
from modworm.surveys.store import TRACE_FORMATS, ResultStore
from modworm.surveys.survey import Survey

__all__ = ["SurveyReport", "run_survey"]

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class SurveyReport:
    """What :func:`run_survey` did."""

    store: Path
    #: Variants of the survey (all rounds).
    total: int
    #: Rows already in the store when it started.
    already: int
    #: Runs done now.
    ran: int
    #: Of all rows, those whose status is not ``ok``.
    failed: int


def run_survey(
    survey: Survey,
    store: str | os.PathLike,
    *,
    backend: AbstractBackend | None = None,
    traces: bool | str = False,
    jax_cache: str | os.PathLike | None = None,
    progress: Callable[[float, float], None] | None = None,
    command: str = "",
    max_runs: int | None = None,
) -> SurveyReport:
    """Run (or resume) ``survey`` into the store folder ``store``.

    Parameters
    ----------
    survey:
        From :func:`~modworm.surveys.survey.ablation_survey`, ``grid_survey``, …
    store:
        The store folder (created if needed). One that holds another survey is refused
        (:class:`~modworm.surveys.store.StoreError`).
    backend:
        Where the runs execute (default :class:`LocalBackend`); closed at the end.
    traces:
        Also keep each run's full result: ``True`` or ``"netcdf"`` (``traces/<id>.nc``),
        ``"zarr"`` (``traces/<id>.zarr``, needs the zarr package).
    jax_cache:
        Folder of JAX's persistent compilation cache for the runs (``None``: none).
    progress:
        ``progress(done, total)`` over the runs to do now (e.g. ``TextProgress``).
    command:
        The command line, recorded in the manifest and named when refusing another.
    max_runs:
        Stop after this many runs (for tests and trial runs; the rest stays to resume).
    """
    traces_format = "netcdf" if traces is True else (traces or "netcdf")
    if traces_format not in TRACE_FORMATS:
        raise ModwormError(
            f"run_survey: traces must be True, False, 'netcdf' or 'zarr'; got {traces!r}."
        )
    keep = bool(traces)
    backend = backend or LocalBackend()
    st = ResultStore.open(store, survey, command=command)
    cache = str(jax_cache) if jax_cache is not None else None
    ran = 0
    try:
        rows = st.rows()
        already = len(rows)
        variants = survey.plan(rows)
        st.record_variants(variants)
        while True:
            todo = [v for v in variants if v.id not in rows]
            if max_runs is not None:
                todo = todo[: max(0, max_runs - ran)]
            if not todo:
                break
            done_now = 0
            total_now = len(todo)
            for v, outcome in backend.run(todo, traces=keep, jax_cache=cache):
                st.write(outcome.row, outcome.dataset, traces_format=traces_format)
                rows[v.id] = outcome.row
                ran += 1
                done_now += 1
                if outcome.row["status"] != "ok":
                    log.warning("%s: %s", v.label, outcome.row["error"])
                if progress is not None:
                    progress(done_now, total_now)
            more = survey.plan(rows)  # a line search's next round
            if len(more) == len(variants):
                break
            variants = more
            st.record_variants(variants)
        failed = sum(1 for r in rows.values() if r.get("status") != "ok")
        return SurveyReport(st.path, len(variants), already, ran, failed)
    finally:
        backend.close()
        st.close()
