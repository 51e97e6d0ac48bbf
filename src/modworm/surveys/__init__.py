"""Surveys and ensembles: many runs of one spec, their result stores and summaries.

A survey or an ensemble varies one run (a :class:`~modworm.experiments.RunSpec`):
ablations, random pairs, grids of spec keys, weight or parameter noise, seeds, a line
search. Each unit of work is a :class:`Variant` (a resolved spec plus what it does not
say, e.g. weight noise) with a stable id. See ``docs/experiments.md``.

* :mod:`~modworm.surveys.variants` — :class:`Variant`, :class:`WeightNoise`,
  :class:`ModelNoise`.
* :mod:`~modworm.surveys.survey`, :mod:`~modworm.surveys.search` — the surveys:
  ablations, noise, grids, SM §IV's line search.
* :mod:`~modworm.surveys.variant_lists`, :mod:`~modworm.surveys.ensemble`,
  :mod:`~modworm.surveys.ensemble_dataset` — :class:`Ensemble`: N variants of one run
  as one vectorised (batched) computation, with per-variant metrics.
* :mod:`~modworm.surveys.measure` — one variant run and measured: a store row.
* :mod:`~modworm.surveys.store`, :mod:`~modworm.surveys.execute`,
  :mod:`~modworm.surveys.backends`, :mod:`~modworm.surveys.results` — the resumable
  result store, :func:`run_survey` on a local, process-pool or Dask backend, and
  :func:`summarize`; :func:`velocity_bars` draws a summary (Fig. 5A).
* :mod:`~modworm.surveys.compare` — the variations compared as Table 1 does.

Examples
--------
>>> from modworm import experiments as ex, surveys as sv           # doctest: +SKIP
>>> base = ex.scenario("gentle-posterior").with_overrides({"duration_s": 8.0})
>>> report = sv.run_survey(sv.ablation_survey(base, targets="AVA"), "gp")
>>> ds = sv.Ensemble(base, sv.noise_variants(base, 20, 0.1)).run()
"""

from modworm.surveys.backends import DaskBackend, LocalBackend, ProcessPoolBackend, make_backend
from modworm.surveys.ensemble import Ensemble, run_ensemble, run_variants, save_ensemble
from modworm.surveys.ensemble_dataset import member
from modworm.surveys.execute import SurveyReport, run_survey
from modworm.surveys.figures import velocity_bars
from modworm.surveys.results import group_summary, summarize, summary_text
from modworm.surveys.search import LineSearch, line_search
from modworm.surveys.store import ResultStore, StoreError
from modworm.surveys.survey import Survey, ablation_survey, grid_survey, noise_survey
from modworm.surveys.variant_lists import (
    NOISE_TARGETS,
    ablation_variants,
    amplitude_variants,
    cross,
    grid_variants,
    noise_variants,
    seed_variants,
)
from modworm.surveys.variants import ModelNoise, Variant, WeightNoise

__all__ = [
    "NOISE_TARGETS",
    "DaskBackend",
    "Ensemble",
    "LineSearch",
    "LocalBackend",
    "ModelNoise",
    "ProcessPoolBackend",
    "ResultStore",
    "StoreError",
    "Survey",
    "SurveyReport",
    "Variant",
    "WeightNoise",
    "ablation_survey",
    "ablation_variants",
    "amplitude_variants",
    "cross",
    "grid_survey",
    "grid_variants",
    "group_summary",
    "line_search",
    "make_backend",
    "member",
    "noise_survey",
    "noise_variants",
    "run_ensemble",
    "run_survey",
    "run_variants",
    "save_ensemble",
    "seed_variants",
    "summarize",
    "summary_text",
    "velocity_bars",
]
