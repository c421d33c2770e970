"""The paper's comparison (docs/model.md §7) by both methods, and its sensitivity to what is unpublished.

Minimum CE, minimum TC and the constant heights of ``[comparison] heights``, each by the GA and
by collocation; the table of ``J_CE``; the reductions ``1 − J_CE(CE) / J_CE(other)`` against TC
and against the best constant height, beside the paper's 30 % and 24 %; and the same two
reductions over the friction argument, the pinion radius and alternative gene ranges.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import ga
import ocp
from ocp.checks import check_flag, check_seed
from ocp.collocation import check_mesh

from .crossval import STAGES as CROSSVAL_STAGES
from .crossval import CrossValidation, crossvalidate, reference_method
from .progress import Progress, Steps, Update, reporting, silent
from .settings import Study, check_study, gene_ranges_with
from .tables import METHODS, height_name
from .workers import (MAX_WORKERS, Beside, SerialExecutor, check_executor, open_executor,
                      parallelism, run_in_processes)


def run_names(heights: list[float]) -> list[str]:
    """``energy``, ``torque_change`` and one ``height_...`` per height."""
    return ["energy", "torque_change"] + [height_name(h) for h in heights]


@dataclass(frozen=True)
class Reductions:
    """``1 − J_CE(min CE) / J_CE(other)`` for one method."""

    vs_torque_change: float
    vs_constant_height: float
    best_height: str

    @classmethod
    def of(cls, energies: dict[str, float], torque_change_energy: float | None = None
           ) -> "Reductions":
        """From the ``J_CE`` of each run; ``torque_change_energy`` [N² m² s] replaces the
        method's own minimum-TC run as the baseline (the GA's polynomial, docs/model.md §10)."""
        heights = {name: value for name, value in energies.items() if name.startswith("height_")}
        best = min(heights, key=heights.__getitem__)
        baseline = energies["torque_change"] if torque_change_energy is None else torque_change_energy
        return cls(1.0 - energies["energy"] / baseline,
                   1.0 - energies["energy"] / heights[best], best)


@dataclass(frozen=True, eq=False)
class Comparison:
    """The comparison table of one step (both methods).

    Attributes
    ----------
    names : tuple of str
        Run names, rows of the table.
    energy, torque_change : dict of str to ndarray, shape (len(names),)
        ``J_CE`` [N² m² s] and ``J_TC`` [N² m²/s] per method (``"ga"``, ``"collocation"``).
    success : dict of str to ndarray of bool
    reductions : dict of str to Reductions
    paper_reduction_vs_torque_change, paper_reduction_vs_constant_height : float
        The paper's 0.30 and 0.24 (``[comparison]`` of the preset).
    paper_best_height : float
        The paper's cheapest constant height [m], 0.1 (``[comparison]`` of the preset).
    torque_change_baseline : str
        ``"own"``: each method's reduction against TC uses its own minimum-TC run;
        ``"ga_polynomial"``: both use the GA's minimum-TC polynomial; ``"constant_torque"``:
        both use the cheapest walk of zero torque change (the consistent problem, whose free
        minimum TC is a family of walks, docs/model.md §11).
    torque_change_baseline_energy : float or None
        ``J_CE`` [N² m² s] of that baseline (``None`` with ``"own"``).
    preset : str
        The preset of the problem compared.
    torque_change_baseline_success : bool
        The baseline's run succeeded (``True`` with ``"own"``).
    """

    names: tuple[str, ...]
    energy: dict[str, np.ndarray]
    torque_change: dict[str, np.ndarray]
    success: dict[str, np.ndarray]
    reductions: dict[str, Reductions]
    paper_reduction_vs_torque_change: float
    paper_reduction_vs_constant_height: float
    paper_best_height: float
    torque_change_baseline: str = "own"
    torque_change_baseline_energy: float | None = None
    preset: str = "paper"
    torque_change_baseline_success: bool = True


@dataclass(frozen=True, eq=False)
class RefinedComparison:
    """The GA's rows of the table after ``ga.refine_genes`` (the local optimum of each run's genes).

    Attributes
    ----------
    names : tuple of str
        ``"energy"`` and the constant heights, as in :attr:`Comparison.names`.
    energy : ndarray, shape (len(names),)
        ``J_CE`` [N² m² s] of each refined run (``GeneRefinement.objective``: the GA's
        fitness, or, for an exact-sign run, the exact-friction problem's ``J_CE``).
    success : ndarray of bool
        ``GeneRefinement.success`` of each.
    torque_change_energy : float
        ``J_CE`` [N² m² s] of the TC baseline: the comparison's shared one, or, with
        ``"own"``, the GA's minimum-TC polynomial refined.
    reductions : Reductions
        The two reductions of the refined minimum CE, against that baseline and against the
        cheapest refined constant height.
    """

    names: tuple[str, ...]
    energy: np.ndarray
    success: np.ndarray
    torque_change_energy: float
    reductions: Reductions


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """The two reductions over the unpublished parameters.

    Attributes
    ----------
    labels : tuple of str
        One per configuration, e.g. ``"friction=joint, r=0.02 m, genes=preset"``.
    friction, pinion_radius, gene_ranges : tuple
        The configuration of each row.
    reduction_vs_torque_change, reduction_vs_constant_height : dict of str to ndarray
        Per method, one value per row.
    best_height : dict of str to tuple of str
        Per method, the lowest constant height of each row.
    """

    labels: tuple[str, ...]
    friction: tuple[str, ...]
    pinion_radius: tuple[float, ...]
    gene_ranges: tuple[str, ...]
    reduction_vs_torque_change: dict[str, np.ndarray]
    reduction_vs_constant_height: dict[str, np.ndarray]
    best_height: dict[str, tuple[str, ...]]


@dataclass(frozen=True, eq=False)
class Reproduction:
    """Everything ``biped reproduce`` computes.

    Attributes
    ----------
    robot, step : ocp.Robot, ocp.Step
    runs : dict of (method, name) to result
        ``ga.Result`` for ``"ga"``, ``ocp.Solution`` for ``"collocation"``.
    comparison : Comparison
    crossval : dict of str to CrossValidation
        Per cost.
    sensitivity : Sensitivity or None
    wall_time : float
        [s]
    consistent : Reproduction or None
        The same comparison and cross-validation on the physically consistent problem
        (``data/consistent.toml``), beside the paper's; ``None`` when not run.
    refined : RefinedComparison or None
        The GA's rows refined by ``ga.refine_genes``, with the preset's ``[comparison]
        refine_runs = true`` and the cross-validation; else ``None``.
    """

    robot: ocp.Robot
    step: ocp.Step
    runs: dict[tuple[str, str], Any]
    comparison: Comparison
    crossval: dict[str, CrossValidation] = field(default_factory=dict)
    sensitivity: Sensitivity | None = None
    wall_time: float = 0.0
    consistent: "Reproduction | None" = None
    refined: RefinedComparison | None = None


def _outcomes(function: Callable[..., Any], jobs: list[tuple[Any, ...]],
              executor: Executor | None) -> Iterator[Any]:
    """``function(*job)`` of every job, in order: on ``executor``, in this process without one
    or for one job."""
    if executor is None or len(jobs) < 2:
        return itertools.starmap(function, jobs)
    return run_in_processes(function, jobs, 1, executor)


def _refine(result: Any, settings: ga.GASettings) -> Any:
    return ga.refine_genes(result, settings)


def refined_comparison(runs: dict[tuple[str, str], Any], comparison: Comparison,
                       crossval: dict[str, CrossValidation], settings: ga.GASettings,
                       announce: Callable[[str], None] = silent,
                       executor: Executor | None = None,
                       pending: list[Future] | None = None) -> RefinedComparison:
    """Refine the GA's minimum-CE and constant-height runs (``ga.refine_genes``) and reduce again.

    The refinements of the cross-validation are reused (its ``refinement`` of each cost), so
    only the constant heights (and, with ``torque_change_baseline = "own"`` and no
    cross-validation of TC, the minimum TC) are refined here with the GA's ``settings`` (the
    study's :attr:`Study.ga`), on ``executor`` (default in this process), each announced by
    ``announce``; ``pending``: the futures of those refinements, already submitted in that order
    (:func:`reproduce` starts them before the cross-validation, to run beside it).
    """
    names = tuple(n for n in comparison.names if n != "torque_change")
    refinements = {name: crossval[name].refinement for name in names if name in crossval}
    todo = [name for name in names if name not in refinements]
    outcomes = (_outcomes(_refine, [(runs[("ga", name)], settings) for name in todo], executor)
                if pending is None else (future.result() for future in pending))
    for name, refinement in zip(todo, outcomes):
        refinements[name] = refinement
        announce(f"refined ga {name}")
    baseline = comparison.torque_change_baseline_energy
    if baseline is None:  # "own": the GA's own minimum-TC polynomial, refined
        tc = (crossval["torque_change"].refinement if "torque_change" in crossval
              else ga.refine_genes(runs[("ga", "torque_change")], settings))
        baseline = float(tc.energy)
    energy = np.array([float(refinements[n].objective) for n in names])
    return RefinedComparison(names, energy, np.array([bool(refinements[n].success)
                                                      for n in names]),
                             float(baseline), Reductions.of(dict(zip(names, energy)), baseline))


def run_both(study: Study, heights: list[float] | None = None, *, seed: int = 0,
             intervals: int = 40, gene_ranges: dict[str, Any] | None = None,
             announce: Callable[[str], None] = silent,
             collocation_runs: dict[str, Any] | None = None,
             free_paths: bool = True) -> dict[tuple[str, str], Any]:
    """The runs of the comparison, by both methods.

    Parameters
    ----------
    study : Study
        The problem (its robot, step, periodicity and friction sign; the cost and height are
        each run's), the GA's settings and ``[comparison] starts``.
    heights : list of float, optional
        The constant heights [m]; default the study's ``comparison.heights``.
    seed, intervals
        As in :func:`reproduce`.
    gene_ranges : dict, optional
        Entries replacing those of the GA's gene ranges (a sensitivity variant).
    announce : callable, optional
        Called with a message before each run.
    collocation_runs : dict of str to ocp.Solution, optional
        Collocation runs of this study's problems by name, already solved with this
        ``intervals`` (another configuration's, of the same step and robot): taken as they are
        where a run's collocation does not start from the GA (one start, or a constant
        height), instead of being solved again; the same solve would give the same numbers.
    free_paths : bool
        Solve each free collocation run along ``[comparison] free_continuation_paths`` too
        (default); ``False`` (the sensitivity study's configurations) keeps the default path:
        its configurations' free runs along every path would double the reproduction's time.
    """
    study.ga.require_integral_torque_change("compare.reproduction.run_both")
    say = announce
    heights = list(study.comparison.heights) if heights is None else heights
    cases: list[tuple[str, str, float | None]] = [("energy", "energy", None),
                                                   ("torque_change", "torque_change", None)]
    cases += [(height_name(h), "energy", h) for h in heights]
    starts = study.comparison.starts
    paths = study.comparison.free_continuation_paths if free_paths else ()
    section = gene_ranges_with(study.ga, gene_ranges)
    step = study.problem.step
    runs: dict[tuple[str, str], Any] = {}
    for name, cost, height in cases:
        say(f"ga {name}")
        problem = study.problem.replace(cost=cost, height=height)
        best = runs[("ga", name)] = ga.optimize(
            problem, study.ga.replace(bounds=ga.GeneBounds.from_ranges(section, step, height)),
            seed=seed)
        say(f"collocation {name}")
        # free runs of a multi-start preset: the default walk, the GA's optimum, spread heights,
        # and the further continuation paths from the default walk
        several = starts > 1 and height is None
        run_paths = paths if height is None else ()
        if (not several and not run_paths and collocation_runs is not None
                and name in collocation_runs):
            runs[("collocation", name)] = collocation_runs[name]
            continue
        runs[("collocation", name)] = ocp.solve(
            problem, ocp.DirectCollocation(intervals=intervals, starts=starts if several else 1,
                                           continuation_paths=run_paths),
            initial_guess=[None, best] if several else None)
    return runs


def torque_change_reference(problem: ocp.Problem) -> ocp.constant_torque.ConstantTorqueWalk:
    """The minimum-TC reference of a problem: the cheapest walk of zero ``J_TC``
    (:func:`ocp.constant_torque.constant_torque_walk` of its step and robot with its end
    conditions, ``periodic_vertical_velocity``)."""
    return ocp.constant_torque.constant_torque_walk(
        problem.step, problem.robot,
        periodic_vertical_velocity=problem.periodic_vertical_velocity)


def comparison_of(runs: dict[tuple[str, str], Any], names: list[str], study: Study
                  ) -> Comparison:
    """The table and the reductions of a set of runs of ``study``.

    With ``comparison.torque_change_baseline = "ga_polynomial"`` the reductions against TC of
    both methods use the GA's minimum-TC polynomial; with ``"constant_torque"`` (the consistent
    preset) the cheapest walk of zero torque change, solved here for the problem of the
    collocation's minimum-TC run (its step, robot and end conditions, docs/model.md §11); with
    ``"own"`` each method's minimum-TC run. The table records ``study.name`` as its
    ``preset``."""
    settings = study.comparison
    baseline = settings.torque_change_baseline
    baseline_energy, baseline_success = None, True
    if baseline == "ga_polynomial":
        baseline_energy = float(runs[("ga", "torque_change")].energy)
    elif baseline == "constant_torque":
        reference = torque_change_reference(runs[("collocation", "torque_change")].problem)
        baseline_energy, baseline_success = float(reference.energy), bool(reference.success)
    energy, torque, success, reductions = {}, {}, {}, {}
    for method in METHODS:
        energy[method] = np.array([runs[(method, n)].energy for n in names])
        torque[method] = np.array([runs[(method, n)].torque_change for n in names])
        success[method] = np.array([bool(runs[(method, n)].success) for n in names])
        reductions[method] = Reductions.of(dict(zip(names, energy[method])), baseline_energy)
    return Comparison(tuple(names), energy, torque, success, reductions,
                      settings.paper_reduction_vs_torque_change,
                      settings.paper_reduction_vs_constant_height,
                      settings.paper_best_height, baseline, baseline_energy, study.name,
                      baseline_success)


def _configuration_reductions(study: Study, heights: list[float],
                              ranges: dict[str, Any] | None, seed: int, intervals: int,
                              collocation_runs: dict[str, Any] | None = None
                              ) -> dict[str, Reductions]:
    """Both methods' reductions for one configuration (run in a worker process)."""
    runs = run_both(study, heights, seed=seed, intervals=intervals, gene_ranges=ranges,
                    collocation_runs=collocation_runs, free_paths=False)
    return comparison_of(runs, run_names(heights), study).reductions


def sensitivity(study: Study, *, seed: int = 0, intervals: int = 40,
                executor: Executor | None = None, progress: Progress | bool | None = None,
                known_runs: dict[tuple[str, str], Any] | None = None) -> Sensitivity:
    """The reductions over friction argument × pinion radius, and over the gene-range variants.

    Parameters
    ----------
    study : Study
        The base problem (its step and robot) and settings; each configuration changes the
        robot's friction and pinion radius (``comparison.sensitivity_friction`` ×
        ``comparison.sensitivity_pinion_radius``), or the gene ranges
        (``comparison.gene_ranges``).
    seed, intervals
        As in :func:`reproduce`.
    executor : concurrent.futures.Executor, optional
        Where the configurations run (:func:`compare.workers.open_executor`); default in this
        process.
    progress : callable, bool or None
        A callable gets an :class:`compare.progress.Update` as each configuration finishes
        (``"sensitivity: <label>"``); ``None`` (default) a bar on a terminal, ``True`` always,
        ``False`` never.
    known_runs : dict, optional
        The runs of ``study`` itself (:func:`run_both` with this ``seed`` and ``intervals``,
        the comparison's): a configuration of the study's own robot and gene ranges is not run
        again but reduced from them, and one of its robot with other gene ranges takes their
        collocation runs where they do not start from the GA (``run_both``'s
        ``collocation_runs``). Runs are deterministic, so the table is the same either way.
    """
    check_study("study", study)
    study.ga.require_integral_torque_change("compare.sensitivity")
    check_mesh(intervals, "intervals")
    check_seed("seed", seed)
    check_executor(executor)
    if known_runs is not None and not isinstance(known_runs, dict):
        raise ValueError(f"known_runs = {known_runs!r:.80} is not allowed: a dict of (method, "
                         f"name) to the study's runs (run_both), or None")
    with reporting(progress, "sensitivity") as progress:
        settings = study.comparison
        robot = study.problem.robot
        heights = list(settings.heights)
        configurations = [(friction, float(radius), "preset")
                          for friction in settings.sensitivity_friction
                          for radius in settings.sensitivity_pinion_radius]
        configurations += [(robot.friction, robot.pinion_radius, variant)
                           for variant in settings.gene_ranges]
        labels = [f"friction={f}, r={r:g} m, genes={v}" for f, r, v in configurations]
        names = run_names(heights)
        own = {name: known_runs[("collocation", name)] for name in names} if known_runs else None
        known: dict[int, dict[str, Reductions]] = {}
        jobs = []
        for index, (f, r, v) in enumerate(configurations):
            same_robot = own is not None and (f, r) == (robot.friction, robot.pinion_radius)
            if same_robot and v == "preset":
                assert known_runs is not None     # same_robot needs own, taken from known_runs
                known[index] = comparison_of(known_runs, names, study).reductions
                continue
            jobs.append((study.with_problem(robot=robot.replace(friction=f, pinion_radius=r)),
                         heights, None if v == "preset" else settings.gene_ranges[v], seed,
                         intervals, own if same_robot else None))
        outcomes = _outcomes(_configuration_reductions, jobs, executor)
        results: list[dict[str, Reductions]] = []
        for index, label in enumerate(labels):
            results.append(known[index] if index in known else next(outcomes))
            progress(Update(index + 1, len(labels), f"sensitivity: {label}"))
        return Sensitivity(
            tuple(labels), tuple(c[0] for c in configurations), tuple(c[1] for c in configurations),
            tuple(c[2] for c in configurations),
            {m: np.array([r[m].vs_torque_change for r in results]) for m in METHODS},
            {m: np.array([r[m].vs_constant_height for r in results]) for m in METHODS},
            {m: tuple(r[m].best_height for r in results) for m in METHODS})


def progress_steps(study: Study, *, with_crossval: bool = True,
                   with_sensitivity: bool = True, consistent: Study | None = None) -> int:
    """How many messages :func:`reproduce` sends to its ``progress`` (its job list's length):
    two runs per trajectory (GA, collocation), one per stage of each cross-validated cost
    (:data:`compare.crossval.STAGES`), one per sensitivity configuration, and those of the
    ``consistent`` study's comparison when one is given."""
    settings = study.comparison
    count = 2 * (2 + len(settings.heights))
    count += len(settings.crossval_costs) * len(CROSSVAL_STAGES) if with_crossval else 0
    if with_crossval and settings.refine_runs:
        count += len(settings.heights) + ("energy" not in settings.crossval_costs)
    if with_sensitivity:
        count += settings.sensitivity_configurations
    if consistent is not None:
        count += progress_steps(consistent, with_crossval=with_crossval, with_sensitivity=False)
    return count


def reproduce(study: Study | None = None, *, seed: int = 0, intervals: int = 40,
              with_sensitivity: bool = True, with_crossval: bool = True,
              consistent: Study | None = None, executor: Executor | None = None,
              progress: Progress | bool | None = None) -> Reproduction:
    """Run the paper's comparison by both methods (docs/model.md §7), with cross-validation and the
    sensitivity study.

    Parameters
    ----------
    study : Study, optional
        The problem (its step, robot, periodicity and friction sign), the heights, gene ranges,
        sensitivity grid and the paper's numbers of the table (``comparison``) and the GA's
        settings (``ga``, also of the cross-validation's refinement); default
        ``Study.preset("paper")``. The collocation runs take :class:`ocp.DirectCollocation`'s
        own defaults but ``intervals`` and ``starts``.
    seed : int
        Seed of every GA run.
    intervals : int
        Collocation mesh.
    with_sensitivity, with_crossval : bool
        Include the sensitivity study and the cross-validation of the study's
        ``comparison.crossval_costs`` (also on ``consistent``).
    consistent : Study, optional
        Also run the comparison and its cross-validation (minimum CE, ``crossval_costs``), not
        the sensitivity study, on this study (``Study.preset("consistent")``, the physically
        consistent problem), as :attr:`Reproduction.consistent`.
    executor : concurrent.futures.Executor, optional
        Where the sensitivity's configurations, the refined GA rows and the cross-validation's
        later starts run (:func:`compare.workers.open_executor`); default in this process. With
        an executor of more than one worker, the ``consistent`` part runs in another process
        beside the paper's (:class:`compare.workers.Beside`, with a local pool as wide as the
        executor, at most one process per core and one per job it runs beside another), its
        messages as they come.
    progress : callable, bool or None
        A callable gets an :class:`compare.progress.Update` before each run (``done`` of
        :func:`progress_steps`, the run's name as its message); ``None`` (default) shows a bar
        of the runs when standard error is a terminal and nothing elsewhere, ``True`` always,
        ``False`` never.
    """
    study = Study.preset("paper") if study is None else check_study("study", study, True)
    for each in (study, check_study("consistent", consistent, True)):
        if each is not None:
            each.ga.require_integral_torque_change("compare.reproduce")
    check_mesh(intervals, "intervals")  # bad input fails before any run
    check_seed("seed", seed)
    check_flag("with_sensitivity", with_sensitivity)
    check_flag("with_crossval", with_crossval)
    check_executor(executor)
    total = progress_steps(study, with_crossval=with_crossval, with_sensitivity=with_sensitivity,
                           consistent=consistent)
    with reporting(progress, "reproduce") as progress:
        started = time.perf_counter()
        steps = Steps(progress, total)
        width = parallelism(executor)
        arguments = (seed, intervals, with_crossval, consistent,
                     min(width, os.cpu_count() or 1, MAX_WORKERS))
        beside = (Beside(_consistent_part, arguments, steps)
                  if consistent is not None and width > 1 else None)

        def in_process() -> Reproduction | None:
            return (None if consistent is None
                    else _consistent_part(seed, intervals, with_crossval, consistent, width,
                                          progress=steps))
        try:
            result = _paper_part(study, seed, intervals, with_sensitivity, with_crossval, executor,
                                 steps, started, beside.result if beside else in_process)
        except BaseException:
            if beside is not None:
                beside.cancel()
            raise
        steps.finish()
        return result


def _consistent_part(seed: int, intervals: int, with_crossval: bool, study: Study,
                     workers: int, progress: Callable[[str], None]) -> Reproduction:
    """:func:`reproduce`'s comparison on the consistent ``study`` (in ``workers`` local
    processes), each message marked as such."""
    def say(message: str) -> None:
        progress(f"consistent: {message}")

    settings = study.comparison      # no more local processes than it has jobs beside each other
    refining = (len(settings.heights) + 1) if with_crossval and settings.refine_runs else 0
    later = settings.starts - 1 if with_crossval and settings.crossval_costs else 0
    with open_executor(workers, jobs=max(1, refining + later)) as pool:
        return _paper_part(study, seed, intervals, False, with_crossval, pool, say,
                           time.perf_counter(), lambda: None)


def _paper_part(study: Study, seed: int, intervals: int, with_sensitivity: bool,
                with_crossval: bool, executor: Executor | None, say: Callable[[str], None],
                started: float, consistent_part: Callable[[], Reproduction | None]
                ) -> Reproduction:
    """:func:`reproduce` of one study after its checks (``say`` announces each run);
    ``consistent_part()`` gives the consistent one."""
    settings = study.comparison       # its values were checked when it was built
    names = run_names(list(settings.heights))
    runs = run_both(study, seed=seed, intervals=intervals, announce=say)
    table = comparison_of(runs, names, study)
    crossval = {}
    refining = with_crossval and settings.refine_runs
    todo = [n for n in names if n != "torque_change" and n not in settings.crossval_costs]
    # the constant heights' refinements start now, beside the cross-validation; the executor
    # solves the free collocation's later starts as well
    pool = executor if executor is not None else SerialExecutor()
    pending = [pool.submit(_refine, runs[("ga", name)], study.ga)
               for name in (todo if refining else [])]
    try:
        for cost in settings.crossval_costs if with_crossval else ():
            crossval[cost] = crossvalidate(
                study, cost, ga_result=runs[("ga", cost)],
                method=reference_method(study, intervals),
                known_optima=[runs[("collocation", cost)]],
                progress=_stage_messages(say, f"cross-validation {cost}: "), executor=pool)
        refined = (refined_comparison(runs, table, crossval, study.ga, say, pool, pending)
                   if refining else None)
    except BaseException:
        for future in pending:
            future.cancel()
        raise
    spread = (sensitivity(study, seed=seed, intervals=intervals, executor=executor,
                          progress=_stage_messages(say, ""), known_runs=runs)
              if with_sensitivity else None)
    consistent = consistent_part()
    return Reproduction(study.problem.robot, study.problem.step, runs, table, crossval, spread,
                        time.perf_counter() - started, consistent, refined)


def _stage_messages(say: Callable[[str], None], prefix: str) -> Progress:
    """A :data:`Progress` of a part of a reproduction: each update's message, marked with
    ``prefix``, as the reproduction's next run (an update without one announces nothing)."""
    def forward(update: Update) -> None:
        if update.message:
            say(prefix + update.message)
    return forward
