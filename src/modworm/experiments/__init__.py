"""Experiments: run specifications, the paper's scenarios, and running them.

The run path reads top-down: a :class:`RunSpec` (TOML file, scenario, flags or Python)
→ :func:`build` (the model values of :mod:`modworm.model`, :mod:`modworm.neural`,
:mod:`modworm.stimulus`) → the engine's loops → a result Dataset that stores its
fully resolved spec, so that :func:`rerun` regenerates it. See ``docs/experiments.md``.

* :mod:`~modworm.experiments.spec` — :class:`RunSpec` and its sections (the stimulus
  protocols in ``_spec_stimulus.py``, ``[model]`` in ``_spec_model.py``), validation,
  TOML reading and writing, :meth:`RunSpec.resolve`: the spec is data.
* :mod:`~modworm.experiments.overrides` — dotted-key changes (``--set KEY=VALUE``).
* :mod:`~modworm.experiments.build` — spec → nervous system, worm, stimulus, state:
  every object a spec describes is made there.
* :mod:`~modworm.experiments.runner` — :func:`run`, :func:`rerun`, :func:`load_spec`
  (its outputs: ``_outputs.py``).
* :mod:`~modworm.experiments.scenarios` — the paper's protocols by name.

Many runs of one spec — surveys, ensembles, their stores and backends — are
:mod:`modworm.surveys`.

Examples
--------
>>> from modworm import experiments as ex                     # doctest: +SKIP
>>> spec = ex.scenario("avoidance").with_overrides({"model.feedback.delay_s": 0.5})
>>> ds = ex.run(spec.with_overrides({"output.file": "avoid.nc"}))
>>> ex.rerun("avoid.nc", out="again.nc")
"""

from modworm.experiments._validate import SpecError
from modworm.experiments.build import Built, build
from modworm.experiments.overrides import parse_assignment
from modworm.experiments.runner import load_spec, rerun, run, spec_of, summary
from modworm.experiments.scenarios import (
    SCENARIOS,
    Scenario,
    scenario,
    scenario_table,
    scenarios,
)
from modworm.experiments.spec import (
    DEFAULT_DT_S,
    DEFAULT_DURATION_S,
    KINDS,
    PROTOCOLS,
    AblationSpec,
    BodySpec,
    ConnectionSpec,
    ConstantSpec,
    EnsembleSpec,
    EnvironmentSpec,
    FeedbackSpec,
    InitialSpec,
    InverseSpec,
    MetaSpec,
    ModelSpec,
    OffRampSpec,
    OutputSpec,
    PeriodicSpec,
    PulseSpec,
    RunSpec,
    SampledSpec,
    SmoothStepSpec,
    SweepSpec,
    TouchSpec,
)

__all__ = [
    "DEFAULT_DT_S",
    "DEFAULT_DURATION_S",
    "KINDS",
    "PROTOCOLS",
    "SCENARIOS",
    "AblationSpec",
    "BodySpec",
    "Built",
    "ConnectionSpec",
    "ConstantSpec",
    "EnsembleSpec",
    "EnvironmentSpec",
    "FeedbackSpec",
    "InitialSpec",
    "InverseSpec",
    "MetaSpec",
    "ModelSpec",
    "OffRampSpec",
    "OutputSpec",
    "PeriodicSpec",
    "PulseSpec",
    "RunSpec",
    "SampledSpec",
    "Scenario",
    "SmoothStepSpec",
    "SpecError",
    "SweepSpec",
    "TouchSpec",
    "build",
    "load_spec",
    "parse_assignment",
    "rerun",
    "run",
    "scenario",
    "scenario_table",
    "scenarios",
    "spec_of",
    "summary",
]
