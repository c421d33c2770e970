"""Cross-validation of the GA's optimum against gradient-based optima on the same model.

For one cost and one step (docs/model.md §7): (a) the GA's best polynomial re-evaluated by the
collocation's quadrature, (b) a gradient-based refinement over the same 8 genes started from the
GA's best (:func:`ga.refine_genes`), (c) the free collocation optimum warm-started from the GA's
trajectory. A polynomial is one point of the collocation's space, so the expected order is
``free <= refined <= GA`` up to the discretization error. A free optimum above the refined
polynomial (another local optimum) is solved again from the refined walk and the better kept;
an order that still fails is reported loudly (``biped crossval`` and ``biped reproduce`` exit 1).

Beside them, an independent black-box search: CMA-ES (:func:`ga.optimize_cmaes`) on the same
genes, box and fitness (penalty included) with the GA run's number of evaluations, seeded from
the cross-validation's seed. It says how far the paper's GA is from what black-box search reaches
at its budget; it is not part of the order check (either may be lower).
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

import ga
import ocp
from ocp.trajectory import FLIGHT_FRACTION
from ocp.checks import check_choice, check_int, check_real

from .progress import Progress, Steps, reporting
from .workers import check_executor
from .settings import Study, check_study

METHODS = ("ga", "ga_on_collocation_quadrature", "cmaes", "refined", "free")
"""The J values a cross-validation reports, in order (``cmaes`` absent from files written before
it was added)."""

ORDER_TOLERANCE = 0.01
"""Relative slack of the order check ``free <= refined <= GA`` (the discretization error)."""

CONTACT_FRACTION = FLIGHT_FRACTION
"""The ZMP margin is taken where the normal acceleration ``ÿ + g`` exceeds this fraction of g
(the ZMP is undefined at zero normal force); below it the walk flies (``ocp.trajectory``)."""


def margins(samples: dict[str, np.ndarray], robot: ocp.Robot) -> dict[str, float]:
    """ZMP margin [m], contact margin [m/s²] and vertical-velocity jump [m/s] of a sampling.

    ``zmp_margin = zmp_limit − max |x_zmp|`` where the ground pushes (``ÿ + g > 0.01 g``);
    ``contact_margin = min (ÿ + g)``; ``velocity_jump = ẏ(0) − ẏ(T)``.
    """
    normal = samples["ydd"] + robot.gravity
    pushing = normal > CONTACT_FRACTION * robot.gravity
    zmp = np.abs(samples["zmp"][pushing]) if pushing.any() else np.array([np.inf])
    return {
        "zmp_margin": float(robot.zmp_limit - np.max(zmp)),
        "contact_margin": float(np.min(normal)),
        "velocity_jump": float(samples["yd"][0] - samples["yd"][-1]),
        "flight_fraction": float(1.0 - np.mean(pushing)),
    }


@dataclass(frozen=True, eq=False)
class CrossValidation:
    """The three checks of a GA optimum (see the module docstring).

    Attributes
    ----------
    cost : str
        ``"energy"`` or ``"torque_change"``.
    values : dict of str to float
        ``J`` of the cost for each of :data:`METHODS`.
    gaps : dict of str to float
        ``refined_vs_ga``, ``free_vs_ga``, ``free_vs_refined``, ``cmaes_vs_ga``:
        ``1 − J_a / J_b``, and ``quadrature`` = ``J_GA(collocation quadrature) / J_GA(GA
        quadrature) − 1``.
    metrics : dict of str to dict
        Per method ``ga``, ``cmaes``, ``refined``, ``free``: :func:`margins` on a dense
        sampling.
    order_ok : bool
        ``free <= refined <= GA`` within :data:`ORDER_TOLERANCE`, the refined polynomial feasible
        on the dense check and the free collocation solved (a refinement that is feasible but
        stopped short of Ipopt's ``Solve_Succeeded`` is said in ``message``).
    message : str
        One line on the order, loud when it fails.
    ga_result : ga.Result
    refinement : ga.GeneRefinement
    free : ocp.Solution
    cmaes : ga.Result or None
        The CMA-ES run (``optimizer == "cmaes"``, ``evaluations`` its budget spent); ``None``
        when read from a version-1 file without it.
    """

    cost: str
    values: dict[str, float]
    gaps: dict[str, float]
    metrics: dict[str, dict[str, float]]
    order_ok: bool
    message: str
    ga_result: Any = field(repr=False)
    refinement: Any = field(repr=False)
    free: ocp.Solution = field(repr=False)
    cmaes: Any = field(default=None, repr=False)


def _refined_trajectory(refinement: Any, start: Any) -> Any:
    """The refined genes as a trajectory (``states_at``, ``sample``): ``start`` with their genes.

    Only its trajectory is meant; its fitness fields, history and population are the GA's.
    """
    return dataclasses.replace(start, genes=refinement.genes)


def order_message(values: dict[str, float], tolerance: float = ORDER_TOLERANCE) -> tuple[bool, str]:
    """Check ``free <= refined <= GA`` (with relative slack ``tolerance >= 0``) and say so in one
    line."""
    check_real("tolerance", tolerance, 0.0)
    free, refined, best = values["free"], values["refined"], values["ga"]
    problems = []
    if refined > best * (1 + tolerance):
        problems.append(f"refined J {refined:.5g} is ABOVE the GA's {best:.5g}")
    if free > refined * (1 + tolerance):
        problems.append(f"free collocation J {free:.5g} is ABOVE the refined polynomial's "
                        f"{refined:.5g}")
    if problems:
        return False, "ORDER VIOLATED: " + "; ".join(problems)
    return True, f"order holds: free {free:.5g} <= refined {refined:.5g} <= GA {best:.5g}"


DISTINCT = 0.01
"""Two GA individuals are distinct starts when some gene differs by more than this fraction of
its box."""


def distinct_individuals(result: Any, count: int) -> list[Any]:
    """The ``count`` best individuals of a GA run's final population that differ from its best
    and from each other (:data:`DISTINCT`), as trajectories (``result`` with their genes)."""
    check_int("count", count, 0)
    width = np.where(result.bounds.upper > result.bounds.lower,
                     result.bounds.upper - result.bounds.lower, 1.0)
    chosen = [np.asarray(result.genes, dtype=float)]
    picked: list[Any] = []
    for index in np.argsort(result.population_costs, kind="stable"):
        if len(picked) == count:
            break
        genes = np.asarray(result.population[index], dtype=float)
        if not np.isfinite(result.population_costs[index]):
            continue
        if all(np.max(np.abs(genes - other) / width) > DISTINCT for other in chosen):
            chosen.append(genes)
            picked.append(dataclasses.replace(result, genes=genes))
    return picked


REFERENCE_DENSE_REPAIR = 10
"""Dense-check repairs of the free collocation reference (the most ``ocp.solve`` allows): the
paper's ill-posed minimum CE from the GA's trajectory needs 10 on the paper's step (55 intervals)."""


def _check_ga_result(result: Any, problem: ocp.Problem, cost: str, name: str) -> None:
    """Refuse a GA run that is not a free run of ``problem`` with ``cost`` made with the
    settings of the study ``name`` (the label its settings carry)."""
    if result.cost != cost:
        raise ValueError(f"ga_result.cost = {result.cost!r} does not match cost = {cost!r}")
    if not same_problem(result.problem, problem) or result.preset != name:
        raise ValueError(f"ga_result = a run of preset {result.preset!r}'s {result.step}, "
                         f"{result.robot}, height {result.height} is not allowed: pass a free "
                         f"run (height None) of study {name!r}'s problem ({problem.step}, "
                         f"{problem.robot}) and settings")


def reference_method(study: Study, intervals: int = 40) -> ocp.DirectCollocation:
    """The free collocation of a cross-validation: ``intervals`` intervals, the path
    constraints imposed at ``study.comparison.crossval_constraint_points`` interior points per
    interval as well, the mesh repaired up to :data:`REFERENCE_DENSE_REPAIR` times and
    ``study.comparison.starts`` starts."""
    return ocp.DirectCollocation(
        intervals=intervals, constraint_points=study.comparison.crossval_constraint_points,
        dense_repair=REFERENCE_DENSE_REPAIR, starts=study.comparison.starts)


def same_problem(first: ocp.Problem, second: ocp.Problem) -> bool:
    """Whether two problems have the same step, robot, height, end conditions and path
    constraints of their own, and both or neither the exact friction sign (their costs aside)."""
    return (first.step == second.step and first.robot == second.robot
            and first.height == second.height and first.constraints == second.constraints
            and first.periodic_vertical_velocity == second.periodic_vertical_velocity
            and first.exact == second.exact)


STAGES = ("CMA-ES on the GA's budget", "the GA refined", "the free collocation")
"""The stages :func:`crossvalidate` announces to its ``progress`` after the GA."""


def crossvalidate(study: Study, cost: str = "energy", *, ga_result: Any = None, seed: int = 0,
                  method: ocp.DirectCollocation | None = None, samples: int = 2001,
                  known_optima: Sequence[Any] = (), progress: Progress | bool | None = None,
                  executor: Executor | None = None) -> CrossValidation:
    """Run the GA (or take its result) and check its optimum three ways on the same model.

    Parameters
    ----------
    study : Study
        The problem (``study.problem``: its step, robot, periodicity and friction sign; both
        methods use ``robot.friction`` and ``robot.friction_smoothing``), the GA's settings of the
        GA run, CMA-ES and the refinement (``study.ga``, its ``refine_tolerance`` included), and
        ``study.comparison``'s constraint points and starts of the free collocation.
    cost : {"energy", "torque_change"}
        The cost minimized and compared.
    ga_result : ga.Result, optional
        A finished free GA run of the study's problem (step, robot, end conditions, friction
        sign, path constraints) with ``cost`` and the study's GA settings (their preset's name).
        CMA-ES gets its box, its fitness options and its number of evaluations, and its seed.
    seed : int
        GA seed (ignored with ``ga_result``).
    method : ocp.DirectCollocation, optional
        The collocation of (a) and (c). Default: 40 intervals, the path constraints imposed at
        ``study.comparison.crossval_constraint_points`` interior points per interval as well
        (the margins are compared on a dense sampling, so (c) is held to the constraints densely
        too), the mesh repaired up to :data:`REFERENCE_DENSE_REPAIR` times, as a reference
        should, and ``study.comparison.starts`` starts: with ``K > 1`` (c) is the best of K
        starts, the GA's best, its next distinct individuals (:func:`distinct_individuals`),
        then spread heights.
    samples : int
        Dense sampling of the margins (at least 2).
    known_optima : sequence of ocp.Solution
        Other free optima of the same problem and cost (e.g. the comparison's collocation
        run): (c) is the lowest ``J`` among its own solve and these, of those converged with
        every constraint holding between the points (the best known optimum, not the first
        found; its ``success`` also says whether its J is its walk's integral).
    progress : callable, bool or None
        A callable gets an :class:`compare.progress.Update` before the GA (without
        ``ga_result``) and before each of its :data:`STAGES`; ``None`` (default) a bar on a
        terminal, ``True`` always, ``False`` never.
    executor : concurrent.futures.Executor, optional
        Where (c) solves its starts after the first (``ocp.solve``'s ``executor``); default in
        this process.

    Raises
    ------
    ValueError
        Bad input (named): a ``ga_result`` that is not a free run of the study's problem with
        ``cost`` and the study's GA settings, a known optimum of another problem or cost, an
        ``executor`` that is not one.
    """
    check_study("study", study)
    problem = study.problem.replace(cost=cost, height=None)
    check_choice("cost", cost, ocp.COSTS)     # the table compares J_CE or J_TC by name
    check_int("samples", samples, 2)
    if method is None:
        method = reference_method(study)
    elif not isinstance(method, ocp.DirectCollocation):
        raise ValueError(f"method = {method!r:.80} is not allowed: pass an "
                         f"ocp.DirectCollocation or None")
    check_executor(executor)
    study.ga.require_integral_torque_change("compare.crossvalidate")
    step, robot = problem.step, problem.robot
    if ga_result is not None:
        if not isinstance(ga_result, ga.Result):
            raise ValueError(f"ga_result = {ga_result!r:.80} is not allowed: pass a ga.Result "
                             f"or None")
        ga_result.require_integral_torque_change("ga_result", "compare.crossvalidate")
        _check_ga_result(ga_result, problem, cost, study.name)
    if isinstance(known_optima, (str, bytes)) or not isinstance(known_optima, Sequence):
        raise ValueError(f"known_optima = {known_optima!r:.80} is not allowed: a sequence of "
                         f"ocp.Solution")
    for known in known_optima:
        if (not isinstance(known, ocp.Solution) or known.cost != cost
                or known.height is not None or not same_problem(known.problem, problem)):
            raise ValueError(f"known_optima = {known!r:.80} is not allowed: pass free "
                             f"ocp.Solution optima of study {study.name!r}'s problem and cost "
                             f"{cost!r} (periodic_vertical_velocity "
                             f"{problem.periodic_vertical_velocity}, friction_sign "
                             f"{problem.friction_sign!r})")
    with reporting(progress, "crossval") as progress:
        steps = Steps(progress, len(STAGES) + (ga_result is None))
        say = steps
        if ga_result is None:
            say("the GA")
        best = (ga_result if ga_result is not None
                else ga.optimize(problem, study.ga, seed=seed))
        say(STAGES[0])
        peer = ga.optimize_cmaes(best.problem, study.ga.replace(bounds=best.bounds),
                                 evaluations=best.evaluations, seed=best.seed)
        say(STAGES[1])
        refinement = ga.refine_genes(best, study.ga)
        say(STAGES[2])
        starts = method.starts
        guesses: ga.Result | list[ga.Result]
        if starts > 1:  # the GA's best and its next distinct individuals, then spread heights
            guesses = [best] + distinct_individuals(best, starts - 1)
        else:
            guesses = best
        free = ocp.solve(problem, method.replace(continuation=(robot.friction_smoothing,)),
                         initial_guess=guesses, executor=executor)
        # the free optimum is the lowest feasible end (converged, every constraint holding between
        # the points): the order is about walks; a J that is not its walk's integral is still
        # reported, by its run's success and failure
        if not free.feasible:  # from the GA's trajectory at the final ε directly: the continuation
            again = ocp.solve(problem, method, initial_guess=guesses, executor=executor)
            if again.feasible or not free.converged:
                free = again
        for known in known_optima:
            if known.feasible and (not free.feasible or getattr(known, cost) < getattr(free, cost)):
                free = known
        if getattr(free, cost) > refinement.objective * (1 + ORDER_TOLERANCE):
            # a local optimum above the refined polynomial, a feasible walk of the same problem:
            # the free solve again from that walk, kept where it is better
            again = ocp.solve(problem, method, initial_guess=_refined_trajectory(refinement, best))
            if again.feasible and getattr(again, cost) < getattr(free, cost):
                free = again

        # the GA's polynomial with its own friction signs (exact friction: not the free optimum's)
        on_quadrature = free.transcription.quadrature(
            best.states_at, robot, step.duration, free.transcription.layout.durations(free.w),
            own_sign=True)
        values = {
            "ga": float(getattr(best, cost)),
            "ga_on_collocation_quadrature": on_quadrature[ocp.COSTS.index(cost)],
            "cmaes": float(getattr(peer, cost)),
            "refined": float(refinement.objective),
            "free": float(getattr(free, cost)),
        }
        gaps = {
            "refined_vs_ga": 1.0 - values["refined"] / values["ga"],
            "free_vs_ga": 1.0 - values["free"] / values["ga"],
            "free_vs_refined": 1.0 - values["free"] / values["refined"],
            "quadrature": values["ga_on_collocation_quadrature"] / values["ga"] - 1.0,
            "cmaes_vs_ga": 1.0 - values["cmaes"] / values["ga"],
        }
        metrics = {
            "ga": margins(best.sample(samples), robot),
            "cmaes": margins(peer.sample(samples), robot),
            "refined": margins(_refined_trajectory(refinement, best).sample(samples), robot),
            "free": margins(free.sample(samples), robot),
        }
        order_ok, message = order_message(values)
        tolerance = study.ga.refinement.refine_tolerance
        if free.violations:
            worst = max(free.violations, key=free.violations.__getitem__)
            order_ok, message = False, (f"FREE COLLOCATION VIOLATES {worst} BETWEEN ITS POINTS "
                                        f"(g = {free.violations[worst]:.3g}); " + message)
        if not np.all(refinement.constraint_max <= tolerance):
            order_ok, message = False, (f"REFINED POLYNOMIAL INFEASIBLE (max g = "
                                        f"{np.max(refinement.constraint_max):.3g}); " + message)
        elif not refinement.success:
            message += f" (refinement feasible but stopped at Ipopt's {refinement.status!r})"
        if not free.converged:
            order_ok, message = False, f"FREE COLLOCATION FAILED ({free.status}); " + message
        steps.finish()
        return CrossValidation(cost, values, gaps, metrics, order_ok, message, best, refinement,
                               free, peer)


def summary(report: CrossValidation) -> str:
    """A few lines of text: the J values (with the evaluations of the GA and CMA-ES), the gaps
    and the margins."""
    unit = "N^2 m^2 s" if report.cost == "energy" else "N^2 m^2/s"
    lines = [f"cross-validation of minimum {report.cost} ({unit}):"]
    runs = {"ga": report.ga_result, "cmaes": report.cmaes}
    for name in METHODS:
        if name not in report.values:                   # cmaes, in files from before it
            continue
        line = f"  {name:<30} {report.values[name]:.6g}"
        if runs.get(name) is not None:
            line += (f"  ({runs[name].evaluations} evaluations"
                     f"{', feasible' if runs[name].success else ', INFEASIBLE'})")
        lines.append(line)
    lines.append("  gaps: " + ", ".join(f"{k} {100 * v:+.2f} %" for k, v in report.gaps.items()))
    for name, metric in report.metrics.items():
        lines.append(f"  {name:<8} zmp margin {1e3 * metric['zmp_margin']:7.2f} mm, contact "
                     f"margin {metric['contact_margin']:7.3f} m/s^2, yd(0)-yd(T) "
                     f"{metric['velocity_jump']:+.4f} m/s, flight {100 * metric['flight_fraction']:.1f} %")
    lines.append("  " + report.message)
    return "\n".join(lines)
