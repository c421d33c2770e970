"""``biped show``: the summary of a results, gait library or calibration file."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:                     # imported lazily where used: the command starts fast
    from ..crossval import CrossValidation


def _show_calibration(path: str) -> int:
    """``biped show`` of a calibration file: the observables table of its best set."""
    from ..calibration import table_text
    from ..calibration.store import load_calibration

    study = load_calibration(path)
    shown = {k: v for k, v in study.settings.items()
             if k not in ("ranges", "choices", "observables")}   # the data files' content
    print(f"{path}: calibration study, {study.evaluations} of {study.settings['budget']} "
          f"evaluations, {study.wall_time:.1f} s evaluating; settings {shown}")
    print(table_text(study))
    return 0


def command_show(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped show``: the summary of a results, gait library or calibration file."""
    from ..calibration.store import is_calibration_file
    from ..library import is_library, load_library
    from ..tables import sensitivity_text, table_text
    from ..store import load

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
    _show_friction(results.runs)
    if results.sensitivity is not None:
        print(sensitivity_text(results.sensitivity))
    if results.consistent is not None:
        print("\nthe physically consistent problem (consistent/):")
        print(table_text(results.consistent.comparison))
        _show_checks(results.consistent)
        _show_friction(results.consistent.runs)
    return 0


def _show_friction(runs: dict[tuple[str, str], Any]) -> None:
    """The friction law of the collocation runs, what friction at rest saves of each run's
    ``J_CE`` (:func:`ocp.resting.resting_share`), and each run's local optima."""
    import ocp
    from ocp.resting import resting_share

    solutions = {name: run for (method, name), run in sorted(runs.items())
                 if method == "collocation"}
    if not solutions:
        return
    laws = {ocp.problem.friction_law(run.robot, run.friction_sign) for run in solutions.values()}
    print("friction: " + "; ".join(sorted(laws)))
    print(f"{'collocation run':<22} {'at rest':>8} {'J_CE':>10} {'J_CE no friction at rest':>25} "
          f"{'saved':>7}")
    for name, run in solutions.items():
        share = resting_share(run)
        saved = f"{100 * share.share:6.1f} %" if share.rest_fraction > 0 else "      -"
        print(f"{name:<22} {100 * share.rest_fraction:6.1f} % {share.energy:10.6f} "
              f"{share.energy_without_rest_friction:25.6f} {saved:>7}")
        for optimum in run.local_optima:
            outcome = "success" if optimum.success else optimum.status
            print(f"  local optimum from {optimum.start}: J {optimum.objective:.6g}, J_CE "
                  f"{optimum.energy:.6g} ({outcome})")


def _show_checks(part: Any) -> None:
    """The cross-validation lines and the refined GA rows of a results file or its part."""
    from ..tables import refined_text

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
    from ..library import FAILED, SOLVED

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
