"""What the ``biped`` commands share: the study a command's preset loads into (once), its
problem with the command's flags, the flags' checks, the results file written at the end, the
progress lines and the printout of one trajectory."""

from __future__ import annotations

import argparse
import contextlib
import shlex
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..atomic import can_write_in, is_read_only
from .errors import CommandError

if TYPE_CHECKING:                     # imported lazily where used: the command starts fast
    from ocp import FrictionSign

PROGRAM = "biped"


def timed_lines(started: float):
    """A progress callback (:data:`compare.progress.Progress`) that prints each update's
    message on standard error with the time since ``started`` [s]."""
    def say(update: Any) -> None:
        if update.message:
            print(f"[{time.perf_counter() - started:6.1f} s] {update.message}", file=sys.stderr,
                  flush=True)
    return say


@dataclass(frozen=True)
class OutFile:
    """A results file to write at the end of a command, what it was when the command began,
    and whether ``--force`` lets it replace a file this tool did not write."""

    path: Path
    fingerprint: Any
    force: bool = False


FORCE_HELP = ("replace an existing --out that this tool did not write (a regular file; a link, "
              "a folder, a FIFO or a device is never replaced)")
"""The help of every command's ``--force``."""


def writable_file(value: str | None, force: bool = False,
                  owned: Any = None) -> OutFile | None:
    """:func:`out_file` of an optional ``--out``: ``None`` when it is not given."""
    return None if value is None else out_file(value, force, owned)


def out_file(value: str, force: bool = False, owned: Any = None) -> OutFile:
    """Fail before any work when a results file cannot be written, or would replace what this
    tool did not write (without ``force``: :func:`compare.atomic.check_replaceable`; ``owned``
    tells this tool's files, default :func:`compare.store.written_by_us`)."""
    from ..atomic import NotOursToReplace, check_replaceable
    from ..store import fingerprint, written_by_us

    path = Path(value)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        check_replaceable(path, owned or written_by_us, overwrite=force, name="--out",
                          force="--force")
    except NotOursToReplace as error:
        raise CommandError(str(error)) from None
    if not folder.is_dir():
        raise CommandError(f"--out {value!r}: folder {str(folder)!r} does not exist")
    if not can_write_in(folder):
        raise CommandError(f"--out {value!r}: not writable (folder {str(folder)!r})")
    if is_read_only(path):
        raise CommandError(f"--out {value!r}: the file is read-only")
    return OutFile(path, fingerprint(path), force)


def run_parts(results: Any) -> list[tuple[str, str, dict[tuple[str, str], Any]]]:
    """``(title, group, runs)`` of each part of a results file that holds runs: its own
    (``""``, ``"runs/"``), then its consistent part's (``"the physically consistent problem"``,
    ``"consistent/"``)."""
    parts = [("", "runs/", results.runs)]
    if results.consistent is not None and results.consistent.runs:
        parts.append(("the physically consistent problem", "consistent/",
                      results.consistent.runs))
    return [part for part in parts if part[2]]


def run_choices(parts: list[tuple[str, str, dict[tuple[str, str], Any]]]) -> str:
    """How ``--run`` names every run of ``parts``: ``METHOD/NAME``, ``consistent/METHOD/NAME``."""
    return ", ".join(f"{'' if group == 'runs/' else group}{method}/{name}"
                     for _, group, runs in parts for method, name in sorted(runs))


def chosen_runs(results: Any, run: str | None, file: str
                ) -> list[tuple[str, str, dict[tuple[str, str], Any]]]:
    """:func:`run_parts` with only the run ``--run`` names: ``METHOD/NAME`` in every part that
    holds it, ``consistent/METHOD/NAME`` in the consistent part only; every run without
    ``run``. A :class:`CommandError` naming the choices when no part holds it."""
    parts = run_parts(results)
    if run is None:
        return parts
    where, _, key = run.partition("/") if run.startswith("consistent/") else ("", "", run)
    method, _, name = key.partition("/")
    chosen = [(title, group, {(method, name): runs[method, name]})
              for title, group, runs in parts
              if (method, name) in runs and (not where or group == "consistent/")]
    if not chosen:
        raise CommandError(f"--run {run!r} is not in {file}: choose from {run_choices(parts)}")
    return chosen


