"""The GAOT generation loop (``ga.m``; docs/model.md §4), on any batch cost function.

One generation, as GAOT does it:

1. remember the best individual (elitism) and record ``generation, best, mean, std`` of the costs;
2. select ``P`` individuals (normalized geometric, with replacement);
3. apply each crossover ``count`` times to two parents picked uniformly (GAOT's
   ``round(rand (P − 1) + 1)``), writing the children back in the parents' places, then each
   mutation ``count`` times to one picked individual;
4. a child equal to a parent keeps that parent's cost; the others are evaluated;
5. the best individual of step 1 replaces the worst of the new population.

Costs are evaluated in batches: children are marked pending and evaluated together when a cost is
first needed (before an operator that reads costs, and at the end of the generation), which is the
same run as GAOT's one-at-a-time evaluation and lets the batch go to an executor. A pending child
that is overwritten before its cost is needed is never evaluated, and identical pending children
are evaluated once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ocp.checks import check_int

from .operators import Context, pick_index
from .schedule import Schedule

HISTORY_COLUMNS = ("generation", "best", "mean", "std")
"""Columns of :attr:`Run.history` (``std`` is the sample standard deviation, as MATLAB's)."""


@dataclass(frozen=True)
class Run:
    """What the generation loop returns.

    Attributes
    ----------
    population : ndarray, shape (P, n)
        The last population (evolved genes only).
    costs : ndarray, shape (P,)
        Its costs.
    history : ndarray, shape (G, 4)
        One row per generation: :data:`HISTORY_COLUMNS`.
    evaluations : int
        Cost evaluations (individuals), the initial population included.
    batches : int
        Calls of the batch cost function.
    """

    population: np.ndarray
    costs: np.ndarray
    history: np.ndarray
    evaluations: int
    batches: int

    @property
    def best(self) -> int:
        """Index of the lowest cost in :attr:`population`."""
        return int(np.argmin(self.costs))


class _Population:
    """Genes and costs of the current population; ``nan`` marks a pending cost."""

    def __init__(self, genes: np.ndarray, evaluate: Callable[[np.ndarray], np.ndarray]) -> None:
        self.genes = genes
        self.costs = np.full(genes.shape[0], np.nan)
        self._evaluate = evaluate
        self.evaluations = 0
        self.batches = 0

    def flush(self) -> None:
        """Evaluate the pending individuals in one batch, identical ones once; NaN becomes +inf."""
        pending = np.flatnonzero(np.isnan(self.costs))
        if pending.size == 0:
            return
        unique, inverse = np.unique(self.genes[pending], axis=0, return_inverse=True)
        costs = np.asarray(self._evaluate(unique), dtype=float).reshape(-1)
        if costs.shape != (unique.shape[0],):
            raise ValueError(f"the cost function returned shape {costs.shape} for "
                             f"{unique.shape[0]} individuals")
        self.costs[pending] = np.where(np.isnan(costs), np.inf, costs)[inverse.reshape(-1)]
        self.evaluations += unique.shape[0]
        self.batches += 1


def _keep_cost(child: np.ndarray, genes: np.ndarray, costs: np.ndarray,
               parents: tuple[int, ...]) -> float:
    """The cost of the first parent the child equals, else ``nan`` (to evaluate)."""
    for parent in parents:
        if (child == genes[parent]).all():                    # np.array_equal, same shapes
            return costs[parent]
    return np.nan


def run(evaluate: Callable[[np.ndarray], np.ndarray], lower: np.ndarray, upper: np.ndarray,
        size: int, schedule: Schedule,
        selection: Callable[[np.random.Generator, np.ndarray], np.ndarray], generations: int,
        rng: np.random.Generator) -> Run:
    """Run GAOT's loop.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(genes) -> costs``: genes ``(k, n)`` to costs ``(k,)``, lower is better.
    lower, upper : ndarray, shape (n,)
        Box bounds of the evolved genes.
    size : int
        Population size ``P``.
    schedule : Schedule
        Operators and counts per generation.
    selection : callable
        ``(rng, costs) -> indices (P,)``, e.g. :class:`ga.NormalizedGeometric`.
    generations : int
        ``G_max >= 1``: the run stops at generation ``G_max`` (the initial population is
        generation 1), so it makes ``G_max − 1`` new populations and records ``G_max`` history
        rows; the non-uniform mutations see it as their ``G_max`` (GAOT's ``maxGenTerm``).
    rng : numpy.random.Generator
        The only source of random numbers.

    Returns
    -------
    Run
    """
    generations = check_int("generations", generations, 1)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    initial = lower + rng.random((size, lower.size)) * (upper - lower)   # GAOT initializega
    population = _Population(initial, evaluate)
    population.flush()
    history = []
    generation = 1
    while True:
        costs = population.costs
        best = int(np.argmin(costs))
        elite_genes, elite_cost = population.genes[best].copy(), costs[best]
        history.append((generation, elite_cost, np.mean(costs),
                        np.std(costs, ddof=1) if costs.size > 1 else 0.0))
        if generation >= generations:
            break
        chosen = selection(rng, costs)
        population.genes = population.genes[chosen].copy()
        population.costs = population.costs[chosen].copy()
        for application in schedule.applications:
            operator = application.operator
            for _ in range(application.count):
                picks = tuple(pick_index(rng, size) for _ in range(operator.arity))
                if operator.reads_costs and np.any(np.isnan(population.costs[list(picks)])):
                    population.flush()
                context = Context(lower, upper, population.costs[list(picks)], generation,
                                  generations)
                children = np.asarray(operator(rng, population.genes[list(picks)], context),
                                      dtype=float)
                kept = [_keep_cost(child, population.genes, population.costs, picks)
                        for child in children]
                for place, child, cost in zip(picks, children, kept):
                    population.genes[place] = child
                    population.costs[place] = cost
        population.flush()
        generation += 1
        worst = int(np.argmax(population.costs))
        population.genes[worst] = elite_genes
        population.costs[worst] = elite_cost
    return Run(population=population.genes, costs=population.costs,
               history=np.array(history, dtype=float), evaluations=population.evaluations,
               batches=population.batches)
