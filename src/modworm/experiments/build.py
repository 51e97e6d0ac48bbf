"""Spec → model values: every object a run specification describes is made here.

The nervous system, the worm (muscles, body, fluid, feedback), the stimulus and the
initial state of a :class:`~modworm.experiments.RunSpec`, and the values its checks
need built (a stimulus protocol, the neural parameters, a muscle module). Everything
here reads a spec's fields top-down and returns values (``model.py`` holds the model,
``engine`` the loops); nothing here knows the spec's classes, so the spec can call it
(``RunSpec.build()`` and the value checks of its sections). Errors from the modules are
re-raised as :class:`~modworm.experiments.SpecError` naming the spec key.

:func:`build` resolves the spec once; the ``build_*`` functions take a resolved spec
(they resolve one that is not, at no cost for one that is).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from typing import Any, NamedTuple

import numpy as np

from modworm._errors import ModwormError, UnknownNameError
from modworm._jax import ensure_x64
from modworm.body import Body, Fluid, RodMaterial, default_integrator
from modworm.data import load_connectome
from modworm.engine import STARTUP_S, load_initial_state
from modworm.experiments._validate import SpecError, join, spec_error, unknown_key
from modworm.feedback import ProprioceptiveFeedback
from modworm.feedback._proprioception import grid_step_advice
from modworm.io import load_npz
from modworm.model import MUSCLE_MODULES, WormModel
from modworm.muscle import load_muscle_map
from modworm.neural import BASE_PARAMETERS, NervousSystem
from modworm.neural.channels import PRESETS, configure_preset
from modworm.neural.static_synapse import with_static_synapses
from modworm.stimulus import (
    Constant,
    OffRampPulse,
    Periodic,
    Pulse,
    Sampled,
    SmoothStep,
    Windowed,
    neuron_columns,
    preset,
)
from modworm.variations import get_variation

__all__ = [
    "Built",
    "at_key",
    "build",
    "build_segments",
    "build_nervous_system",
    "build_stimulus",
    "build_worm",
    "muscle_module",
    "neural_parameters",
    "stimulus_part",
]


class Built(NamedTuple):
    """What :func:`build` returns."""

    #: A :class:`~modworm.model.WormModel`, or a :class:`~modworm.neural.NervousSystem`
    #: for kind ``"neural"``.
    model: Any
    #: The summed stimulus (:class:`~modworm.stimulus.AbstractStimulus`) or ``None``.
    stimulus: Any
    #: Initial states: any of ``V0``, ``s0`` (neural) and ``body0`` (52 values).
    initial: dict


@contextlib.contextmanager
def at_key(key: str) -> Iterator[None]:
    """Re-raise a modworm error as a :class:`SpecError` that names ``key``."""
    try:
        yield
    except SpecError:
        raise
    except UnknownNameError as e:
        raise _KeyedUnknown(key, f"spec key `{key}`: {e}") from None
    except ModwormError as e:
        raise SpecError(key, f"spec key `{key}`: {e}") from None


class _KeyedUnknown(SpecError, UnknownNameError):
    """An unknown name in a spec (both a :class:`SpecError` and an ``UnknownNameError``)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


# ============================================================================ a run
def build(spec) -> Built:
    """``(model, stimulus, initial)`` of a spec (resolved here, once)."""
    ensure_x64()  # before any model array is made: float64 from the first build on
    spec = spec.resolve()
    system = build_nervous_system(spec)
    stimulus = build_stimulus(spec, system.neurons)
    initial = _initial(spec, system)
    if spec.kind == "neural":
        return Built(system, stimulus, initial)
    return Built(build_worm(spec, system), stimulus, initial)


def build_nervous_system(spec):
    """The :class:`~modworm.neural.NervousSystem` of ``[model]`` (connectome, neural
    parameters, ablations, channels, variations, synapse module)."""
    m = spec.resolve().model
    with at_key("model.connectome"):
        connectome = load_connectome(m.connectome)
    params = neural_parameters(m)
    with at_key("model.neural"):
        system = NervousSystem.from_connectome(connectome, params)
    if m.ablate.neurons:
        with at_key("model.ablate.neurons"):
            system = system.ablate(m.ablate.neurons)
    for i, c in enumerate(m.ablate.connections):
        with at_key(f"model.ablate.connections[{i}]"):
            system = system.ablate_connection(c.pre, c.post, c.kind)
    if m.channels:
        membranes = {}
        for c in m.channels:
            params = m.channel_parameters_of(c)
            with at_key(f"model.channel_parameters.{c}" if params else "model.channels"):
                membrane = configure_preset(c, params)
            membranes.update({name: membrane for name in PRESETS[c][1]})
        with at_key("model.channels"):
            system = system.with_channels(membranes)
    if m.variations:
        with at_key("model.variations"):  # spec changes (connectome) are in the spec
            for name in m.variations:
                system = get_variation(name).system_only()(system)
    if m.synapse == "static":
        with at_key("model.synapse"):
            system = with_static_synapses(system)
    return system


