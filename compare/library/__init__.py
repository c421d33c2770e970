"""The gait library: optimal steps over a grid of step lengths and durations, solved by
continuation from solved neighbours over any executor, resumable from its file.

>>> import compare.library as library
>>> lib = library.sweep(lengths=np.linspace(0.05, 0.09, 3), durations=[0.7, 0.8, 0.9],
...                     costs=("energy",), out="library.h5")                # doctest: +SKIP
>>> lib.trajectory(0.075, 0.85).sample(201)                                 # doctest: +SKIP

How the sweep marches (one march per cost). The grid point nearest to the preset's step (the
*seed*, the paper's ``L = 0.07 m``, ``T = 0.8 s``) is solved cold. Every other point has a fixed,
ordered list of *candidates*: its grid neighbours (the 8 around it) that are closer to the seed
(in grid steps, ``|Δi| + |Δj|``), the nearest first. A point is submitted as soon as its first
candidate is solved, warm-started from that candidate's solution (``ocp.solve``'s fast warm
re-solve on the library's one mesh: no friction-smoothing continuation, the neighbour's
multipliers, the NLP built once per mesh structure and reused; docs in :func:`ocp.solve`). Where
that solve fails the dense check and the candidate's own repair refined the mesh, the point is
solved next on the candidate's repaired mesh, warm from the candidate's solution there (with the
smooth sign; :func:`compare.library.solve.solve_point`), and the dense check of what it ends
with is repaired (:attr:`Settings.repair`). A point that fails is tried again from
its next candidate; when none is left it is reported failed, with Ipopt's words, never dropped.
A point whose solve on the library's mesh converged but which failed the dense check after the
repair is reported failed too, yet still starts its neighbours (it is an Ipopt optimum on that
mesh): one marginal violation does not cut the march. The candidates are fixed before the
sweep, so the library does not depend on which job finishes first: a serial sweep, a process
pool and a Dask cluster give the same library, and so does a sweep resumed from its file
(:func:`sweep` with ``out=`` an existing file re-solves only what is missing, and goes on with
a point that had failed an attempt from its next candidate: :class:`Retry`).

The modules: :mod:`compare.library.points` (the data: settings, points, retry state, sweeps,
the library), :mod:`compare.library.grid` (the grid, the seed, the candidates),
:mod:`compare.library.solve` (one point's job), :mod:`compare.library.march` (the running
sweep's state), :mod:`compare.library.lookup` (the real-time lookup),
:mod:`compare.library.store` (its file), this one (:func:`sweep`, and every public name of the
others); its heat maps are :mod:`compare.figures.library`. Jobs are module-level functions of plain, picklable data
(:class:`ocp.Robot`, :class:`ocp.Step`, :class:`ocp.Solution`, which pickles its NLP by shape),
so any :class:`concurrent.futures.Executor` runs them (:func:`compare.workers.open_executor`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import ocp
from ocp.checks import check_choice, check_int, check_real
from ocp.solver import MAX_DENSE_REPAIRS

from ..progress import Progress, reporting
from ..workers import SerialExecutor, check_executor
from .grid import candidates, check_grid, grid_values, seed_index
from .march import March
from .points import (CHECKPOINT_SECONDS, DEFAULT_DURATIONS, DEFAULT_LENGTHS, FAILED, LIBRARY_IPOPT,
                     METRIC_SAMPLES, METRICS, REPAIRS, SOLVED, Library, Point, Retry, Settings,
                     Sweep, point_metrics)
from ..atomic import one_writer
from ..store import replaceable, written_by_us
from .solve import solve_point
from .store import is_library, load_library, resume_library, save_library

__all__ = ["CHECKPOINT_SECONDS", "DEFAULT_DURATIONS", "DEFAULT_LENGTHS", "FAILED",
           "LIBRARY_IPOPT", "METRICS", "METRIC_SAMPLES", "REPAIRS", "SOLVED", "Library", "Point",
           "Retry", "Settings", "Sweep", "candidates", "check_grid", "grid_values", "is_library",
           "load_library", "point_metrics", "resume_library", "save_library", "seed_index",
           "solve_point", "sweep"]


def sweep(lengths: Any = DEFAULT_LENGTHS, durations: Any = DEFAULT_DURATIONS,
          costs: Sequence[str] = ("energy", "torque_change"), *,
          settings: Settings | None = None, executor: Executor | None = None,
          out: str | Path | None = None, checkpoint_seconds: float = CHECKPOINT_SECONDS,
          progress: Progress | bool | None = None,
          command: str | None = None, overwrite: bool = False) -> Library:
    """Solve every grid point of every cost by continuation from solved neighbours.

    Parameters
    ----------
    lengths : (start, stop, count), sequence of float, or ``"START:STOP:COUNT"``
        Step lengths [m]; default 0.02 to 0.12 m in 11.
    durations : same
        Step durations [s]; default 0.4 to 1.2 s in 9.
    costs : sequence of str
        Any of ``"energy"``, ``"torque_change"``.
    settings : Settings, optional
        The problem (its robot, periodicity, friction sign, the seed's step), mesh, degree,
        repairs and Ipopt options; default :class:`Settings` (the paper's problem). A library
        of another robot is one of ``Settings(problem=problem.replace(robot=...))``.
    executor : concurrent.futures.Executor, optional
        Where the jobs run (:func:`compare.workers.open_executor`: a process pool, a Dask
        client's executor); default in this process.
    out : path, optional
        The library's HDF5 file, written atomically and whole after the first finished point
        and at the end; in between, after the first finished point ``checkpoint_seconds`` after
        the last checkpoint, a checkpoint appends the points finished since to the file's
        journal (``.NAME.journal/`` beside it, one checksummed entry each; its cost does not grow
        with the points stored), which :func:`load_library` reads with the file and the end
        removes.
        If it exists and holds a library of the same grid, robot and settings, only the missing
        points are solved, a point that had failed an attempt from its next candidate (the
        file's :class:`Retry` state): the result is the same as an uninterrupted sweep's. Any
        other existing file is refused before any work (:func:`compare.store.replaceable`).
    checkpoint_seconds : float
        Least time between two checkpoints [s]; one
        comes after a finished job, before the next are submitted, and in this process (no
        executor) every job is one point, so that a checkpoint is at most ``checkpoint_seconds``
        plus one point's solve old.
    progress : callable, bool or None
        A callable gets an :class:`compare.progress.Update` (points finished, failed and in
        all) after every finished batch of jobs (and once at the start and the end); ``None`` (default) shows a bar of the points
        when standard error is a terminal and nothing elsewhere, ``True`` always, ``False``
        never.
    command : str, optional
        Stored in the file.
    overwrite : bool
        ``out`` may be a regular file that is not a library of this tool: the sweep starts
        afresh and replaces it at its first checkpoint.

    Returns
    -------
    Library

    Raises
    ------
    ValueError
        Bad grid, costs or settings (naming the parameter), ``out`` holding another library,
        ``out`` not ours to replace (:class:`compare.atomic.NotOursToReplace`), or ``out``
        written by another running sweep (:class:`compare.atomic.TargetBusy`, naming it); before
        any solve.
    KeyboardInterrupt
        Ctrl-C (or SIGTERM under ``biped``): pending jobs are cancelled and ``out`` is written
        once more with every point finished so far, atomically (an interrupted write leaves
        the last checkpoint, complete and valid).
    """
    settings = Settings() if settings is None else settings
    if not isinstance(settings, Settings):
        raise ValueError(f"settings = {settings!r} is not allowed: pass a compare.library.Settings")
    check_int("settings.intervals", settings.intervals, 1, 2000)
    check_int("settings.dense_repair", settings.dense_repair, 0, MAX_DENSE_REPAIRS)
    check_choice("settings.repair", settings.repair, REPAIRS)
    if not isinstance(settings.problem, ocp.Problem):
        raise ValueError(f"settings.problem = {settings.problem!r:.80} is not allowed: pass an "
                         f"ocp.Problem")
    robot = settings.problem.robot          # one source: the settings' problem
    lengths, durations = check_grid(lengths, durations, robot)
    costs = tuple(costs)
    if not costs or len(set(costs)) != len(costs) or any(c not in ocp.COSTS for c in costs):
        raise ValueError(f"costs = {costs!r} is not allowed: one or more distinct of {ocp.COSTS}")
    checkpoint_seconds = check_real("checkpoint_seconds", checkpoint_seconds, 0.0)
    check_executor(executor)
    with reporting(progress, "library", unit="pt", failures=True) as progress:
        library = Library(robot, settings, lengths, durations,
                          {cost: Sweep(cost, lengths, durations, {}) for cost in costs})
        if out is None:
            return _march(library, executor, progress, None, checkpoint_seconds, command, False)
        replaceable(out, overwrite, "out")
        with one_writer(out):
            return _march(library, executor, progress, Path(out), checkpoint_seconds, command,
                          overwrite)


def _march(library: Library, executor: Executor | None,
           progress: Progress, out: Path | None,
           checkpoint_seconds: float, command: str | None, overwrite: bool) -> Library:
    """:func:`sweep` after its checks: the resume from ``out``, the march, the checkpoints."""
    from . import store

    if out is not None:
        overwrite = overwrite and not (written_by_us(out) and is_library(out))
        if out.exists() and not overwrite:
            library = store.resume_library(out, library)
    march = March(library, library.settings.problem.step, executor or SerialExecutor(),
                  progress)
    started = time.perf_counter()
    last_write = -math.inf              # the first finished point is checkpointed at once
    written = march.finished
    in_file: dict[str, set[tuple[int, int]]] | None = None   # once the file is written whole

    def write(kind: str) -> None:
        """``"checkpoint"`` (at most every ``checkpoint_seconds``), ``"stop"`` or ``"final"``:
        the whole file the first time and at the end (then the journal is cleared), else a
        journal entry with the points finished since (:func:`store.append_journal`)."""
        nonlocal last_write, written, in_file
        if out is None or (kind == "checkpoint"
                           and time.perf_counter() - last_write < checkpoint_seconds):
            return
        now = march.library(time.perf_counter() - started)
        if kind == "final" or in_file is None:
            store.save_library(out, now, command=command, overwrite=overwrite)
            store.clear_journal(out)
            in_file = {cost: set(points) for cost, points in march.done.items()}
        else:
            new = {cost: {index: point for index, point in points.items()
                          if index not in in_file[cost]} for cost, points in march.done.items()}
            store.append_journal(out, now, new, command=command)
            for cost, points in new.items():
                in_file[cost].update(points)
        last_write, written = time.perf_counter(), march.finished

    try:
        march.run(lambda: write("checkpoint"))
    except BaseException:               # Ctrl-C, SIGTERM, a lost scheduler: keep every finished
        if march.finished != written:                                          # point first
            write("stop")
        raise
    write("final")
    return march.library(time.perf_counter() - started)
