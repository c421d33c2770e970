"""``ga.optimize``: the paper's GA (GAOT's defaults, Table 1) over the 8 waypoint genes."""

from __future__ import annotations

import time
from concurrent.futures import Executor
from typing import Any

import numpy as np

from ocp.checks import check_flag, check_int, check_seed
from ocp.parameters import (GENERATIONS_RANGE, POPULATION_RANGE, Robot, Step, check_problem,
                            load_preset, problem_settings)

from .engine import run
from .fitness import Fitness, dense_constraints
from .genes import GENE_NAMES, GeneBounds
from .problem import Problem
from .quadrature import QuadratureRule
from .result import Result
from .schedule import Schedule
from .selection import NormalizedGeometric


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


def problem_options(preset: str) -> tuple[bool, bool]:
    """The GA's defaults from the ``[problem]`` section of a preset.

    Parameters
    ----------
    preset : str
        Preset file stem in ``data/``.

    Returns
    -------
    periodic_vertical_velocity : bool
        ``[problem] periodic_vertical_velocity`` (``False`` when absent, as in the paper's).
    exact_sign : bool
        ``[problem] friction_sign == "exact"`` (``"smooth"`` when absent).

    Raises
    ------
    ValueError
        No preset of that name in ``data/`` (naming the presets there are), ``friction_sign``
        other than ``"smooth"`` or ``"exact"``, or a periodic flag that is not a boolean, naming
        the preset.
    """
    settings = problem_settings(preset)
    return settings["periodic_vertical_velocity"], settings["friction_sign"] == "exact"


def check_arguments(step: Any, robot: Any, cost: Any, height: Any, population: Any, generations: Any,
           seed: Any, executor: Any, exact_sign: Any, periodic_vertical_velocity: Any,
           schedule: Any, selection: Any, bounds: Any, quadrature: Any) -> None:
    """Raise ``ValueError`` naming the parameter, its value and what is allowed.

    The penalty is checked by :class:`ga.Fitness`, also before the run.
    """
    check_problem(step, robot, cost, height)
    check_int("population", population, *POPULATION_RANGE)
    check_int("generations", generations, *GENERATIONS_RANGE)
    check_seed("seed", seed)
    if executor is not None and not isinstance(executor, Executor):
        raise ValueError(f"executor = {executor!r} is not allowed: pass a "
                         f"concurrent.futures.Executor or None")
    check_flag("exact_sign", exact_sign)
    check_flag("periodic_vertical_velocity", periodic_vertical_velocity)
    if schedule is not None and not isinstance(schedule, Schedule):
        raise ValueError(f"schedule = {schedule!r} is not allowed: pass a ga.Schedule or None")
    if selection is not None and not callable(selection):
        raise ValueError(f"selection = {selection!r} is not allowed: pass a callable "
                         f"(rng, costs) -> indices, e.g. ga.NormalizedGeometric(q), or None")
    if bounds is not None and not isinstance(bounds, GeneBounds):
        raise ValueError(f"bounds = {bounds!r} is not allowed: pass a ga.GeneBounds or None")
    if bounds is not None:
        check_bounds_fit_step(bounds, step)
    if quadrature is not None and not isinstance(quadrature, QuadratureRule):
        raise ValueError(f"quadrature = {quadrature!r} is not allowed: pass a "
                         f"ga.QuadratureRule or None")
    free = GENE_NAMES if height is None else [n for n in GENE_NAMES if n not in ("y0", "k1", "k2")]
    if "simple" in (schedule.names if schedule is not None else ("simple",)) and len(free) < 2:
        raise ValueError("the simple crossover needs at least 2 free genes")