def build_stimulus(spec, neurons):
    """The sum of ``[[stimulus]]`` (``None`` without one); every stimulated neuron is
    checked against ``neurons`` here, before any computation."""
    parts = []
    for i, p in enumerate(spec.resolve().stimulus):
        with at_key(f"stimulus[{i}]"):
            part = stimulus_part(p)
            neuron_columns(part, list(neurons))
        parts.append(part)
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else sum(parts[1:], parts[0])


def build_worm(spec, system=None):
    """The :class:`~modworm.model.WormModel` of a closed-loop or inverse spec."""
    spec = spec.resolve()
    m = spec.model
    system = build_nervous_system(spec) if system is None else system
    with at_key("model.muscle_map"):
        mm = load_muscle_map(m.muscle_map).reorder(system.neurons)
    with at_key("model.muscle"):
        muscles = muscle_module(m, mm)
    env = m.environment
    with at_key("model.environment"):
        fluid = Fluid(
            density_bu=env.density_bu,
            viscosity_bu=env.viscosity_bu,
            drag_coefficient_normal_dimless=env.drag_coefficient_normal_dimless,
        )
    with at_key("model.body"):
        material = RodMaterial(
            density_bu=m.body.density_bu,
            youngs_modulus_bu=m.body.youngs_modulus_bu,
            curvature_scaling_dimless=m.body.curvature_scaling_dimless,
            damping_delta_bu=m.body.damping_delta_bu,
        )
        body = Body(material=material, fluid=fluid)
    fb = m.feedback
    _check_grid_step(spec, fb.delay_s if fb.enabled else None)
    feedback = None
    if fb.enabled:
        with at_key("model.feedback"):
            feedback = ProprioceptiveFeedback(
                mm, gain=fb.gain, delay_s=fb.delay_s, start_s=fb.start_s
            )
        with at_key("model.feedback.delay_s"):
            feedback.validate(spec.duration_s, spec.dt_s)
    return WormModel(
        nervous_system=system, muscle_map=mm, muscles=muscles, body=body, feedback=feedback
    )


def _check_grid_step(spec, delay_s) -> None:
    """Refuse a grid step longer than the body integrator handles (it would blow up),
    naming the steps that work with the feedback delay and the run's length."""
    top = default_integrator().max_grid_step_s()
    if spec.dt_s > top * (1 + 1e-9):
        with at_key("dt_s"):
            raise ModwormError(
                f"dt_s = {spec.dt_s:g} s is too long a grid step for the body of a "
                f"{spec.kind} run: above {top:g} s its explicit integration is unstable "
                "(gentle-posterior with 0.02 s blows up at t = 0.58 s). "
                f"{grid_step_advice(delay_s, spec.duration_s)}"
            )


def _initial(spec, system) -> dict:
    out: dict[str, Any] = {}
    if spec.initial.neural:
        with at_key("initial.neural"):
            out["V0"], out["s0"] = load_initial_state(spec.initial.neural, system.neurons)
    if spec.initial.body:
        with at_key("initial.body"):
            z = load_npz(spec.initial.body, what="body initial-state file", required=("body0",))
        out["body0"] = z["body0"]
    return out


# ============================================================================ the parts
def _amp(value):
    return value if not isinstance(value, tuple) else list(value)


def _constant(p):
    return Constant(p.neurons, amplitude_pA=_amp(p.amplitude_pA))


def _smooth_step(p):
    return SmoothStep(
        p.neurons,
        _amp(p.before_pA if p.before_pA is not None else 0.0),
        _amp(p.after_pA),
        p.t_switch_s,
        p.rate_s,
    )


def _off_ramp(p):
    return OffRampPulse(p.neurons, _amp(p.amplitude_pA), t_off_s=p.t_off_s, rate_s=p.rate_s)


def _periodic(p):
    r = p.resolved()
    return Periodic(
        p.neurons,
        _amp(r.amplitude_pA),
        _amp(r.relative_depth),
        r.period_s,
        _amp(r.phase_rad),
    )


def _pulse(p):
    return Pulse(
        p.neurons,
        _amp(p.amplitude_pA),
        p.start_s,
        p.duration_s,
        period_s=p.period_s,
        n_pulses=p.n_pulses,
    )


def _sampled(p):
    return Sampled.from_npz(p.file)


def _touch(p):
    return preset(p.preset)


#: How each ``[[stimulus]]`` protocol (its ``protocol`` name) becomes a stimulus object.
STIMULUS_PROTOCOLS = {
    "constant": _constant,
    "smooth-step": _smooth_step,
    "off-ramp": _off_ramp,
    "periodic": _periodic,
    "pulse": _pulse,
    "sampled": _sampled,
    "touch": _touch,
}


