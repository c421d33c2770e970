"""The ``biped`` command: solve, ga, crossval, reproduce, library, calibrate, show, simulate."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import shlex
import signal
import sys
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .atomic import can_write_in, is_read_only, writable_folder
from .command_errors import CommandError
from .simulate_command import command_simulate

if TYPE_CHECKING:                     # imported lazily where used: the command starts fast
    from .crossval import CrossValidation

PROGRAM = "biped"




class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise CommandError(f"{message} (see '{self.prog} --help')")


def _progress(started: float):
    def say(message: str) -> None:
        print(f"[{time.perf_counter() - started:6.1f} s] {message}", file=sys.stderr, flush=True)
    return say


@dataclass(frozen=True)
class _OutFile:
    """A results file to write at the end of a command, and what it was when the command began."""

    path: Path
    fingerprint: Any


def _writable_file(value: str | None) -> _OutFile | None:
    """Fail before any work when a results file cannot be written."""
    if value is None:
        return None
    from .store import fingerprint

    path = Path(value)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise CommandError(f"--out {value!r} is a folder, not a file")
    if not folder.is_dir():
        raise CommandError(f"--out {value!r}: folder {str(folder)!r} does not exist")
    if not can_write_in(folder):
        raise CommandError(f"--out {value!r}: not writable (folder {str(folder)!r})")
    if is_read_only(path):
        raise CommandError(f"--out {value!r}: the file is read-only")
    return _OutFile(path, fingerprint(path))


def _problem_arguments(parser: argparse.ArgumentParser) -> None:
    from ocp.parameters import FRICTION_MODELS, load_preset

    preset = load_preset("paper")
    robot, step = preset["robot"], preset["step"]
    group = parser.add_argument_group("step and robot (default: the paper's preset)")
    group.add_argument("--consistent", action="store_true",
                       help="the physically consistent problem (data/consistent.toml: joint "
                            "friction with its exact sign, normal force >= 0.1 m g, actuator "
                            "limits, ẏ(0) = ẏ(T)) instead of the paper's")
    group.add_argument("--length", type=float, help=f"step length L [m] (preset {step['length']})")
    group.add_argument("--duration", type=float,
                       help=f"step time T [s] (preset {step['duration']})")
    group.add_argument("--friction", choices=FRICTION_MODELS,
                       help=f"Coulomb friction argument (preset {robot['friction']!r}; 'paper' is "
                            f"sgn(ẏ cos θ) as printed, 'joint' sgn(l̇))")
    group.add_argument("--pinion-radius", type=float,
                       help=f"pinion radius r [m] (preset {robot['pinion_radius']}, not published)")
    group.add_argument("--smoothing", type=float,
                       help=f"friction smoothing ε [m/s] (preset {robot['friction_smoothing']})")


_FIELD_FLAGS = {"Step.length": "--length", "Step.duration": "--duration",
                "Robot.pinion_radius": "--pinion-radius", "Robot.friction_smoothing": "--smoothing"}
"""The parameter behind each problem flag, to name the flag in an error."""


def _preset(args: argparse.Namespace) -> str:
    """The preset file of ``data/`` the command's problem starts from."""
    return "consistent" if getattr(args, "consistent", False) else "paper"


def _study(args: argparse.Namespace):
    """The command's :class:`compare.settings.Study`: its preset read once."""
    from .settings import Study

    return Study.preset(_preset(args))


def _periodic(args: argparse.Namespace, study: Any) -> bool:
    """``ẏ(0) = ẏ(T)``: asked for with ``--periodic``, or part of the study's problem."""
    return bool(getattr(args, "periodic", False) or study.problem.periodic_vertical_velocity)


def _friction_sign(args: argparse.Namespace, study: Any) -> str:
    """``"smooth"`` or ``"exact"``: ``--friction-sign``, else the study's problem's."""
    return getattr(args, "friction_sign", None) or study.problem.friction_sign


