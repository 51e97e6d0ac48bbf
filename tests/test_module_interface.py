"""Every module class honours its documented interface (Module ⊂ System ⊂ Model).

One test over all of them: each concrete subclass of a module base (membrane currents,
synapses, channels, muscles, body integrators, stimuli) implements every abstract
method, cites its equation (paper ``Eq.``/``SM §`` or a section of the project's docs) in
its own or its file's docstring, lives in a small file, and — for synapses — exposes
the engine's optional hooks with the documented defaults or signatures
(``modworm.neural._abstract.AbstractSynapse``), so that a new module type needs no
reading of the engine to know what it may provide.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

import pytest

import modworm
from modworm.body._integrators import AbstractBodyIntegrator
from modworm.muscle._abstract import AbstractMuscles
from modworm.neural._abstract import AbstractLinearCurrent, AbstractSynapse
from modworm.neural.channels._base import AbstractChannel
from modworm.stimulus._base import AbstractStimulus

BASES = (
    AbstractLinearCurrent,
    AbstractSynapse,
    AbstractChannel,
    AbstractMuscles,
    AbstractBodyIntegrator,
    AbstractStimulus,
)
#: "one small file per module": the largest module file allowed
MAX_FILE_LINES = 600
CITATION = re.compile(r"\bEqs?\.\s*\d|\bSM\s*§|§\s*[\dIVX]|docs/\w+\.md")


def _import_all() -> None:
    for pkg in ("neural", "muscle", "body", "stimulus", "feedback"):
        root = importlib.import_module(f"modworm.{pkg}")
        for info in pkgutil.walk_packages(root.__path__, prefix=f"modworm.{pkg}."):
            importlib.import_module(info.name)


def _subclasses(base):
    seen, todo = [], list(base.__subclasses__())
    while todo:
        c = todo.pop()
        if c not in seen and c.__module__.startswith("modworm."):
            seen.append(c)
            todo.extend(c.__subclasses__())
    return seen


_import_all()

def _is_module(c) -> bool:
    """A concrete module class: not a base by name, and not an intermediate base (one
    that still has abstract methods and is completed by its subclasses)."""
    if c.__name__.startswith(("Abstract", "_")):
        return False
    return not (getattr(c, "__abstractmethods__", None) and c.__subclasses__())


MODULES = sorted(
    {c for b in BASES for c in _subclasses(b) if _is_module(c)},
    key=lambda c: (c.__module__, c.__name__),
)


def test_every_base_has_modules():
    for base in BASES:
        assert any(issubclass(c, base) for c in MODULES), base


@pytest.mark.parametrize("cls", MODULES, ids=[c.__name__ for c in MODULES])
def test_module_class_honours_its_interface(cls):
    abstract = getattr(cls, "__abstractmethods__", frozenset())
    assert not abstract, f"{cls.__name__} leaves {sorted(abstract)} unimplemented"
    file = Path(inspect.getfile(cls))
    doc = (cls.__doc__ or "") + (sys.modules[cls.__module__].__doc__ or "")
    assert CITATION.search(doc), f"{cls.__name__} ({file.name}) cites no equation or section"
    lines = len(file.read_text().splitlines())
    assert lines <= MAX_FILE_LINES, f"{file} has {lines} lines"
    assert file.is_relative_to(Path(modworm.__file__).parent)


SYNAPSES = [c for c in MODULES if issubclass(c, AbstractSynapse)]


@pytest.mark.parametrize("cls", SYNAPSES, ids=[c.__name__ for c in SYNAPSES])
def test_synapse_hooks_have_the_documented_forms(cls):
    step = cls.max_step_s
    assert step is None or (isinstance(step, float) and step > 0), step
    sub = cls.voltage_substep
    if sub is not None:
        want = inspect.signature(_reference_substep).parameters
        got = inspect.signature(sub).parameters
        assert list(got)[: len(want)] == list(want), (cls.__name__, list(got))
    sig = inspect.signature(cls.prepare_sparse)
    assert list(sig.parameters)[:3] == ["self", "bucket", "max_density"]


def _reference_substep(self, ops, V, V_prev, I0, I1, Vth0, Vth1, V_E, KVE, tol, channels=None):
    """The documented signature of ``AbstractSynapse.voltage_substep``."""


def test_default_hooks_mean_nothing_special():
    class Plain(AbstractSynapse):
        def current_pA(self, V_mV, s):
            return V_mV

        def prepare(self):
            return None

        def activity_derivative(self, s, dV_mV):
            return s

        def advance_activity(self, s, dV_mV, dt_s):
            return s

        def resting_activity(self):
            return None

        def resting_terms(self):
            return None, None

    p = Plain()
    assert p.max_step_s is None and p.voltage_substep is None and p.prepare_sparse() is None
