"""Simulation engine: integrators, the simulate loops, SciPy reference solves, results."""

from modworm.engine.neural_integrator import CrankNicolsonStaggered, NeuralOperators
from modworm.engine.result import config_of, load_dataset, neural_dataset, save_dataset
from modworm.engine.scipy_reference import scipy_reference_neural
from modworm.engine.simulate import STARTUP_S, load_initial_state, simulate_neural

__all__ = [
    "STARTUP_S",
    "CrankNicolsonStaggered",
    "NeuralOperators",
    "config_of",
    "load_dataset",
    "load_initial_state",
    "neural_dataset",
    "save_dataset",
    "scipy_reference_neural",
    "simulate_neural",
]