def _problem(args: argparse.Namespace, study: Any):
    step_changes = {k: v for k, v in (("length", args.length), ("duration", args.duration))
                    if v is not None}
    robot_changes = {k: v for k, v in (("friction", args.friction),
                                       ("pinion_radius", args.pinion_radius),
                                       ("friction_smoothing", args.smoothing)) if v is not None}
    try:
        return (study.problem.step.replace(**step_changes),
                study.problem.robot.replace(**robot_changes))
    except ValueError as error:
        text = str(error)
        flag = next((f for name, f in _FIELD_FLAGS.items() if text.startswith(name)), None)
        raise CommandError(f"{flag}: {text}" if flag else text) from None


def _check_flags(args: argparse.Namespace) -> None:
    """Range checks of the numeric flags, naming the flag, before any work."""
    from ocp.checks import check_int, check_real, check_seed
    from ocp.parameters import GENERATIONS_RANGE, POPULATION_RANGE

    checks = {
        "tol": lambda v: check_real("--tol", v, 0.0, 1.0, low_open=True, high_open=True),
        "max_rounds": lambda v: check_int("--max-rounds", v, 1, 100),
        "intervals": lambda v: check_int("--intervals", v, 1, 2000),
        "degree": lambda v: check_int("--degree", v, 1, 9),
        "height": lambda v: check_real("--height", v, 0.0, low_open=True, unit="m"),
        "seed": lambda v: check_seed("--seed", v),
        "population": lambda v: check_int("--population", v, *POPULATION_RANGE),
        "generations": lambda v: check_int("--generations", v, *GENERATIONS_RANGE),
    }
    try:
        for name, check in checks.items():
            value = getattr(args, name, None)
            if value is not None:
                check(value)
        for value in getattr(args, "offset", None) or ():
            check_real("--offset", value)
    except ValueError as error:
        raise CommandError(str(error)) from None


def _cost_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cost", choices=("energy", "torque_change"), default="energy",
                        help="minimize J_CE (energy, default) or J_TC (torque_change)")


def _save(out: _OutFile | None, *items: Any, argv: Sequence[str]) -> None:
    if out is None:
        return
    from .store import ResultsFileChanged, save

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResultsFileChanged)
        save(out.path, *items, command=shlex.join([PROGRAM, *argv]),
             unchanged_since=out.fingerprint)
    for warning in caught:
        if issubclass(warning.category, ResultsFileChanged):
            print(f"{PROGRAM}: warning: {warning.message}", file=sys.stderr)
        else:
            warnings.showwarning(warning.message, warning.category, warning.filename,
                                 warning.lineno)
    print(f"wrote {out.path}")


def _print_trajectory(name: str, result: Any) -> None:
    from ocp.trajectory import loopholes

    from .crossval import margins

    samples = result.sample(2001)
    metric = margins(samples, result.robot)
    print(f"{name}: success={result.success}  J_CE={result.energy:.6g} N^2 m^2 s  "
          f"J_TC={result.torque_change:.6g} N^2 m^2/s")
    print(f"  y in [{1e3 * samples['y'].min():.1f}, {1e3 * samples['y'].max():.1f}] mm, ZMP margin "
          f"{1e3 * metric['zmp_margin']:.2f} mm where the ground pushes, flight "
          f"{100 * metric['flight_fraction']:.1f} % of the step, yd(0) - yd(T) = "
          f"{metric['velocity_jump']:+.4f} m/s")
    words = loopholes(result)
    if words:
        print("  LOOPHOLES of the paper's problem: it " + "; it ".join(words)
              + " (a walk the robot could not make; see 'biped solve --consistent')")