def optimize(
    step: Step,
    robot: Robot,
    cost: str = "energy",
    height: float | None = None,
    population: int | None = None,
    generations: int | None = None,
    seed: int = 0,
    executor: Executor | None = None,
    *,
    exact_sign: bool | None = None,
    periodic_vertical_velocity: bool | None = None,
    schedule: Schedule | None = None,
    selection: Any = None,
    bounds: GeneBounds | None = None,
    quadrature: QuadratureRule | None = None,
    penalty: float | None = None,
    preset: str = "paper",
) -> Result:
    """Minimize ``J_CE`` or ``J_TC`` over the 8 waypoint genes with GAOT's GA (paper §5, Table 1).

    Parameters
    ----------
    step : Step
        Step length ``L`` [m] and time ``T`` [s].
    robot : Robot
        Robot; ``robot.friction`` and ``robot.friction_smoothing`` (``ε`` [m/s]) set the model.
    cost : {"energy", "torque_change"}
        Minimize ``J_CE`` or ``J_TC`` (both are reported).
    height : float or None
        Constant-height run: ``y0 = height`` [m], ``k1 = k2 = 1`` fixed, 5 genes evolve.
    population : int, optional
        Population size ``P``; default ``[ga] population`` of the preset (80).
    generations : int, optional
        ``G_max``, populations including the initial one; default ``[ga] generations`` (50).
    seed : int
        Seed of the run's one :class:`numpy.random.Generator`: same seed, same run.
    executor : concurrent.futures.Executor, optional
        Evaluates fitness batches in parallel (threads or processes); the run is identical to
        the serial one for the same seed.
    exact_sign : bool, optional
        ``sgn`` instead of ``tanh(v / ε)`` in ``J_CE`` (``J_TC`` always uses ``tanh``); default
        ``[problem] friction_sign == "exact"`` of the preset (``False`` for the paper's).
    periodic_vertical_velocity : bool, optional
        ``ẏ(0) = ẏ(T)``: ``y(t)`` is the quartic through the same waypoints with a periodic
        vertical velocity instead of the cubic (still 8 genes, docs/model.md §4); default
        ``[problem] periodic_vertical_velocity`` of the preset (``False`` for the paper's,
        ``True`` for ``"consistent"``).
    schedule : Schedule, optional
        Operators and counts; default :meth:`Schedule.gaot` (Table 1). Use
        ``Schedule.gaot().replace("uniform", count=8)`` to re-weight or swap an operator.
    selection : callable, optional
        ``(rng, costs) -> indices``; default :class:`NormalizedGeometric` with ``[ga]
        selection_q`` (0.08).
    bounds : GeneBounds, optional
        Gene box; default ``[genes]`` of the preset scaled to ``step`` (and ``height``).
    quadrature : QuadratureRule, optional
        Fitness grid; default from ``[ga]``.
    penalty : float, optional
        ``c`` of the constraint penalty; default ``[ga] penalty``.
    preset : str
        Preset file in ``data/`` for every default above.

    Returns
    -------
    Result
        Best genes, ``energy`` [N² m² s], ``torque_change`` [N² m²/s], ``history`` (``G``
        rows), ``evaluations``, ``wall_time`` [s], ``success`` (every constraint met on ``[ga]
        dense_check`` samples), ``preset``, ``exact_sign``, ``periodic_vertical_velocity``, and
        the trajectory by ``states_at(t)`` and ``sample(n)``.

    Raises
    ------
    ValueError
        Bad input, before anything runs, naming the parameter, its value and the allowed range.
    """
    config = load_preset(preset)["ga"]
    population = int(config["population"]) if population is None else population
    generations = int(config["generations"]) if generations is None else generations
    exact_sign, periodic_vertical_velocity = preset_options(preset, exact_sign,
                                                             periodic_vertical_velocity)
    check_arguments(step, robot, cost, height, population, generations, seed, executor, exact_sign,
           periodic_vertical_velocity, schedule, selection, bounds, quadrature)
    problem = make_problem(step, robot, cost, height, bool(exact_sign),
                           bool(periodic_vertical_velocity), bounds, quadrature, penalty, preset,
                           executor)
    schedule = Schedule.gaot(preset) if schedule is None else schedule
    selection = NormalizedGeometric(float(config["selection_q"])) if selection is None \
        else selection
    rng = np.random.default_rng(seed)

    started = time.perf_counter()
    record = run(problem.costs, problem.lower, problem.upper, population, schedule, selection,
                 generations, rng)
    wall_time = time.perf_counter() - started
    return make_result(problem, record.population, record.costs, record.history,
                       record.evaluations, wall_time, height, seed, preset)


def preset_options(preset: str, exact_sign: Any, periodic_vertical_velocity: Any,
                    ) -> tuple[Any, Any]:
    """``exact_sign`` and ``periodic_vertical_velocity``, the preset's where ``None``."""
    preset_periodic, preset_exact = problem_options(preset)
    return (preset_exact if exact_sign is None else exact_sign,
            preset_periodic if periodic_vertical_velocity is None else periodic_vertical_velocity)


def make_problem(step: Step, robot: Robot, cost: str, height: float | None, exact_sign: bool,
                 periodic_vertical_velocity: bool, bounds: GeneBounds | None,
                 quadrature: QuadratureRule | None, penalty: float | None, preset: str,
                 executor: Executor | None = None) -> Problem:
    """The gene box and the fitness of a run, the preset's where an argument is ``None``.

    The one place :func:`optimize` and :func:`ga.optimize_cmaes` set up what they search: the same
    genes, box and fitness (penalty included). Arguments as :func:`optimize`'s, checked there.

    Returns
    -------
    Problem
    """
    config = load_preset(preset)["ga"]
    if bounds is None:
        bounds = GeneBounds.from_preset(step, None if height is None else float(height), preset)
    fitness = Fitness(step, robot, cost,
                      quadrature if quadrature is not None else QuadratureRule.from_config(config),
                      float(config["penalty"]) if penalty is None else penalty,
                      exact_sign, periodic_vertical_velocity)
    return Problem(bounds, fitness, executor)


def make_result(problem: Problem, population: np.ndarray, costs: np.ndarray,
                history: np.ndarray, evaluations: int, wall_time: float, height: float | None,
                seed: int, preset: str, optimizer: str = "ga") -> Result:
    """The :class:`Result` of a search: its best individual re-evaluated, checked densely.

    Parameters
    ----------
    problem : Problem
        What was searched (:func:`make_problem`).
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
    height : float or None
        The fixed height of a constant-height run.
    seed : int
        The run's seed.
    preset : str
        The preset of the defaults.
    optimizer : str
        ``"ga"`` (the paper's) or ``"cmaes"``.

    Returns
    -------
    Result
    """
    fitness, bounds = problem.fitness, problem.bounds
    step, robot = fitness.step, fitness.robot
    config = load_preset(preset)["ga"]
    index = int(np.argmin(costs))
    best = bounds.expand(population[index])
    values = fitness(best[None, :])
    periodic = fitness.periodic_vertical_velocity
    constraint_max = dense_constraints(best, step, robot, int(config["dense_check"]), periodic)[0]
    return Result(
        genes=best, gene_names=GENE_NAMES, cost=fitness.cost, value=float(costs[index]),
        energy=float(values.energy[0]), torque_change=float(values.torque_change[0]),
        penalty=float(values.penalty[0]), history=history,
        evaluations=int(evaluations), wall_time=wall_time,
        success=bool(np.all(constraint_max <= 0) and values.penalty[0] == 0),
        constraint_max=constraint_max, height=None if height is None else float(height),
        robot=robot, step=step, seed=int(seed), exact_sign=fitness.exact_sign, bounds=bounds,
        population=bounds.expand(population), population_costs=costs,
        preset=preset, periodic_vertical_velocity=periodic, optimizer=optimizer,
    )
