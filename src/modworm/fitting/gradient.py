"""Gradient descent on connection scale factors: an optax optimiser on the autodiff
gradient of the closed loop, projected on the range, resumable from its store.

Each step: ``(loss, g) = value_and_grad(α)`` (reverse mode through nervous system,
muscles, body and feedback, :mod:`modworm.engine.differentiable`), an optax update
(default Adam), then α clipped to ``[low, high]`` (projected gradient). Each finished
step is written to the store (``step_XXXXX.npz``: α before the step, its loss and
gradient norm, the optimiser state's leaves, book-keeping), and a restart continues from
the last one with the same result (the method has no randomness).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from modworm._errors import ModwormError
from modworm.fitting.store import FitStore

__all__ = ["OPTIMIZERS", "GradientConfig", "GradientResult", "run_gradient"]

#: optax optimisers by name.
OPTIMIZERS = ("adam", "sgd")


@dataclasses.dataclass(frozen=True)
class GradientConfig:
    """Settings of :func:`run_gradient`."""

    steps: int = 50
    learning_rate: float = 0.02
    optimizer: str = "adam"
    low: float = 0.5
    high: float = 1.5

    def __post_init__(self):
        if self.optimizer not in OPTIMIZERS:
            raise ModwormError(
                f"optimizer must be one of {', '.join(OPTIMIZERS)}; got {self.optimizer!r}."
            )
        if self.steps < 0 or not self.learning_rate > 0 or not self.low < self.high:
            raise ModwormError("gradient fit: steps >= 0, learning_rate > 0, low < high.")

    def describe(self) -> dict:
        return dataclasses.asdict(self)

    def make(self):
        import optax

        return {"adam": optax.adam, "sgd": optax.sgd}[self.optimizer](self.learning_rate)


@dataclasses.dataclass
class GradientResult:
    best_alpha: np.ndarray
    best_loss: float
    #: per step: step, loss, best_loss, grad_norm, evaluations, worm_seconds, wall_s
    history: list[dict]
    alpha: np.ndarray


def run_gradient(
    value_and_grad: Callable[[np.ndarray], tuple[float, np.ndarray]],
    alpha0: np.ndarray,
    cfg: GradientConfig = GradientConfig(),
    *,
    store: str | None = None,
    meta: dict | None = None,
    budget_evaluations: int | None = None,
    worm_seconds_per_evaluation: float = 0.0,
    progress: Callable[[dict], None] | None = None,
) -> GradientResult:
    """Minimise a loss with its gradient ``value_and_grad(α) -> (loss, ∂loss/∂α)``.

    ``cfg.steps`` gradient evaluations (or ``budget_evaluations``, if fewer); the last
    evaluation's α is the result's ``alpha``, the best one seen ``best_alpha``.
    """
    import jax
    import jax.numpy as jnp

    opt = cfg.make()
    alpha = np.clip(np.asarray(alpha0, dtype=float), cfg.low, cfg.high)
    state = opt.init(jnp.asarray(alpha))
    leaves0, treedef = jax.tree_util.tree_flatten(state)
    fs = None if store is None else FitStore(store, "step")
    fresh = fs is None or fs.last() is None
    if fresh and budget_evaluations is not None and budget_evaluations < 1 <= cfg.steps:
        # refused before the store is opened: a refused run leaves no folder or meta.json
        raise ModwormError(
            f"gradient fit: the budget ({budget_evaluations} evaluations) does not cover one "
            "step, which simulates one run; give budget_evaluations >= 1."
        )
    if fs is not None:
        # the step count is left out: a longer run continues a shorter one
        settings = {k: v for k, v in cfg.describe().items() if k != "steps"}
        fs.open({"optimizer": "gradient", "config": settings, "n_genes": alpha.size,
                 "alpha0_sha": _digest(alpha), **(meta or {})})  # fmt: skip
    history: list[dict] = []
    best_alpha, best = alpha.copy(), np.inf
    start, evals, wall_before = 0, 0, 0.0
    if fs is not None and fs.last() is not None:
        for rec in fs.history():
            history.append(_row(rec))
            if float(rec["loss"]) < best:
                best, best_alpha = float(rec["loss"]), rec["alpha"].copy()
        last = fs.read(fs.last())
        alpha = last["alpha_next"]
        leaves = [last[f"opt_{i}"] for i in range(len(leaves0))]
        state = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x) for x in leaves])
        start, evals, wall_before = (
            int(last["step"]) + 1,
            int(last["evaluations"]),
            float(last["wall_s"]),
        )
    t0 = time.perf_counter()
    n_steps = cfg.steps if budget_evaluations is None else min(cfg.steps, budget_evaluations)
    for k in range(start, n_steps):
        loss, g = value_and_grad(alpha)
        evals += 1
        if not np.isfinite(loss) or not np.all(np.isfinite(g)):
            raise ModwormError(
                f"gradient fit: step {k} gave a non-finite loss or gradient (loss {loss}); "
                "lower the learning rate or shorten the run."
            )
        if loss < best:
            best, best_alpha = float(loss), alpha.copy()
        updates, state = opt.update(jnp.asarray(g), state, jnp.asarray(alpha))
        nxt = np.clip(alpha + np.asarray(updates), cfg.low, cfg.high)
        rec = {
            "step": k,
            "alpha": alpha,
            "alpha_next": nxt,
            "loss": loss,
            "best_loss": best,
            "grad_norm": float(np.linalg.norm(g)),
            "evaluations": evals,
            "worm_seconds": evals * worm_seconds_per_evaluation,
            "wall_s": wall_before + time.perf_counter() - t0,
        }
        rec.update(
            {f"opt_{i}": np.asarray(x) for i, x in enumerate(jax.tree_util.tree_leaves(state))}
        )
        if fs is not None:
            fs.write(k, **rec)
        history.append(_row(rec))
        if progress is not None:
            progress(history[-1])
        alpha = nxt
    return GradientResult(best_alpha, best, history, alpha)


def _digest(a: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()[:16]


def _row(rec) -> dict:
    return {
        "step": int(rec["step"]),
        "loss": float(rec["loss"]),
        "best_loss": float(rec["best_loss"]),
        "grad_norm": float(rec["grad_norm"]),
        "evaluations": int(rec["evaluations"]),
        "worm_seconds": float(rec["worm_seconds"]),
        "wall_s": float(rec["wall_s"]),
    }
