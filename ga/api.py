"""``ga.optimize``: the paper's GA (GAOT's defaults, Table 1) over the 8 waypoint genes."""

from __future__ import annotations

import dataclasses
import time
from concurrent.futures import Executor
from typing import Any

import numpy as np

from ocp.checks import check_seed
from ocp.parameters import Step
from ocp.parameters import Robot
from ocp.problem import PROBLEM_KEYWORDS, Problem as OcpProblem

from .engine import run
from .fitness import Fitness, dense_constraints
from .genes import GENE_NAMES, GeneBounds
from .problem import Problem
from .result import Result
from .settings import GASettings


def check_bounds_fit_step(bounds: GeneBounds, step: Step) -> None:
    """Raise ``ValueError`` unless the gene box keeps the waypoints inside the step.

    The passing times must satisfy ``0 < t1 < t2 < T`` for every individual (else the
    interpolation conditions coincide and the polynomial systems are singular), and the waypoints
    must lie within ``[-L/2, L/2]``: bounds built for another step fail here, before the run.

    Parameters
    ----------
    bounds : GeneBounds
        The gene box [SI].
    step : Step
        Step length ``L`` [m] and time ``T`` [s].

    Raises
    ------
    ValueError
        Naming the genes, their bounds and what the step allows.
    """
    index = {name: i for i, name in enumerate(GENE_NAMES)}
    low, high = bounds.lower, bounds.upper
    half, duration = step.length / 2, step.duration
    if not (0 < low[index["t1"]] and high[index["t1"]] < low[index["t2"]]
            and high[index["t2"]] < duration):
        raise ValueError(f"bounds of t1 = [{low[index['t1']]:g}, {high[index['t1']]:g}] s and t2 = "
                         f"[{low[index['t2']]:g}, {high[index['t2']]:g}] s are not allowed: need "
                         f"0 < t1 < t2 < T = {duration:g} s for every individual")
    for name in ("x1", "x2"):
        i = index[name]
        if low[i] < -half - 1e-12 or high[i] > half + 1e-12:
            raise ValueError(f"bounds of {name} = [{low[i]:g}, {high[i]:g}] m are out of range: "
                             f"allowed within [{-half:g}, {half:g}] m (the step's ends)")


def check_arguments(problem: Any, settings: Any, seed: Any, executor: Any) -> None:
    """Raise ``ValueError`` naming the parameter, its value and what is allowed."""
    if not isinstance(problem, OcpProblem):
        raise ValueError(f"problem = {problem!r} is not allowed: pass an ocp.Problem (e.g. "
                         f"ocp.Problem.paper())")
    if not isinstance(settings, GASettings):
        raise ValueError(f"settings = {settings!r} is not allowed: pass a ga.GASettings (e.g. "
                         f"ga.GASettings.preset('paper')) or None")
    check_seed("seed", seed)
    if executor is not None and not isinstance(executor, Executor):
        raise ValueError(f"executor = {executor!r} is not allowed: pass a "
                         f"concurrent.futures.Executor or None")
    if settings.bounds is not None:
        check_bounds_fit_step(settings.bounds, problem.step)
    free = GENE_NAMES if problem.height is None else [
        n for n in GENE_NAMES if n not in ("y0", "k1", "k2")]
    if "simple" in settings.schedule.names and len(free) < 2:
        raise ValueError("the simple crossover needs at least 2 free genes")


def optimize(problem: OcpProblem, settings: GASettings | None = None, *, seed: int = 0,
             executor: Executor | None = None) -> Result:
    """Minimize ``J_CE`` or ``J_TC`` over the 8 waypoint genes with GAOT's GA (paper §5, Table 1).

    Parameters
    ----------
    problem : ocp.Problem
        Robot, step, cost, height (a constant-height run: ``y0 = height``, ``k1 = k2 = 1``
        fixed, 5 genes evolve), periodicity (``ẏ(0) = ẏ(T)``: ``y(t)`` is the quartic through the
        same waypoints instead of the cubic, still 8 genes, docs/model.md §4) and friction sign
        (``"exact"``: ``sgn`` instead of ``tanh(v / ε)`` in ``J_CE``; ``J_TC`` always uses
        ``tanh``).
    settings : GASettings, optional
        Population, generations, operators, selection, fitness grid, penalty and gene box;
        default ``GASettings.preset("paper")`` (the paper's Table 1 and gene box).
    seed : int
        Seed of the run's one :class:`numpy.random.Generator`: same seed, same run.
    executor : concurrent.futures.Executor, optional
        Evaluates fitness batches in parallel (threads or processes); the run is identical to
        the serial one for the same seed.

    Returns
    -------
    Result
        Best genes, ``energy`` [N² m² s], ``torque_change`` [N² m²/s], ``history`` (``G``
        rows), ``evaluations``, ``wall_time`` [s], ``success`` (every constraint met on
        ``settings.dense_check`` samples), and the trajectory by ``states_at(t)`` and
        ``sample(n)``.

    Raises
    ------
    ValueError
        Bad input, before anything runs, naming the parameter, its value and the allowed range.
    """
    settings = GASettings.preset("paper") if settings is None else settings
    check_arguments(problem, settings, seed, executor)
    searched = make_problem(problem, settings, executor)
    rng = np.random.default_rng(seed)

    started = time.perf_counter()
    record = run(searched.costs, searched.lower, searched.upper, settings.population,
                 settings.schedule, settings.selection, settings.generations, rng)
    wall_time = time.perf_counter() - started
    return make_result(searched, problem, record.population, record.costs, record.history,
                       record.evaluations, wall_time, seed, settings)