def wrapped(first: str, rest: str, text: str, width: int = 110) -> list[str]:
    """``text`` wrapped to ``width``, the first line after ``first``, the others after ``rest``."""
    import textwrap

    return textwrap.wrap(text, width, initial_indent=first, subsequent_indent=rest)


def robot_text(robots: set[Any]) -> str:
    """The robot of a table, as its differences from the paper's (``data/paper.toml``)."""
    import dataclasses

    from ocp.parameters import Robot

    if len(robots) != 1:
        return f"each run its own robot ({len(robots)} different)"
    robot, paper = next(iter(robots)), Robot.paper()
    changes = []
    for spec in dataclasses.fields(robot):
        value = getattr(robot, spec.name)
        if value != getattr(paper, spec.name):
            unit = spec.metadata.get("unit", "1")
            text = repr(value) if isinstance(value, str) else f"{value:g}"
            changes.append(f"{spec.name} = {text}{'' if unit == '1' else ' ' + unit}")
    if not changes:
        return "the paper's robot of data/paper.toml"
    source = " of data/consistent.toml" if robot == Robot.consistent() else ""
    return f"its own robot{source}: the paper's but " + ", ".join(changes)


def problem_title(robots: set[Any]) -> str:
    from ocp.parameters import Robot

    if robots == {Robot.paper()}:
        return "the paper's problem"
    if robots == {Robot.consistent()}:
        return "the physically consistent problem"
    return "the file's problem"


def figure_file(value: str | None) -> Path | None:
    """Fail before any work when ``--figure`` cannot be written as a PNG."""
    if value is None:
        return None
    path = Path(value)
    folder = path.parent if str(path.parent) else Path(".")
    if path.suffix.lower() != ".png":
        raise CommandError(f"--figure {value!r}: the figure is a PNG, name it NAME.png")
    if path.is_dir():
        raise CommandError(f"--figure {value!r} is a folder, not a file")
    if not folder.is_dir():
        raise CommandError(f"--figure {value!r}: folder {str(folder)!r} does not exist")
    if not can_write_in(folder) or is_read_only(path):
        raise CommandError(f"--figure {value!r}: not writable")
    return path


def part_heading(title: str, where: str, runs: dict[tuple[str, str], Any],
                 columns: Sequence[tuple[str, int, str]]) -> list[str]:
    """The lines above one table of a results file's walks: a blank line, the problem's
    ``title`` (or the one its runs' robots give, :func:`problem_title`) with ``where`` in the
    file, its steps and its robot, then the ``columns``' titles (the first two to the left)."""
    robots = {run.robot for run in runs.values()}
    steps = "; ".join(f"step L = {length:g} m, T = {duration:g} s" for length, duration
                      in sorted({(run.step.length, run.step.duration) for run in runs.values()}))
    lines = ["", *wrapped("", "  ", f"{title or problem_title(robots)} ({where}; {steps}; "
                                    f"{robot_text(robots)}):")]
    lines.append(" ".join(f"{name:<{width}}" if k < 2 else f"{name:>{width}}"
                          for k, (name, width, _) in enumerate(columns)))
    return lines


def results_with_walks(file: str, purpose: str) -> Any:
    """The results file ``file`` loaded, or a :class:`CommandError` when it is a library, a
    calibration study or a results file without runs: it holds no walks to ``purpose``."""
    from ..calibration.store import is_calibration_file
    from ..library import is_library
    from ..store import load

    kind = ("a calibration study" if is_calibration_file(file) else
            "a gait library" if is_library(file) else None)
    results = load(file) if kind is None else None
    if results is None or not (results.runs
                               or (results.consistent and results.consistent.runs)):
        raise CommandError(f"{file} is {kind or 'a results file without runs'}: it holds no "
                           f"walks to {purpose} (see 'biped show {file}')")
    return results


