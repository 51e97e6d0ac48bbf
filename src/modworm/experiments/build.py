"""Spec → model values: the nervous system, the worm, the stimulus, the initial state.

Everything here reads a *resolved* :class:`~modworm.experiments.RunSpec` top-down and
returns values (``model.py`` holds the model, ``engine`` the loops). Errors from the
modules are re-raised as :class:`~modworm.experiments.SpecError` naming the spec key.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any, NamedTuple

from modworm._errors import ModwormError, UnknownNameError
from modworm.experiments._validate import SpecError

__all__ = ["Built", "build", "build_nervous_system", "build_stimulus", "build_worm"]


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


def build(spec) -> Built:
    """``(model, stimulus, initial)`` of a spec (resolved first)."""
    from modworm._jax import ensure_x64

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
    parameters, ablations)."""
    from modworm.data import load_connectome
    from modworm.neural import NervousSystem

    m = spec.resolve().model
    with at_key("model.connectome"):
        connectome = load_connectome(m.connectome)
    params = m.neural_parameters()
    with at_key("model.neural"):
        system = NervousSystem.from_connectome(connectome, params)
    if m.ablate.neurons:
        with at_key("model.ablate.neurons"):
            system = system.ablate(m.ablate.neurons)
    for i, c in enumerate(m.ablate.connections):
        with at_key(f"model.ablate.connections[{i}]"):
            system = system.ablate_connection(c.pre, c.post, c.kind)
    if m.channels:
        from modworm.neural.channels import PRESETS, configure_preset

        membranes = {}
        for c in m.channels:
            params = m.channel_parameters_of(c)
            with at_key(f"model.channel_parameters.{c}" if params else "model.channels"):
                membrane = configure_preset(c, params)
            membranes.update({name: membrane for name in PRESETS[c][1]})
        with at_key("model.channels"):
            system = system.with_channels(membranes)
    if m.variations:
        from modworm.variations import get_variation

        with at_key("model.variations"):  # spec changes (connectome) are in the spec
            for name in m.variations:
                system = get_variation(name).system_only()(system)
    if m.synapse == "static":
        from modworm.neural.static_synapse import with_static_synapses

        with at_key("model.synapse"):
            system = with_static_synapses(system)
    return system


def build_stimulus(spec, neurons):
    """The sum of ``[[stimulus]]`` (``None`` without one); every stimulated neuron is
    checked against ``neurons`` here, before any computation."""
    from modworm.stimulus import neuron_columns

    parts = []
    for i, p in enumerate(spec.resolve().stimulus):
        with at_key(f"stimulus[{i}]"):
            part = p.build()
            neuron_columns(part, list(neurons))
        parts.append(part)
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else sum(parts[1:], parts[0])


def build_worm(spec, system=None):
    """The :class:`~modworm.model.WormModel` of a closed-loop or inverse spec."""
    from modworm.body import Body, Fluid, RodMaterial
    from modworm.feedback import ProprioceptiveFeedback
    from modworm.model import WormModel
    from modworm.muscle import load_muscle_map

    spec = spec.resolve()
    m = spec.model
    system = build_nervous_system(spec) if system is None else system
    with at_key("model.muscle_map"):
        mm = load_muscle_map(m.muscle_map).reorder(system.neurons)
    with at_key("model.muscle"):
        muscles = m.muscle_module(mm)
    env = m.environment
    with at_key("model.environment"):
        fluid = Fluid(
            density=env.density,
            viscosity=env.viscosity,
            drag_coefficient_normal_dimless=env.drag_coefficient_normal_dimless,
        )
    with at_key("model.body"):
        material = RodMaterial(
            density=m.body.density,
            youngs_modulus=m.body.youngs_modulus,
            curvature_scaling_dimless=m.body.curvature_scaling_dimless,
            damping_delta=m.body.damping_delta,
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
    from modworm.body import default_integrator
    from modworm.feedback._proprioception import grid_step_advice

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
        from modworm.engine import load_initial_state

        with at_key("initial.neural"):
            out["V0"], out["s0"] = load_initial_state(spec.initial.neural, system.neurons)
    if spec.initial.body:
        from modworm.io import load_npz

        with at_key("initial.body"):
            z = load_npz(spec.initial.body, what="body initial-state file", required=("body0",))
        out["body0"] = z["body0"]
    return out