def _command_solve(args: argparse.Namespace, argv: Sequence[str]) -> int:
    import ocp

    out = _writable_file(args.out)
    study = _study(args)
    step, robot = _problem(args, study)
    from .progress import solve_progress

    with solve_progress("solve"):
        problem = ocp.Problem(robot, step, args.cost, args.height,
                              periodic_vertical_velocity=_periodic(args, study),
                              friction_sign=_friction_sign(args, study))
        solution = ocp.solve(problem, ocp.DirectCollocation(
            intervals=args.intervals, degree=args.degree, scheme=args.scheme, starts=args.starts))
    if args.tol is not None:
        refinement = ocp.refine_mesh(solution, tolerance=args.tol, max_rounds=args.max_rounds)
        for intervals, error, energy in refinement.history:
            print(f"  mesh {intervals:5d} intervals: estimated state error {error:.3e}, "
                  f"J_CE {energy:.8g}")
        print(f"refinement to {args.tol:g}: {'converged' if refinement.converged else 'NOT converged'}")
        solution = refinement.solution
    print(f"Ipopt: {solution.status} after {solution.iterations} iterations, "
          f"{solution.solve_time:.3f} s (build {solution.build_time:.3f} s), "
          f"{solution.intervals} intervals")
    if solution.friction_sign == "exact":
        print("exact friction: phases of sign " + " ".join(f"{v:+d}" for v in solution.phase_signs)
              + ", switches at " + (", ".join(f"{t:.4f}" for t in solution.switch_times) or "none")
              + " s")
    for rank, optimum in enumerate(solution.local_optima, 1):
        print(f"  start {rank}: {optimum.start:<16} J = {optimum.objective:.6g}  "
              f"{'success' if optimum.success else optimum.status}")
    import numpy as np
    from ocp.solution import dense_tolerance

    print(f"dense constraint check between the imposed points (tolerance {dense_tolerance():g}): "
          + ("every constraint holds" if not solution.violations else "VIOLATED: "
             + ", ".join(f"{k} {v:.3g}" for k, v in solution.violations.items()))
          + f"; max g = {float(np.nanmax(solution.constraint_max)):.3g}")
    if not solution.success:
        print(f"NOT A SUCCESS: {solution.failure}")
    _print_trajectory("collocation", solution)
    _save(out, solution, argv=argv)
    return 0 if solution.success else 1


def _command_ga(args: argparse.Namespace, argv: Sequence[str]) -> int:
    import ga
    import ocp

    out = _writable_file(args.out)
    study = _study(args)
    step, robot = _problem(args, study)
    problem = ocp.Problem(robot, step, args.cost, args.height,
                          periodic_vertical_velocity=_periodic(args, study),
                          friction_sign=_friction_sign(args, study))
    counts = {name: value for name, value in (("population", args.population),
                                              ("generations", args.generations))
              if value is not None}
    result = ga.optimize(problem, study.ga.replace(**counts), seed=args.seed)
    print(f"GA: {result.evaluations} evaluations in {result.wall_time:.3f} s; best within 1 % "
          f"from generation {result.converged_generation()}")
    print("genes: " + ", ".join(f"{k}={v:.5g}" for k, v in result.genes_by_name().items()))
    _print_trajectory("ga", result)
    if result.periodic_vertical_velocity:
        print("note: yd(0) = yd(T) imposed: y(t) is the quartic through the waypoints with a "
              "periodic vertical velocity (the same 8 genes)")
    if result.exact_sign:
        print("note: J_CE with the exact sign sgn(v) of the friction (J_TC with tanh(v / eps))")
    _save(out, result, argv=argv)
    return 0 if result.success else 1