FIELD_FLAGS = {"Step.length": "--length", "Step.duration": "--duration",
               "Robot.pinion_radius": "--pinion-radius", "Robot.friction_smoothing": "--smoothing"}
"""The parameter behind each problem flag, to name the flag in an error."""


def preset_name(args: argparse.Namespace) -> str:
    """The preset file of ``data/`` the command's problem starts from."""
    return "consistent" if getattr(args, "consistent", False) else "paper"


def study_of(args: argparse.Namespace):
    """The command's :class:`compare.settings.Study`: its preset (:func:`preset_name`) read
    once, the edge below which every function takes the objects."""
    from ..settings import Study

    return Study.preset(preset_name(args))


def periodic(args: argparse.Namespace, study: Any) -> bool:
    """``ẏ(0) = ẏ(T)``: asked for with ``--periodic``, or part of the study's problem."""
    return bool(getattr(args, "periodic", False) or study.problem.periodic_vertical_velocity)


def friction_sign(args: argparse.Namespace, study: Any) -> FrictionSign:
    """``"smooth"`` or ``"exact"``: ``--friction-sign``, else the study's problem's."""
    return getattr(args, "friction_sign", None) or study.problem.friction_sign


def step_and_robot(args: argparse.Namespace, study: Any):
    """The study's step and robot with the command's ``--length``, ``--duration``,
    ``--friction``, ``--pinion-radius`` and ``--smoothing``; a bad value names its flag."""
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
        flag = next((f for name, f in FIELD_FLAGS.items() if text.startswith(name)), None)
        raise CommandError(f"{flag}: {text}" if flag else text) from None


def problem_of(args: argparse.Namespace):
    """The command's study (:func:`study_of`) and its ``ocp.Problem``: the study's with the
    command's step and robot flags, ``--cost``, ``--height``, ``--periodic`` and
    ``--friction-sign``."""
    import ocp

    study = study_of(args)
    step, robot = step_and_robot(args, study)
    return study, ocp.Problem(robot, step, args.cost, args.height,
                              periodic_vertical_velocity=periodic(args, study),
                              friction_sign=friction_sign(args, study))


def check_flags(args: argparse.Namespace) -> None:
    """Range checks of the numeric flags, naming the flag, before any work."""
    from ocp.checks import check_int, check_real, check_seed
    from ga.settings import GENERATIONS_RANGE, POPULATION_RANGE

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


def save_results(out: OutFile | None, *items: Any, argv: Sequence[str]) -> None:
    if out is None:
        return
    from ..store import ResultsFileChanged, save

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResultsFileChanged)
        save(out.path, *items, command=shlex.join([PROGRAM, *argv]),
             unchanged_since=out.fingerprint, overwrite=out.force)
    for warning in caught:
        if issubclass(warning.category, ResultsFileChanged):
            print(f"{PROGRAM}: warning: {warning.message}", file=sys.stderr)
        else:
            warnings.showwarning(warning.message, warning.category, warning.filename,
                                 warning.lineno)
    print(f"wrote {out.path}")


def print_trajectory(name: str, result: Any) -> None:
    from ocp.trajectory import loopholes

    from ..crossval import margins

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


def checked_workers(workers: int | None) -> int:
    """``--workers``: one per core when not given, else 1 to
    :data:`compare.workers.MAX_WORKERS`; a :class:`CommandError` naming the flag otherwise."""
    import os

    from ..workers import check_workers

    try:
        return check_workers(os.cpu_count() or 1 if workers is None else workers)
    except ValueError as error:
        raise CommandError(str(error).replace("workers must", "--workers must", 1)) from None


@contextlib.contextmanager
def job_bar(description: str, started: float):
    """A progress callback of a job announced step by step: a tqdm bar on a terminal (the
    message as its postfix), else one timed line per message on standard error."""
    from ..progress import update_bar

    with update_bar(description) as show:
        yield show or timed_lines(started)
