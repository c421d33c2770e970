"""CMA-ES on the GA's genes and fitness: an independent black-box check of the paper's GA.

CMA-ES (Hansen's covariance matrix adaptation evolution strategy) through pycma, the method's
author's library, searches the same free genes in the same box with the same fitness, penalty
included (:func:`ga.api.make_problem`), for a given number of evaluations. It is a peer of the
GA, not a replacement: the paper's GA stays the paper's, and CMA-ES says how far it is from what
a well-tuned black-box search reaches at the same budget (``compare.crossvalidate``).

The search runs in the unit box ``u ∈ [0, 1]^n`` of the free genes (``genes = lower + u (upper -
lower)``), so one step size ``sigma`` fits every gene; pycma's ``BoundTransform`` keeps every
sample in the box. pycma draws from numpy's global generator seeded by its ``seed`` option (where
``0`` would mean "from the clock"), so a run is seeded with ``pycma_seed(seed) = seed mod (2³² − 1) + 1`` and numpy's global state
is put back afterwards.
"""

from __future__ import annotations

import time

import numpy as np

from ocp.checks import check_int, check_real
from ocp.problem import Problem as OcpProblem

from .api import check_arguments, make_problem, make_result
from .result import Result
from .settings import GASettings

POPULATION = 16
"""Default samples per iteration (pycma's own default for 8 genes is 10)."""

SIGMA = 0.3
"""Default initial step size in the unit box (a third of each gene's range)."""


def pycma_seed(seed: int) -> int:
    """pycma's ``seed`` option for our ``seed``: in ``[1, 2³² − 1]`` (numpy's range; pycma's
    ``0`` would mean "from the clock"), so every seed ``ga.optimize`` accepts is accepted here."""
    return int(seed) % (2**32 - 1) + 1


def optimize_cmaes(problem: OcpProblem, settings: GASettings | None = None, *, evaluations: int,
                   seed: int = 0, population: int = POPULATION, sigma: float = SIGMA) -> Result:
    """Minimize the GA's fitness with CMA-ES for ``evaluations`` fitness evaluations.

    Parameters
    ----------
    problem : ocp.Problem
        The problem, as :func:`ga.optimize`.
    settings : GASettings, optional
        Its fitness grid, penalty and gene box are searched (its population, operators and
        selection are the GA's, not used here); default ``GASettings.preset("paper")``.
    evaluations : int
        The budget: fitness evaluations (individuals), at least ``population``. The last
        iteration evaluates only what is left, so the run spends exactly this many unless
        pycma stops first (converged).
    seed : int
        Same seed, same run (pycma's ``seed`` is :func:`pycma_seed`).
    population : int
        Samples per iteration (``popsize``), at least 2.
    sigma : float
        Initial step size in the unit box, in ``(0, 1]``; the start is the box's centre.

    Returns
    -------
    Result
        ``optimizer = "cmaes"``; ``history`` has one row per iteration (iteration, best so far,
        mean and std of the iteration's costs), ``population`` the last iteration's samples and
        ``genes`` the best sample of the run.

    Raises
    ------
    ValueError
        Bad input, before anything runs, naming the parameter, its value and the allowed range.
    """
    import cma  # a runtime dependency (pyproject.toml), imported where it is used

    settings = GASettings.preset("paper") if settings is None else settings
    check_arguments(problem, settings, seed, None)
    population = check_int("population", population, 2, 10**6)
    evaluations = check_int("evaluations", evaluations, population, 10**9)
    sigma = check_real("sigma", sigma, 0.0, 1.0, low_open=True)
    search = make_problem(problem, settings)
    lower, upper = search.lower, search.upper
    width = upper - lower

    def genes_of(unit: np.ndarray) -> np.ndarray:
        return np.clip(lower + np.asarray(unit) * width, lower, upper)

    options = {"bounds": [0.0, 1.0], "popsize": population, "seed": pycma_seed(seed),
               "maxfevals": evaluations, "verbose": -9, "verb_log": 0, "verb_disp": 0}
    saved = np.random.get_state()
    started = time.perf_counter()
    try:
        strategy = cma.CMAEvolutionStrategy(np.full(lower.size, 0.5), sigma, options)
        spent = 0
        history: list[tuple[int, float, float, float]] = []
        best_genes: np.ndarray | None = None
        best_cost = np.inf
        last_genes: np.ndarray | None = None
        last_costs: np.ndarray | None = None
        while spent < evaluations and not strategy.stop():
            unit = strategy.ask()
            count = min(len(unit), evaluations - spent)
            genes = genes_of(np.array(unit[:count]))
            costs = np.asarray(search.costs(genes), dtype=float)
            costs = np.where(np.isnan(costs), np.inf, costs)
            spent += count
            if count == len(unit):
                strategy.tell(unit, costs.tolist())
            if best_genes is None or costs.min() < best_cost:
                best_genes, best_cost = genes[int(np.argmin(costs))].copy(), float(costs.min())
            finite = costs[np.isfinite(costs)]
            history.append((len(history) + 1, best_cost,
                            float(np.mean(finite)) if finite.size else np.inf,
                            float(np.std(finite, ddof=1)) if finite.size > 1 else 0.0))
            last_genes, last_costs = genes, costs
    finally:
        np.random.set_state(saved)
    wall_time = time.perf_counter() - started
    # the best of the run first, then the last sample (the Result's best is the lowest cost)
    if best_genes is None or last_genes is None or last_costs is None:
        raise RuntimeError(f"pycma stopped before its first iteration: {strategy.stop()}")
    population_genes = np.vstack([best_genes[None, :], last_genes])
    population_costs = np.concatenate([[best_cost], last_costs])
    return make_result(search, problem, population_genes, population_costs,
                       np.array(history, dtype=float), spent, wall_time, seed, settings,
                       optimizer="cmaes")


__all__ = ["POPULATION", "SIGMA", "optimize_cmaes"]