def stimulus_part(protocol):
    """The stimulus of one ``[[stimulus]]`` table (a protocol section of the spec)."""
    part = STIMULUS_PROTOCOLS[protocol.PROTOCOL](protocol)
    windows = getattr(protocol, "windows_s", None)
    return part if windows is None else Windowed(part, windows)


def neural_parameters(model, key: str = "model.neural"):
    """:class:`~modworm.neural.NeuralParameters` of ``[model.neural]`` (the base
    parameters with the overrides applied); a bad name or value names its key."""
    allowed = list(vars(BASE_PARAMETERS))
    changes = {}
    for name, value in model.neural:
        if name not in allowed:
            raise unknown_key(join(key, name), name, allowed)
        if name == "resting_activity_decimals" and value == "exact":
            value = None
        elif isinstance(value, str | tuple):
            raise spec_error(
                join(key, name),
                "must be a number" + (' (or "exact")' if "decimals" in name else ""),
                got=value,
            )
        changes[name] = value
    try:
        return dataclasses.replace(BASE_PARAMETERS, **changes)
    except ModwormError as e:
        bad = next((n for n in changes if f".{n} " in str(e)), "")
        raise SpecError(join(key, bad), f"spec key `{join(key, bad)}`: {e}") from None


def muscle_module(model, muscle_map):
    """The muscle module of ``[model]`` for ``muscle_map`` (``None``: a zero map, to check
    the values of ``[model.muscle]``)."""
    cls = MUSCLE_MODULES["calcium" if model.muscles == "calcium" else "static"]
    kw = {k: (list(v) if isinstance(v, tuple) else v) for k, v in model.muscle}
    return cls(np.zeros((96, 1)) if muscle_map is None else muscle_map, **kw)


# ============================================================================ timed events
def build_segments(spec, cache: dict | None = None) -> list:
    """The segments of a closed-loop spec with ``[[events]]``: a
    :class:`~modworm.engine.live.Segment` (start step, model, feedback on) from t = 0
    and from each event's ``time_s`` on. A segment's model is the spec's with the
    neurons ablated so far added to ``model.ablate.neurons`` and its fluid, so that an
    ablation from an event is the same model as the same ablation written in the spec.
    When an event switches the feedback, every model carries the feedback module (its
    delay buffer runs from t = 0) and the segments say whether it is applied.
    ``cache``: a dict kept between calls for specs that differ only in their events
    (a live run's), so that each model is built once.
    """
    from modworm.engine.live import Segment  # the live engine: only runs with events

    spec = spec.resolve()
    switched = any(e.feedback is not None for e in spec.events)
    base = spec.to_dict()
    if switched:
        base["model"]["feedback"]["enabled"] = True
    static = list(spec.model.ablate.neurons)
    models: dict[tuple, Any] = {} if cache is None else cache

    def model_for(ablated: tuple[str, ...], fluid: str, key: str):
        if (ablated, fluid, switched) not in models:
            data = dict(base, model=dict(base["model"]))
            data["model"]["ablate"] = dict(
                data["model"].get("ablate", {}),
                neurons=static + [n for n in ablated if n not in static],
            )
            if fluid != spec.model.environment.fluid:
                data["model"]["environment"] = {"fluid": fluid}
            with at_key(key):
                models[(ablated, fluid, switched)] = build_worm(
                    type(spec).from_dict(data).resolve()
                )
        return models[(ablated, fluid, switched)]

    ablated: tuple[str, ...] = ()
    fluid, feedback = spec.model.environment.fluid, bool(spec.model.feedback.enabled)
    n_startup = int(round(STARTUP_S / spec.dt_s))
    T = int(round(spec.duration_s / spec.dt_s))
    segments = [Segment(0, model_for((), fluid, "model"), feedback)]
    for i, e in enumerate(spec.events):
        key = f"events[{i}]"
        steps = e.time_s / spec.dt_s
        k = int(round(steps))
        if abs(steps - k) > 1e-6 * max(1.0, steps):
            raise spec_error(
                f"{key}.time_s", f"({e.time_s!r} s) is not a whole number of grid steps "
                f"dt_s = {spec.dt_s!r} s", fix=f"use e.g. time_s = {k * spec.dt_s:g}",
            )  # fmt: skip
        if 0 < k < n_startup or k > T - 1:
            raise spec_error(
                f"{key}.time_s", f"({e.time_s!r} s) is inside the start-up phase "
                f"(0 < t < {STARTUP_S:g} s) or after the run's end "
                f"({spec.duration_s:g} s)", fix=f"use 0 or {STARTUP_S:g} <= time_s <= "
                f"{(T - 1) * spec.dt_s:g}",
            )  # fmt: skip
        ablated = tuple(n for n in ablated if n not in e.restore) + tuple(
            n for n in e.ablate if n not in ablated
        )
        fluid = e.fluid or fluid
        feedback = feedback if e.feedback is None else e.feedback
        seg = Segment(k, model_for(ablated, fluid, f"{key}.ablate"), feedback)
        segments = [s for s in segments if s.start_step != k] + [seg]
    return segments
