"""The ``biped`` commands of the two studies that write as they go: ``calibrate`` and ``library``."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence

from ..atomic import writable_folder
from .common import PROGRAM, out_file, study_of
from .errors import CommandError

def command_calibrate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped calibrate``: the calibration study of the unpublished values."""
    from ocp.checks import check_int

    from ..calibration import calibrate, table_text
    from ..calibration.store import is_calibration_file, load_calibration
    from ..progress import update_bar
    from ..workers import check_scheduler, check_workers, open_executor

    try:
        check_int("--budget", args.budget, 1, 100_000)
        check_workers(args.workers)
        check_scheduler(args.scheduler)
    except ValueError as error:
        raise CommandError(str(error).replace("scheduler must", "--scheduler must", 1)
                           .replace("workers must", "--workers must", 1)) from None
    out = out_file(args.out, args.force)   # --out is required
    figures = writable_folder(args.figures, "--figures") if args.figures else None
    stored = (load_calibration(out.path)
              if out.path.exists() and is_calibration_file(out.path) else None)
    done = stored.evaluations if stored is not None else 0
    if stored is not None and int(stored.settings["budget"]) < args.budget:
        print(f"extending the study of budget {stored.settings['budget']} in {out.path} to "
              f"{args.budget}: its design of {stored.settings['design_size']} sets is kept, "
              f"CMA-ES goes on", file=sys.stderr)
    if out.path.exists() and not done and not is_calibration_file(out.path) and not args.force:
        raise CommandError(f"--out {args.out!r} exists and is not a calibration file: "
                           f"give a new file or a study to resume (or --force to replace it)")
    started = time.perf_counter()
    with update_bar("calibrate", unit="ev", best="distance") as advance, \
            open_executor(args.workers, args.scheduler) as executor:
        study = calibrate(args.budget, seed=args.seed, executor=executor, out=out.path,
                          study=study_of(args), progress=advance or False,
                          overwrite=args.force)
    print(table_text(study))
    print(f"{study.evaluations} evaluations; {study.wall_time:.1f} s evaluating in all runs of "
          f"this study, {time.perf_counter() - started:.1f} s this run")
    print(f"wrote {out.path}")
    if figures is not None:
        from ..figures.calibration import make_calibration_figures

        for path in make_calibration_figures(study, figures):
            print(f"wrote {path}")
    return 0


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
    rows, columns = _axis_count(lengths), _axis_count(durations)
    if confirmed or rows is None or columns is None or rows * columns <= MAX_GRID_POINTS:
        return
    raise CommandError(f"the grid --lengths {lengths} x --durations {durations} has "
                       f"{rows * columns:,} points per cost ({rows} x {columns}), "
                       f"more than {MAX_GRID_POINTS:,}: pass --yes to sweep it")


def command_library(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """``biped library``: the gait library's sweep over a grid of steps (resumable)."""
    from ..library import FAILED, SOLVED, Settings, check_grid, sweep
    from ..progress import update_bar
    from ..workers import check_scheduler, check_workers, open_executor

    out = out_file(args.out, args.force)   # --out is required
    figures = writable_folder(args.figures, "--figures") if args.figures else None
    study = study_of(args)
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
    with update_bar("library", lines=True, unit="pt", failures=True) as show, \
            open_executor(args.workers, args.scheduler, jobs=total) as executor:
        library = sweep(lengths, durations, costs, settings=settings,
                        executor=executor, out=out.path, progress=show,
                        command=shlex.join([PROGRAM, *argv]), overwrite=args.force)
    failed = 0
    for cost, counts in library.counts().items():
        failed += counts[FAILED]
        print(f"{cost}: {counts[SOLVED]} solved, {counts[FAILED]} failed of {total // len(costs)}")
    print(f"wrote {out.path} ({time.perf_counter() - started:.1f} s)")
    if figures is not None:
        from ..figures.library import library_figures

        for path in library_figures(library, figures):
            print(f"wrote {path}")
    return 1 if failed else 0
