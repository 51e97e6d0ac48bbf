"""Simulation engine: integrators, every simulation loop (single and batched), SciPy
reference solves, results.

Every loop is one plan (``_plan.py``), one carry (``LoopState``) and one compiled step
(``loop_chunk``); the public functions are front ends around them.

| file | what it holds |
|---|---|
| ``simulate.py`` | :func:`simulate_neural`: the nervous system alone |
| ``closed_loop.py`` | :func:`simulate_model`: the closed loop |
| ``batch.py`` | :func:`simulate_batch`: N closed loops at once (``vmap``) |
| ``differentiable.py`` | ``closed_loop_rollout``: the closed loop for ``jax.grad`` |
| ``body_only.py`` | :func:`simulate_body`, :func:`body_forces_from_neural` |
| ``inverse.py`` | :func:`inverse_integration`: a force wave, through the worm or on it |
| ``_plan.py`` | ``RunPlan`` (grid, input rows, start-up, chunks), integrator defaults, |
| | start-up operators, feedback steps, the carry at t = 0, blow-up labels, |
| | ``run_plan``: the single-run driver |
| ``loop.py`` | ``LoopState``, ``Loop``, ``ChunkInputs``; ``loop_chunk(loop, state, inputs)`` |
| ``_chunks.py`` | chunks on the host: progress, blow-ups, interrupts, ``save_every`` |
| ``_batch_parts.py`` | a batch's variants: stacked/shared leaves, ``vmapped``, operators |
| ``_batch_run.py`` | ``BatchRun``: batches and chunks on the host, per-variant failures |
| ``neural_integrator.py`` | :class:`CrankNicolsonStaggered`, :class:`NeuralOperators` |
| ``_grid.py`` | time grid, initial neural states, stimulus on the grid |
| ``_memory.py`` | memory estimate before allocating |
| ``result.py`` | the result Datasets of every run; NetCDF files |
| ``scipy_*.py`` | SciPy reference solves (neural, closed loop), loaded on first use |
"""

from modworm.engine.batch import BatchResult, simulate_batch
from modworm.engine.body_only import body_forces_from_neural, simulate_body
from modworm.engine.closed_loop import LOOP_NEURAL_SUBSTEPS, simulate_model
from modworm.engine.inverse import inverse_integration
from modworm.engine.neural_integrator import CrankNicolsonStaggered, NeuralOperators
from modworm.engine.result import config_of, load_dataset, neural_dataset, save_dataset
from modworm.engine.simulate import STARTUP_S, load_initial_state, simulate_neural

__all__ = [
    "LOOP_NEURAL_SUBSTEPS",
    "STARTUP_S",
    "BatchResult",
    "CrankNicolsonStaggered",
    "NeuralOperators",
    "body_forces_from_neural",
    "config_of",
    "inverse_integration",
    "load_dataset",
    "load_initial_state",
    "neural_dataset",
    "save_dataset",
    "scipy_reference_neural",
    "simulate_batch",
    "simulate_body",
    "simulate_model",
    "simulate_neural",
]


def __getattr__(name: str):
    if name == "scipy_reference_neural":
        # lazy: SciPy's integrators load on first use, not with every run (start-up time)
        from modworm.engine.scipy_reference import scipy_reference_neural

        return scipy_reference_neural
    raise AttributeError(f"module 'modworm.engine' has no attribute {name!r}")
