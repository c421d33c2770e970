"""The ``biped`` commands of single problems: ``solve``, ``ga``, ``crossval`` and ``reproduce``.

Each loads the command's study once (:func:`compare.cli.common.study_of`) and hands its
objects down."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from ..atomic import writable_folder
from .common import (PROGRAM, checked_workers, job_bar, print_trajectory, problem_of,
                             save_results, step_and_robot, study_of, writable_file)


def command_solve(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped solve``: one step by direct collocation (and, with ``--tol``, mesh refinement)."""
    import ocp

    out = writable_file(args.out, args.force)
    _, problem = problem_of(args)
    from ..progress import solve_progress

    with solve_progress("solve"):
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
        print("exact friction: phases of sign "
              + " ".join(f"{v:+d}" if v else "0 (stuck)" for v in solution.phase_signs)
              + ", switches at " + (", ".join(f"{t:.4f}" for t in solution.switch_times) or "none")
              + " s")
    for rank, optimum in enumerate(solution.local_optima, 1):
        print(f"  start {rank}: {optimum.start:<16} J = {optimum.objective:.6g}  "
              f"{'success' if optimum.success else optimum.status}")
    import numpy as np
    from ocp.solution import dense_tolerance

    assert solution.constraint_max is not None   # ocp.solve's dense check always fills it
    print(f"dense constraint check between the imposed points (tolerance {dense_tolerance():g}): "
          + ("every constraint holds" if not solution.violations else "VIOLATED: "
             + ", ".join(f"{k} {v:.3g}" for k, v in solution.violations.items()))
          + f"; max g = {float(np.nanmax(solution.constraint_max)):.3g}")
    if not solution.success:
        print(f"NOT A SUCCESS: {solution.failure}")
    print_trajectory("collocation", solution)
    save_results(out, solution, argv=argv)
    return 0 if solution.success else 1


def command_ga(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped ga``: one step by the paper's GA with the study's settings."""
    import ga

    out = writable_file(args.out, args.force)
    study, problem = problem_of(args)
    counts = {name: value for name, value in (("population", args.population),
                                              ("generations", args.generations))
              if value is not None}
    result = ga.optimize(problem, study.ga.replace(**counts), seed=args.seed)
    print(f"GA: {result.evaluations} evaluations in {result.wall_time:.3f} s; best within 1 % "
          f"from generation {result.converged_generation()}")
    print("genes: " + ", ".join(f"{k}={v:.5g}" for k, v in result.genes_by_name().items()))
    print_trajectory("ga", result)
    if result.periodic_vertical_velocity:
        print("note: yd(0) = yd(T) imposed: y(t) is the quartic through the waypoints with a "
              "periodic vertical velocity (the same 8 genes)")
    if result.exact_sign:
        print("note: J_CE with the exact sign sgn(v) of the friction (J_TC with tanh(v / eps))")
    save_results(out, result, argv=argv)
    return 0 if result.success else 1


def command_crossval(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped crossval``: the GA's optimum checked against gradient-based ones."""
    from ..crossval import crossvalidate, reference_method, summary

    out = writable_file(args.out, args.force)
    study = study_of(args)
    step, robot = step_and_robot(args, study)
    study = study.with_problem(step=step, robot=robot)
    with job_bar("crossval", time.perf_counter()) as say:
        report = crossvalidate(study, args.cost, seed=args.seed,
                               method=reference_method(study, args.intervals), progress=say)
    print(summary(report))
    save_results(out, report, argv=argv)
    return 0 if report.order_ok else 1


def command_reproduce(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped reproduce``: the comparison, cross-validation, sensitivity, file and figures."""
    from ..reproduction import reproduce
    from ..settings import Study
    from ..tables import refined_text, sensitivity_text, table_text
    from ..workers import open_executor

    out = writable_file(args.out, args.force)
    figures = writable_folder(args.figures, "--figures")
    study = study_of(args)
    step, robot = step_and_robot(args, study)
    study = study.with_problem(step=step, robot=robot)
    workers = checked_workers(args.workers)
    started = time.perf_counter()
    consistent = (Study.preset("consistent") if not args.no_consistent and not args.consistent
                  else None)
    with job_bar("reproduce", started) as say, open_executor(workers) as executor:
        result = reproduce(study, seed=args.seed, intervals=args.intervals,
                           with_sensitivity=not args.no_sensitivity and not args.consistent,
                           consistent=consistent, executor=executor, progress=say)
    from ..crossval import summary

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
    save_results(out, result, argv=argv)
    from ..figures import make_figures

    for path in make_figures(result, figures):
        print(f"wrote {path}")
    print(f"done in {time.perf_counter() - started:.1f} s")
    failed = [f"{title}, {cost}" for title, part in parts
              for cost, report in part.crossval.items() if not report.order_ok]
    if failed:
        print(f"{PROGRAM}: the cross-validation's order fails ({'; '.join(failed)}): exit 1",
              file=sys.stderr)
        return 1
    return 0
