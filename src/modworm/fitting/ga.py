"""A genetic algorithm over connection scale factors (SM §XIII), resumable from its store.

The operators, written here (no library): each generation

1. **elitism** — the ``elite`` best members pass unchanged (their fitness is known, so
   they are not simulated again);
2. **selection** — each parent is the best of ``tournament`` members drawn uniformly
   (with replacement) from the current population (tournament selection);
3. **crossover** — with probability ``crossover`` a pair of parents makes two children
   by uniform crossover (each gene from either parent with probability ½, the second
   child the complement); otherwise the children are copies of the parents;
4. **mutation** — with probability ``mutation`` a child is mutated: each gene, with
   probability ``gene_rate``, gets Gaussian noise of standard deviation ``sigma``, and is
   clipped to the range (``[0.5, 1.5]``).

The paper's settings (SM §XIII) are the defaults: population 17, 100 generations,
crossover 0.95, mutation 0.7; loss lower is better (the fitness is the loss, e.g. the
Eq. 34 eigenworm error). Generation 0 is the base model (α = 1) and ``population − 1``
members uniform in the range.

Randomness: generation ``g`` draws from ``numpy.random.default_rng([seed, g])`` only, so a
run restarted from its store (:class:`~modworm.fitting.store.FitStore`: each finished
generation's population, losses and book-keeping written atomically) continues with
exactly the members and losses it would have had without the interruption.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from modworm._errors import ModwormError
from modworm.fitting.store import FitStore

__all__ = ["GAConfig", "GAResult", "next_generation", "run_ga"]


@dataclasses.dataclass(frozen=True)
class GAConfig:
    """Settings of :func:`run_ga` (defaults: the paper's, SM §XIII)."""

    population: int = 17
    generations: int = 100
    crossover: float = 0.95
    mutation: float = 0.7
    gene_rate: float = 0.1
    sigma: float = 0.1
    tournament: int = 3
    elite: int = 1
    seed: int = 0
    low: float = 0.5
    high: float = 1.5
    include_base: bool = True

    def __post_init__(self):
        if self.population < 2:
            raise ModwormError(f"GA population must be >= 2; got {self.population}.")
        if self.generations < 0:
            raise ModwormError(f"GA generations must be >= 0; got {self.generations}.")
        for name in ("crossover", "mutation", "gene_rate"):
            p = getattr(self, name)
            if not 0 <= p <= 1:
                raise ModwormError(f"GA {name} must be a probability in [0, 1]; got {p}.")
        if not 0 <= self.elite < self.population:
            raise ModwormError(f"GA elite must be in [0, population); got {self.elite}.")
        if self.tournament < 1 or self.sigma < 0 or not self.low < self.high:
            raise ModwormError("GA: tournament >= 1, sigma >= 0 and low < high are required.")

    def describe(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class GAResult:
    """What :func:`run_ga` returns: the best α, its loss, and one row per generation."""

    best_alpha: np.ndarray
    best_loss: float
    #: per generation: generation, best loss so far, evaluations, worm_seconds, wall_s
    history: list[dict]
    population: np.ndarray
    losses: np.ndarray


def initial_population(cfg: GAConfig, n: int) -> np.ndarray:
    rng = np.random.default_rng([cfg.seed, 0])
    pop = rng.uniform(cfg.low, cfg.high, size=(cfg.population, n))
    if cfg.include_base:
        pop[0] = 1.0
    return pop


def _tournament(rng, losses, k):
    idx = rng.integers(0, losses.size, size=k)
    return idx[np.argmin(losses[idx])]


def next_generation(
    cfg: GAConfig, population: np.ndarray, losses: np.ndarray, generation: int
) -> tuple[np.ndarray, np.ndarray]:
    """Children of ``population`` for generation ``generation`` (>= 1).

    Returns ``(new_population, known)``: the elite first (``known[i]`` True: their loss
    is carried over), then the children (to be evaluated).
    """
    rng = np.random.default_rng([cfg.seed, generation])
    P, n = population.shape
    order = np.argsort(losses, kind="stable")
    elite = population[order[: cfg.elite]]
    children = []
    need = P - cfg.elite
    while len(children) < need:
        a = population[_tournament(rng, losses, cfg.tournament)]
        b = population[_tournament(rng, losses, cfg.tournament)]
        if rng.random() < cfg.crossover:
            mask = rng.random(n) < 0.5
            c1, c2 = np.where(mask, a, b), np.where(mask, b, a)
        else:
            c1, c2 = a.copy(), b.copy()
        for c in (c1, c2):
            if rng.random() < cfg.mutation:
                hit = rng.random(n) < cfg.gene_rate
                c = np.where(hit, c + rng.normal(0.0, cfg.sigma, n), c)
            children.append(np.clip(c, cfg.low, cfg.high))
    new = np.concatenate([elite, np.asarray(children[:need])], axis=0)
    known = np.zeros(P, dtype=bool)
    known[: cfg.elite] = True
    return new, known


def run_ga(
    evaluate: Callable[[np.ndarray], np.ndarray],
    n_genes: int,
    cfg: GAConfig = GAConfig(),
    *,
    store: str | None = None,
    meta: dict | None = None,
    budget_evaluations: int | None = None,
    worm_seconds_per_evaluation: float = 0.0,
    progress: Callable[[dict], None] | None = None,
) -> GAResult:
    """Minimise ``evaluate(population (P, n_genes)) -> losses (P,)`` by the GA.

    ``store``: a folder; each finished generation is written there
    (``generation_XXXXX.npz``: ``population``, ``losses``, ``evaluations``,
    ``worm_seconds``, ``wall_s``) and a restart continues after the last one (``meta``
    must match the stored ``meta.json``). ``budget_evaluations``: stop before a
    generation that would exceed this many simulated members in total (the elite is not
    re-simulated). ``worm_seconds_per_evaluation``: for the book-keeping.
    """
    fs = None if store is None else FitStore(store, "generation")
    fresh = fs is None or fs.last() is None
    if fresh and budget_evaluations is not None and budget_evaluations < cfg.population:
        # refused before the store is opened: a refused run leaves no folder or meta.json
        raise ModwormError(
            f"run_ga: the budget ({budget_evaluations} evaluations) does not cover the first "
            f"generation, which simulates all {cfg.population} members (population); give "
            f"budget_evaluations >= {cfg.population} or a smaller population."
        )
    if fs is not None:
        # the generation count is left out: a longer run continues a shorter one
        settings = {k: v for k, v in cfg.describe().items() if k != "generations"}
        fs.open({"optimizer": "ga", "config": settings, "n_genes": n_genes,
                 **(meta or {})})  # fmt: skip
    history: list[dict] = []
    t0 = time.perf_counter()
    wall_before = 0.0
    start = 0
    pop = losses = None
    evals = 0
    if fs is not None and fs.last() is not None:
        for rec in fs.history():
            history.append(_row(rec))
        last = fs.read(fs.last())
        pop, losses = last["population"], last["losses"]
        evals = int(last["evaluations"])
        wall_before = float(last["wall_s"])
        start = int(last["generation"]) + 1

    def save(g, pop, losses):
        nonlocal history
        best = float(np.min(losses))
        rec = {
            "generation": g,
            "population": pop,
            "losses": losses,
            "best_loss": min([best] + [h["best_loss"] for h in history]),
            "evaluations": evals,
            "worm_seconds": evals * worm_seconds_per_evaluation,
            "wall_s": wall_before + time.perf_counter() - t0,
        }
        if fs is not None:
            fs.write(g, **rec)
        history.append(_row(rec))
        if progress is not None:
            progress(history[-1])

    for g in range(start, cfg.generations + 1):
        if g == 0:
            cand, known = initial_population(cfg, n_genes), np.zeros(cfg.population, bool)
            prev = np.zeros(cfg.population)
        else:
            cand, known = next_generation(cfg, pop, losses, g)
            prev = np.sort(losses, kind="stable")
        n_new = int((~known).sum())
        if budget_evaluations is not None and evals + n_new > budget_evaluations:
            break
        new_losses = np.empty(cfg.population)
        new_losses[known] = prev[: int(known.sum())]
        new_losses[~known] = np.asarray(evaluate(cand[~known]), dtype=float).reshape(n_new)
        evals += n_new
        pop, losses = cand, new_losses
        save(g, pop, losses)
    if pop is None:  # cfg.generations < 0 cannot be configured; kept as a guard
        raise ModwormError("run_ga: no generation was run; raise budget_evaluations.")
    i = int(np.argmin(losses))
    return GAResult(pop[i].copy(), float(losses[i]), history, pop, losses)


def _row(rec) -> dict:
    return {
        "generation": int(rec["generation"]),
        "best_loss": float(rec["best_loss"]),
        "evaluations": int(rec["evaluations"]),
        "worm_seconds": float(rec["worm_seconds"]),
        "wall_s": float(rec["wall_s"]),
    }