def _command_crossval(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .crossval import STAGES, crossvalidate, summary

    out = _writable_file(args.out)
    study = _study(args)
    step, robot = _problem(args, study)
    with _job_bar(1 + len(STAGES), "crossval", time.perf_counter()) as say:
        report = crossvalidate(step, robot, cost=args.cost, seed=args.seed,
                               intervals=args.intervals, preset=study, progress=say)
    print(summary(report))
    _save(out, report, argv=argv)
    return 0 if report.order_ok else 1


@contextlib.contextmanager
def _job_bar(total: int, description: str, started: float):
    """A progress callback of messages before each job: a tqdm bar on a terminal (the message
    as its postfix), else one timed line per message on standard error."""
    from .progress import message_bar

    with message_bar(total, description) as say:
        yield say or _progress(started)


def _command_reproduce(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .reproduction import (progress_steps, refined_text, reproduce, sensitivity_text,
                               table_text)

    from .settings import Study

    out = _writable_file(args.out)
    figures = writable_folder(args.figures, "--figures")
    study = _study(args)
    step, robot = _problem(args, study)
    started = time.perf_counter()
    consistent = (Study.preset("consistent") if not args.no_consistent and not args.consistent
                  else None)
    options = dict(with_sensitivity=not args.no_sensitivity and not args.consistent,
                   with_crossval=True)
    total = progress_steps(study, consistent=consistent, **options)
    with _job_bar(total, "reproduce", started) as say:
        result = reproduce(step, robot, seed=args.seed, intervals=args.intervals,
                           preset=study, progress=say, with_consistent=consistent or False,
                           **options)
    from .crossval import summary

    parts = [("the paper's problem" if not args.consistent else
              "the physically consistent problem (data/consistent.toml)", result)]
    if result.consistent is not None:
        parts.append(("the physically consistent problem (data/consistent.toml)",
                      result.consistent))
    for title, part in parts:
        print(f"==== {title}")
        print(table_text(part.comparison))
        for report in part.crossval.values():
            print()
            print(summary(report))
        if part.refined is not None:
            print()
            print(refined_text(part.refined))
        print()
    if result.sensitivity is not None:
        print("sensitivity of the two reductions (min CE against TC and against the best "
              "constant height), the paper's problem:")
        print(sensitivity_text(result.sensitivity))
    _save(out, result, argv=argv)
    from .figures import make_figures

    for path in make_figures(result, figures):
        print(f"wrote {path}")
    print(f"done in {time.perf_counter() - started:.1f} s")
    return 0


def _command_calibrate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped calibrate``: the calibration study of the unpublished values (issue 13)."""
    from ocp.checks import check_int

    from .calibration import calibrate, table_text
    from .calibration.store import is_calibration_file, load_calibration
    from .progress import evaluation_bar
    from .workers import check_scheduler, check_workers, open_executor

    try:
        check_int("--budget", args.budget, 1, 100_000)
        check_workers(args.workers)
        check_scheduler(args.scheduler)
    except ValueError as error:
        raise CommandError(str(error).replace("scheduler must", "--scheduler must", 1)
                           .replace("workers must", "--workers must", 1)) from None
    out = _writable_file(args.out)
    figures = writable_folder(args.figures, "--figures") if args.figures else None
    done = (load_calibration(out.path).evaluations
            if out.path.exists() and is_calibration_file(out.path) else 0)
    if out.path.exists() and not done and not is_calibration_file(out.path):
        raise CommandError(f"--out {args.out!r} exists and is not a calibration file: "
                           f"give a new file or a study to resume")
    started = time.perf_counter()
    with evaluation_bar(args.budget, "calibrate", initial=min(done, args.budget)) as advance, \
            open_executor(args.workers, args.scheduler) as executor:
        study = calibrate(args.budget, seed=args.seed, executor=executor, out=out.path,
                          preset=_study(args), progress=advance or False)
    print(table_text(study))
    print(f"{study.evaluations} evaluations; {study.wall_time:.1f} s evaluating in all runs of "
          f"this study, {time.perf_counter() - started:.1f} s this run")
    print(f"wrote {out.path}")
    if figures is not None:
        from .calibration.figures import make_calibration_figures

        for path in make_calibration_figures(study, figures):
            print(f"wrote {path}")
    return 0


def _show_calibration(path: str) -> int:
    """``biped show`` of a calibration file: the observables table of its best set."""
    from .calibration import table_text
    from .calibration.store import load_calibration

    study = load_calibration(path)
    shown = {k: v for k, v in study.settings.items()
             if k not in ("ranges", "choices", "observables")}   # the data files' content
    print(f"{path}: calibration study, {study.evaluations} of {study.settings['budget']} "
          f"evaluations, {study.wall_time:.1f} s evaluating; settings {shown}")
    print(table_text(study))
    return 0


def _command_show(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .calibration.store import is_calibration_file
    from .library import is_library, load_library
    from .reproduction import sensitivity_text, table_text
    from .store import load

    if is_calibration_file(args.file):
        return _show_calibration(args.file)

    if is_library(args.file):
        _show_library(args.file, load_library(args.file))
        return 0
    results = load(args.file)
    attributes = results.attributes
    print(f"{args.file}: created {attributes.get('created')}, prismatic-biped "
          f"{attributes.get('package_version')}, casadi {attributes.get('casadi_version')}")
    print(f"command: {attributes.get('command')}")
    print(f"step: L = {results.step.length:g} m, T = {results.step.duration:g} s; robot: "
          f"friction {results.robot.friction!r}, r = {results.robot.pinion_radius:g} m, "
          f"eps = {results.robot.friction_smoothing:g} m/s")
    if results.comparison is not None:
        print(table_text(results.comparison))
    else:
        print(f"{'run':<28} {'success':>8} {'J_CE':>10} {'J_TC':>10}   (N^2 m^2 s, N^2 m^2/s)")
        for (method, name), run in sorted(results.runs.items()):
            print(f"{method + '/' + name:<28} {str(run.success):>8} {run.energy:10.5f} "
                  f"{run.torque_change:10.4g}")
    _show_checks(results)
    if results.sensitivity is not None:
        print(sensitivity_text(results.sensitivity))
    if results.consistent is not None:
        print("\nthe physically consistent problem (consistent/):")
        print(table_text(results.consistent.comparison))
        _show_checks(results.consistent)
    return 0


def _show_checks(part: Any) -> None:
    """The cross-validation lines and the refined GA rows of a results file or its part."""
    from .reproduction import refined_text

    for cost, report in part.crossval.items():
        print(f"crossval {cost}: " + report.message + _cmaes_note(report))
    if part.refined is not None:
        print(refined_text(part.refined))


def _cmaes_note(report: CrossValidation) -> str:
    """``; CMA-ES J ... (N evaluations)`` for a cross-validation that has its CMA-ES run."""
    if report.cmaes is None:                           # files written before CMA-ES was added
        return ""
    return (f"; CMA-ES J {report.values['cmaes']:.5g} at the GA's budget "
            f"({report.cmaes.evaluations} evaluations)")


def _show_library(path: str, library: Any) -> None:
    from .library import FAILED, SOLVED

    settings = library.settings
    print(f"{path}: gait library, preset {settings.name!r}, {settings.intervals} intervals "
          f"(degree {settings.degree}), {library.lengths.size} lengths "
          f"{library.lengths[0]:g}-{library.lengths[-1]:g} m x {library.durations.size} "
          f"durations {library.durations[0]:g}-{library.durations[-1]:g} s, "
          f"{library.wall_time:.1f} s of sweeping")
    for cost, sweep in library.sweeps.items():
        counts = library.counts()[cost]
        print(f"\n{cost}: {counts[SOLVED]} solved, {counts[FAILED]} failed, {counts['missing']} "
              f"not yet solved (resume with the same 'biped library' command)")
        values = sweep.metric(cost)
        status = sweep.status()
        unit = "N^2 m^2 s" if cost == "energy" else "N^2 m^2/s"
        print(f"J_{'CE' if cost == 'energy' else 'TC'} [{unit}], rows L [m], columns T [s]:")
        corner = "L \\ T"
        print(f"{corner:>7} " + " ".join(f"{t:>9.3g}" for t in library.durations))
        for i, length in enumerate(library.lengths):
            cells = [f"{values[i, j]:9.4g}" if status[i, j] == SOLVED else
                     f"{'FAILED' if status[i, j] == FAILED else '-':>9}"
                     for j in range(library.durations.size)]
            print(f"{length:7.3g} " + " ".join(cells))
        reasons = sorted({p.message for p in sweep.points.values() if p.status == FAILED})
        for reason in reasons:
            print(f"  failed: {reason}")


MAX_GRID_POINTS = 10_000
"""Most points per cost a ``biped library`` sweeps without ``--yes`` (the Python API
:func:`compare.library.sweep` has no such cap)."""


def _axis_count(text: str) -> int | None:
    """COUNT of a ``START:STOP:COUNT`` flag value; ``None`` when it has none (the grid check
    names that)."""
    parts = text.split(":")
    try:
        return int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        return None


def _check_grid_size(lengths: str, durations: str, confirmed: bool) -> None:
    """Refuse a grid of more than :data:`MAX_GRID_POINTS` points per cost unless ``--yes`` is
    given, before the grid is built."""
    counts = (_axis_count(lengths), _axis_count(durations))
    if confirmed or None in counts or counts[0] * counts[1] <= MAX_GRID_POINTS:
        return
    raise CommandError(f"the grid --lengths {lengths} x --durations {durations} has "
                       f"{counts[0] * counts[1]:,} points per cost ({counts[0]} x {counts[1]}), "
                       f"more than {MAX_GRID_POINTS:,}: pass --yes to sweep it")


def _command_library(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from .library import FAILED, SOLVED, Settings, check_grid, sweep
    from .progress import count_bar
    from .workers import check_scheduler, check_workers, open_executor

    out = _writable_file(args.out)
    figures = writable_folder(args.figures, "--figures") if args.figures else None
    study = _study(args)
    robot = study.problem.robot
    _check_grid_size(args.lengths, args.durations, args.yes)
    try:
        lengths, durations = check_grid(args.lengths, args.durations, robot,
                                        ("--lengths", "--durations"))
        check_workers(args.workers)
    except ValueError as error:
        text = str(error)
        raise CommandError(text.replace("workers must", "--workers must", 1)) from None
    try:
        check_scheduler(args.scheduler)
    except ValueError as error:
        raise CommandError(str(error).replace("scheduler must", "--scheduler must", 1)) from None
    costs = (("energy", "torque_change") if args.cost == "both" else (args.cost,)) \
        if args.cost else (("energy",) if args.consistent else ("energy", "torque_change"))
    settings = Settings.of(study, intervals=args.intervals)
    total = lengths.size * durations.size * len(costs)
    started = time.perf_counter()
    # a tqdm bar on a terminal, plain lines in a log
    with count_bar("library", lines=True) as show, \
            open_executor(args.workers, args.scheduler, jobs=total) as executor:
        library = sweep(lengths, durations, costs, robot=robot, settings=settings,
                        executor=executor, out=out.path, progress=show,
                        command=shlex.join([PROGRAM, *argv]))
    failed = 0
    for cost, counts in library.counts().items():
        failed += counts[FAILED]
        print(f"{cost}: {counts[SOLVED]} solved, {counts[FAILED]} failed of {total // len(costs)}")
    print(f"wrote {out.path} ({time.perf_counter() - started:.1f} s)")
    if figures is not None:
        from .library.figures import library_figures

        for path in library_figures(library, figures):
            print(f"wrote {path}")
    return 1 if failed else 0


_SEED_HELP = "seed of the GA's random generator: same seed, same run (default 0)"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``biped`` and its subcommands."""
    parser = _Parser(prog=PROGRAM, description="Optimal walking of a prismatic-joint biped "
                     "(Capi et al. 2002): the paper's GA and direct collocation on one model.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    solve = sub.add_parser("solve", help="one step by direct collocation and Ipopt")
    _cost_arguments(solve)
    solve.add_argument("--height", type=float, help="constant height y ≡ H [m]")
    solve.add_argument("--intervals", type=int, default=40, help="mesh intervals (default 40)")
    solve.add_argument("--degree", type=int, default=3,
                       help="collocation points per interval (default 3)")
    solve.add_argument("--scheme", choices=("legendre", "radau"), default="legendre",
                       help="collocation points: Gauss-Legendre (default) or Radau")
    solve.add_argument("--periodic", action="store_true", help="impose ẏ(0) = ẏ(T)")
    solve.add_argument("--friction-sign", choices=("smooth", "exact"),
                       help="tanh(v/eps), or phases of exact sign with free switch times "
                            "(default: the preset's; exact with --consistent)")
    solve.add_argument("--starts", type=int, default=1,
                       help="solve from this many starts (spread constant heights) and keep the "
                            "best (default 1)")
    solve.add_argument("--tol", type=float,
                       help="refine the mesh until the estimated relative state error is below TOL")
    solve.add_argument("--max-rounds", type=int, default=6, help="refinement rounds (default 6)")
    solve.add_argument("--out", help="write the solution to this HDF5 file")
    _problem_arguments(solve)
    solve.set_defaults(handler=_command_solve)

    genetic = sub.add_parser("ga", help="the paper's genetic algorithm (GAOT, Table 1)")
    _cost_arguments(genetic)
    genetic.add_argument("--height", type=float, help="constant height y ≡ H [m]")
    genetic.add_argument("--seed", type=int, default=0, help=_SEED_HELP)
    genetic.add_argument("--population", type=int, help="population size (default: [ga] of the "
                         "preset)")
    genetic.add_argument("--generations", type=int, help="generations (default: [ga] of the "
                         "preset)")
    genetic.add_argument("--out", help="write the result to this HDF5 file")
    _problem_arguments(genetic)
    genetic.set_defaults(handler=_command_ga)

    crossval = sub.add_parser("crossval", help="check the GA's optimum against gradient-based ones")
    _cost_arguments(crossval)
    crossval.add_argument("--seed", type=int, default=0, help=_SEED_HELP)
    crossval.add_argument("--intervals", type=int, default=40,
                          help="mesh intervals of the collocation solves (default 40)")
    crossval.add_argument("--out", help="write the report to this HDF5 file")
    _problem_arguments(crossval)
    crossval.set_defaults(handler=_command_crossval)

    reproduce = sub.add_parser("reproduce", help="the paper's comparison by both methods, "
                               "cross-validation, sensitivity, HDF5 and figures (the main job)")
    reproduce.add_argument("--out", default="results.h5", help="HDF5 file (default results.h5)")
    reproduce.add_argument("--figures", default="figures", help="PNG folder (default figures)")
    reproduce.add_argument("--seed", type=int, default=0, help=_SEED_HELP)
    reproduce.add_argument("--intervals", type=int, default=40,
                           help="mesh intervals of the collocation solves (default 40)")
    reproduce.add_argument("--no-sensitivity", action="store_true",
                           help="skip the sensitivity study")
    reproduce.add_argument("--no-consistent", action="store_true",
                           help="skip the comparison on the physically consistent problem")
    _problem_arguments(reproduce)
    reproduce.set_defaults(handler=_command_reproduce)

    calibration = sub.add_parser("calibrate", help="search the unpublished values for the set "
                                 "closest to the paper's observables (data/calibration.toml)")
    calibration.add_argument("--budget", type=int, default=160,
                             help="evaluations, each 8 GA runs per seed (default 160)")
    calibration.add_argument("--workers", type=int, default=1,
                             help="worker processes (default 1: in this process)")
    calibration.add_argument("--scheduler", help="a Dask scheduler's address tcp://HOST:PORT, or "
                             "'local' for a LocalCluster of --workers processes")
    calibration.add_argument("--seed", type=int, default=0, help="seed of the search")
    calibration.add_argument("--out", required=True,
                             help="HDF5 file; an unfinished study in it is resumed")
    calibration.add_argument("--figures", help="write calibration.png into this folder")
    calibration.set_defaults(handler=_command_calibrate)
    library = sub.add_parser("library", help="optimal steps over a grid of step lengths and "
                             "durations (warm-started sweep, resumable; the lookup's table)")
    library.add_argument("--lengths", default="0.02:0.12:11", metavar="START:STOP:COUNT",
                         help="step lengths L [m] (default 0.02:0.12:11)")
    library.add_argument("--durations", default="0.4:1.2:9", metavar="START:STOP:COUNT",
                         help="step durations T [s] (default 0.4:1.2:9)")
    library.add_argument("--cost", choices=("energy", "torque_change", "both"),
                         help="which optima (default both; energy with --consistent, where "
                              "minimum TC is degenerate)")
    library.add_argument("--intervals", type=int, default=40, help="mesh intervals (default 40)")
    library.add_argument("--workers", type=int, default=1,
                         help="local worker processes, or Dask workers with --scheduler local")
    library.add_argument("--scheduler", help="a Dask scheduler tcp://HOST:PORT, or 'local' for "
                         "a LocalCluster of --workers (needs the [distributed] extra)")
    library.add_argument("--out", required=True,
                         help="HDF5 file; an existing library of the same grid is resumed")
    library.add_argument("--figures", help="also write the library's PNG figures here")
    library.add_argument("--consistent", action="store_true",
                         help="the physically consistent problem (exact friction; slower)")
    library.add_argument("--yes", action="store_true",
                         help=f"sweep a grid of more than {MAX_GRID_POINTS:,} points per cost "
                              f"(refused without it; compare.library.sweep in Python has no "
                              f"such cap)")
    library.set_defaults(handler=_command_library)

    show = sub.add_parser("show", help="the summary table of a results file")
    show.add_argument("file", help="a results, gait library or calibration file (HDF5)")
    show.set_defaults(handler=_command_show)

    simulate = sub.add_parser("simulate", help="track the trajectories of a results file with "
                              "the paper's ZMP controller")
    simulate.add_argument("file", help="a results file with runs (HDF5); the runs of its "
                          "consistent part are simulated too, with their own robot")
    simulate.add_argument("--run", help="one run, as METHOD/NAME (e.g. collocation/energy) in "
                          "each problem of the file, or consistent/METHOD/NAME")
    simulate.add_argument("--figure", metavar="PATH.png",
                          help="also write tracking error and ZMP against the sole over time "
                               "(PNG)")
    simulate.add_argument("--feed-forward", action="store_true",
                          help="add the reference acceleration (off: the paper's law)")
    simulate.add_argument("--offset", type=float, nargs=4, metavar=("DX", "DY", "DXD", "DYD"),
                          help="perturbed start [m, m, m/s, m/s]")
    simulate.set_defaults(handler=command_simulate)
    return parser


LIBRARIES = ("numpy", "casadi", "h5py", "ocp", "ga", "compare.crossval", "compare.reproduction",
             "compare.store")
"""Imported by :func:`main` before the command runs, with Ctrl-C deferred (:func:`_deferred`)."""


@contextlib.contextmanager
def _deferred() -> Iterator[None]:
    """Record a SIGINT inside the block and raise ``KeyboardInterrupt`` when the block ends.

    An interrupt inside an extension module's import can leave it half-initialised, turn into
    another error (``RuntimeError: Error calling __set_name__``) or mark the interpreter so that
    it kills itself with SIGINT at exit: the imports run to their end, then the interrupt acts.
    """
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield
        return
    arrived: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: arrived.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if arrived:
        raise KeyboardInterrupt


def _caused_by_interrupt(error: BaseException) -> bool:
    """``error`` is a Ctrl-C that Python or CasADi wrapped in another exception."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


RANGE_FLAGS = ("--lengths", "--durations")
"""Flags whose value is ``START:STOP:COUNT``, whose START may be negative."""


def _joined_ranges(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--lengths -0.02:0.12:3`` written ``--lengths=-0.02:0.12:3``: argparse
    takes a value that begins with ``-`` and is not a plain number for an option."""
    joined: list[str] = []
    for word in argv:
        if joined and joined[-1] in RANGE_FLAGS and word[:1] == "-" and ":" in word:
            joined[-1] = f"{joined[-1]}={word}"
        else:
            joined.append(word)
    return joined


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``biped``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(_joined_ranges(argv))
        with _deferred():                       # Ctrl-C during the imports acts after them
            for library in LIBRARIES:
                importlib.import_module(library)
        from ocp.interrupts import raise_if_interrupted, recording_interrupts

        with recording_interrupts():  # a Ctrl-C that CasADi swallowed still ends the command
            _check_flags(args)
            status = int(args.handler(args, argv))
            raise_if_interrupted()
            return status
    except BrokenPipeError:  # the reader went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except CommandError as error:
        print(f"{PROGRAM}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROGRAM}: interrupted", file=sys.stderr)
        return 130
    except Exception as error:
        if _caused_by_interrupt(error):
            print(f"{PROGRAM}: interrupted", file=sys.stderr)
            return 130
        from .workers import MissingExtra

        # bad values, missing or unwritable files, an optional extra not installed
        if isinstance(error, (ValueError, OSError, MissingExtra)):
            print(f"{PROGRAM}: error: {error}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