SETTINGS_KEYWORDS = tuple(f.name for f in dataclasses.fields(GASettings))
"""Keywords of :func:`optimize_with` that go to :meth:`GASettings.preset`."""


def optimize_with(step: Step, robot: Robot, *, preset: str = "paper", **keywords: Any) -> Result:
    """:func:`optimize` from one set of keywords: ``cost``, ``height``,
    ``periodic_vertical_velocity``, ``friction_sign`` to :class:`ocp.Problem`; ``population``,
    ``generations``, ``penalty``, ``bounds`` ... to :meth:`GASettings.preset` of ``preset``;
    ``seed`` and ``executor`` to :func:`optimize`. For tables of cases written as keyword dicts.

    Raises
    ------
    ValueError
        As :class:`ocp.Problem`, :class:`GASettings` and :func:`optimize`, in that order.
    """
    problem = OcpProblem(robot, step, **{k: v for k, v in keywords.items()
                                         if k in PROBLEM_KEYWORDS})
    settings = GASettings.preset(preset, **{k: v for k, v in keywords.items()
                                            if k in SETTINGS_KEYWORDS})
    rest = {k: v for k, v in keywords.items() if k not in PROBLEM_KEYWORDS + SETTINGS_KEYWORDS}
    return optimize(problem, settings, **rest)


def make_problem(problem: OcpProblem, settings: GASettings,
                 executor: Executor | None = None) -> Problem:
    """The gene box and the fitness of a run.

    The one place :func:`optimize` and :func:`ga.optimize_cmaes` set up what they search: the same
    genes, box and fitness (penalty included). Arguments as :func:`optimize`'s, checked there.

    Returns
    -------
    Problem
    """
    fitness = Fitness(problem.step, problem.robot, problem.cost_name, settings.quadrature,
                      settings.penalty, problem.friction_sign == "exact",
                      problem.periodic_vertical_velocity, problem.terms)
    return Problem(settings.bounds_for(problem), fitness, executor)


def make_result(problem: Problem, posed: OcpProblem, population: np.ndarray, costs: np.ndarray,
                history: np.ndarray, evaluations: int, wall_time: float, seed: int,
                settings: GASettings, optimizer: str = "ga") -> Result:
    """The :class:`Result` of a search: its best individual re-evaluated, checked densely.

    Parameters
    ----------
    problem : Problem
        What was searched (:func:`make_problem` of ``posed``).
    posed : ocp.Problem
        The problem given to the search, held by the result.
    population : ndarray, shape (P, n_free)
        The last population, evolved genes only [SI]; the best is the lowest of ``costs``.
    costs : ndarray, shape (P,)
        Its fitness costs.
    history : ndarray, shape (G, 4)
        Generation, best, mean, std of the cost.
    evaluations : int
        Fitness evaluations spent.
    wall_time : float
        Wall time of the search [s].
    seed : int
        The run's seed.
    settings : GASettings
        The run's settings (its ``dense_check``; its ``name`` is recorded).
    optimizer : str
        ``"ga"`` (the paper's) or ``"cmaes"``.

    Returns
    -------
    Result
    """
    fitness, bounds = problem.fitness, problem.bounds
    step, robot = fitness.step, fitness.robot
    index = int(np.argmin(costs))
    best = bounds.expand(population[index])
    values = fitness(best[None, :])
    periodic = fitness.periodic_vertical_velocity
    constraint_max = dense_constraints(best, step, robot, settings.dense_check, periodic,
                                       terms=fitness.terms)[0]
    return Result(
        genes=best, gene_names=GENE_NAMES, problem=posed, value=float(costs[index]),
        energy=float(values.energy[0]), torque_change=float(values.torque_change[0]),
        penalty=float(values.penalty[0]), history=history,
        evaluations=int(evaluations), wall_time=wall_time,
        success=bool(np.all(constraint_max <= 0) and values.penalty[0] == 0),
        constraint_max=constraint_max, seed=int(seed), bounds=bounds,
        population=bounds.expand(population), population_costs=costs,
        preset=settings.name, optimizer=optimizer,
        custom_cost=float(values.custom[0]) if fitness.terms.cost is not None else None,
        torque_change_cells=fitness.rule.torque_change_cells,
    )
