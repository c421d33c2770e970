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
multipliers, the NLP built once per mesh and cost and reused; docs in :func:`ocp.solve`). A point
that fails is tried again from its next candidate; when none is left it is reported failed, with
Ipopt's words, never dropped. A point whose solve on the library's mesh converged but which
failed the dense check after the repair is reported failed too, yet still starts its neighbours
(it is an Ipopt optimum on that mesh): one marginal violation does not cut the march. The candidates are fixed before the sweep, so the library does not
depend on which job finishes first: a serial sweep, a process pool and a Dask cluster give the
same library, and so does a sweep resumed from its file (:func:`sweep` with ``out=`` an existing
file re-solves only what is missing).

Jobs are module-level functions of plain, picklable data (:class:`ocp.Robot`, :class:`ocp.Step`,
:class:`ocp.Solution`, which pickles its NLP by shape), so any
:class:`concurrent.futures.Executor` runs them (:func:`compare.workers.open_executor`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import ocp
from ocp.checks import check_int, check_real
from ocp.parameters import check_reachable, problem_settings
from ocp.solver import repair_dense

from .crossval import margins
from .workers import SerialExecutor

SOLVED, FAILED = "solved", "failed"
"""The status of a finished grid point."""

DEFAULT_LENGTHS = (0.02, 0.12, 11)
"""Default step lengths [m]: ``numpy.linspace(0.02, 0.12, 11)`` (the issue's range)."""

DEFAULT_DURATIONS = (0.4, 1.2, 9)
"""Default step durations [s]: ``numpy.linspace(0.4, 1.2, 9)``."""

CHECKPOINT_SECONDS = 30.0
"""A running sweep writes its file at most this often (and at the end)."""

METRIC_SAMPLES = 2001
"""Samples of each optimum for its margins and height range."""

METRICS = ("energy", "torque_change", "zmp_margin", "contact_margin", "velocity_jump",
           "flight_fraction", "height_min", "height_max")
"""Per point numbers of :meth:`Sweep.metric`: ``J_CE`` [N² m² s], ``J_TC`` [N² m²/s], the
margins of :func:`compare.crossval.margins` [m, m/s², m/s, 1], the lowest and highest ``y`` [m]."""


@dataclass(frozen=True)
class Settings:
    """How every point of a library is solved (one mesh for all: the lookup interpolates on it).

    Attributes
    ----------
    preset : str
        The problem's file of ``data/`` (``"paper"``: smooth friction sign; ``"consistent"``:
        exact sign, periodic ``ẏ``).
    intervals : int
        Mesh intervals of the library's mesh (equal; the dense repair may refine a point's own).
    degree : int
        Collocation points per interval.
    dense_repair : int
        Dense repairs per point (:func:`ocp.solver.repair_dense`); 6, where :func:`ocp.solve`
        makes 2: the paper's minimum-CE optima (flight, not mesh-converged) need up to 6
        bisections to pass the dense check (measured on a 3 x 3 grid around the paper's step).
    ipopt_options : dict
        Passed to :func:`ocp.solve` (``{"max_iter": 1}`` forces failures in tests).
    """

    preset: str = "paper"
    intervals: int = 40
    degree: int = 3
    dense_repair: int = 6
    ipopt_options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def friction_sign(self) -> str:
        """``"smooth"`` or ``"exact"``: the preset's ``[problem] friction_sign``."""
        return problem_settings(self.preset)["friction_sign"]

    @property
    def periodic(self) -> bool:
        """The preset's ``[problem] periodic_vertical_velocity``."""
        return bool(problem_settings(self.preset)["periodic_vertical_velocity"])


@dataclass(frozen=True, eq=False)
class Point:
    """One finished grid point of one cost.

    Attributes
    ----------
    status : str
        :data:`SOLVED` (``solution.success``) or :data:`FAILED`.
    message : str
        Why it failed, in words (empty when solved).
    source : tuple of int
        Grid index ``(i, j)`` of the neighbour the last attempt started from; ``(-1, -1)``: cold
        (the seed) or none (no candidate was solved).
    attempts : int
        Solves made (one per candidate tried).
    solution : ocp.Solution or None
        The last attempt's result (after the dense repair); ``None`` when no attempt was made.
    warm : ocp.Solution or None
        The same on the library's mesh, before any repair: what the neighbours start from.
    wall_time : float
        Wall time of the job(s) [s], in the worker.
    """

    status: str
    message: str
    source: tuple[int, int]
    attempts: int
    solution: ocp.Solution | None
    warm: ocp.Solution | None
    wall_time: float


@dataclass(frozen=True, eq=False)
class Sweep:
    """The points of one cost over the grid.

    Attributes
    ----------
    cost : str
        ``"energy"`` or ``"torque_change"``.
    lengths, durations : ndarray
        The grid [m], [s].
    points : dict of (i, j) to Point
        Finished points (all of them after a complete sweep).
    """

    cost: str
    lengths: np.ndarray
    durations: np.ndarray
    points: dict[tuple[int, int], Point]

    @property
    def complete(self) -> bool:
        """Every grid point is finished (solved or failed)."""
        return len(self.points) == self.lengths.size * self.durations.size

    def status(self) -> np.ndarray:
        """Status per point, shape ``(len(lengths), len(durations))``; ``""`` where not finished."""
        table = np.full((self.lengths.size, self.durations.size), "", dtype=object)
        for index, point in self.points.items():
            table[index] = point.status
        return table.astype(str)

    def metric(self, name: str) -> np.ndarray:
        """One of :data:`METRICS` per point (NaN where not solved), shape ``(nL, nT)``."""
        if name not in METRICS:
            raise ValueError(f"name = {name!r} is not allowed: choose one of {METRICS}")
        table = np.full((self.lengths.size, self.durations.size), np.nan)
        for index, point in self.points.items():
            if point.status == SOLVED:
                table[index] = point_metrics(point.solution)[name]
        return table


def _starts_neighbours(point: Point) -> bool:
    """Whether a finished point can warm-start its neighbours: its solve on the library's mesh
    converged (a point that failed only the dense check after it is still an Ipopt optimum
    there, and a good start; it stays reported as failed)."""
    return point.warm is not None and point.warm.converged


def point_metrics(solution: ocp.Solution) -> dict[str, float]:
    """:data:`METRICS` of one optimum (cached on the solution object)."""
    cached = getattr(solution, "_library_metrics", None)
    if cached is not None:
        return cached
    samples = solution.sample(METRIC_SAMPLES)
    values = {"energy": solution.energy, "torque_change": solution.torque_change,
              **margins(samples, solution.robot),
              "height_min": float(samples["y"].min()), "height_max": float(samples["y"].max())}
    object.__setattr__(solution, "_library_metrics", values)
    return values


@dataclass(frozen=True, eq=False)
class Library:
    """Optimal steps over a grid of ``(L, T)``, one :class:`Sweep` per cost.

    Attributes
    ----------
    robot : ocp.Robot
    settings : Settings
    lengths, durations : ndarray
        Step lengths [m] and durations [s], rising.
    sweeps : dict of str to Sweep
        By cost.
    wall_time : float
        Wall time of the sweeps that made it [s] (summed over resumed runs).
    """

    robot: ocp.Robot
    settings: Settings
    lengths: np.ndarray
    durations: np.ndarray
    sweeps: dict[str, Sweep]
    wall_time: float = 0.0

    @property
    def complete(self) -> bool:
        """Every point of every cost is finished."""
        return all(sweep.complete for sweep in self.sweeps.values())

    def counts(self) -> dict[str, dict[str, int]]:
        """Per cost: points ``solved``, ``failed`` and ``missing``."""
        total = self.lengths.size * self.durations.size
        out = {}
        for cost, sweep in self.sweeps.items():
            status = [point.status for point in sweep.points.values()]
            out[cost] = {SOLVED: status.count(SOLVED), FAILED: status.count(FAILED),
                         "missing": total - len(status)}
        return out

    def trajectory(self, length: float, duration: float, cost: str | None = None):
        """The interpolated optimum at ``(length, duration)``, in well under a millisecond.

        See :mod:`compare.lookup` (:class:`compare.lookup.Lookup`): a trajectory with
        ``states_at(t)`` and ``sample(n)``, exactly the stored optimum at a grid point.

        Parameters
        ----------
        length : float
            Step length ``L`` [m], within the grid.
        duration : float
            Step time ``T`` [s], within the grid.
        cost : str, optional
            Which sweep; default the only one, or ``"energy"``.
        """
        from .lookup import table_of

        return table_of(self, self._cost(cost)).trajectory(length, duration)

    def _cost(self, cost: str | None) -> str:
        if cost is None:
            cost = next(iter(self.sweeps)) if len(self.sweeps) == 1 else "energy"
        if cost not in self.sweeps:
            raise ValueError(f"cost = {cost!r} is not in this library: it holds "
                             f"{sorted(self.sweeps)}")
        return cost


# ---------------------------------------------------------------- checks and the march


def grid_values(name: str, value: Any, unit: str) -> np.ndarray:
    """A grid axis from ``(start, stop, count)`` or a sequence of values, checked.

    Parameters
    ----------
    name : str
        The parameter (or flag) named in an error.
    value : tuple or sequence of float or str ``"START:STOP:COUNT"``
    unit : str
        Unit for the error message.

    Returns
    -------
    ndarray
        At least 2 finite values, rising strictly.
    """
    if isinstance(value, str):
        parts = value.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(f"{name} = {value!r} is not allowed: write START:STOP:COUNT, e.g. "
                             f"0.02:0.12:11") from None
        if count < 2:
            raise ValueError(f"{name} = {value!r}: COUNT = {count} is not allowed, at least 2")
        if not stop > start:
            raise ValueError(f"{name} = {value!r}: STOP must be above START [{unit}]")
        value = np.linspace(start, stop, count)
    try:
        values = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if values.size < 2 or not np.all(np.isfinite(values)):
        raise ValueError(f"{name} = {value!r} is not allowed: at least 2 finite values [{unit}]")
    if np.any(np.diff(values) <= 0):
        raise ValueError(f"{name} = {value!r} is not allowed: values must rise strictly [{unit}]")
    return values


def check_grid(lengths: Any, durations: Any, robot: ocp.Robot,
               names: tuple[str, str] = ("lengths", "durations")) -> tuple[np.ndarray, np.ndarray]:
    """The grid axes, checked: each value a valid :class:`ocp.Step` field, every step reachable.

    Raises
    ------
    ValueError
        Naming ``names[0]`` or ``names[1]``, the value and the allowed range.
    """
    lengths = grid_values(names[0], lengths, "m")
    durations = grid_values(names[1], durations, "s")
    for name, axis, build in ((names[0], lengths, lambda v: ocp.Step(v, 1.0)),
                              (names[1], durations, lambda v: ocp.Step(0.07, v))):
        for value in axis:
            try:
                check_reachable(build(float(value)), robot)
            except ValueError as error:
                raise ValueError(f"{name}: {error}") from None
    return lengths, durations


def seed_index(lengths: np.ndarray, durations: np.ndarray, step: ocp.Step) -> tuple[int, int]:
    """The grid point nearest to ``step`` (relative to the grid's spans)."""
    i = int(np.argmin(np.abs(lengths - step.length)))
    j = int(np.argmin(np.abs(durations - step.duration)))
    return i, j


def candidates(shape: tuple[int, int], seed: tuple[int, int]
               ) -> dict[tuple[int, int], tuple[tuple[int, int], ...]]:
    """Each point's warm-start neighbours, in the order they are tried (see the module).

    The 8 neighbours with a smaller ``|Δi| + |Δj|`` to the seed, the nearest to the point
    first, then by index: the march never waits on itself, and the order is fixed.
    """
    def distance(a: tuple[int, int], b: tuple[int, int]) -> int:
        return abs(a[0] - b[0]) + abs(a[1] - b[1])

    out = {}
    for i in range(shape[0]):
        for j in range(shape[1]):
            here = (i, j)
            around = [(i + di, j + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)
                      if (di or dj) and 0 <= i + di < shape[0] and 0 <= j + dj < shape[1]]
            closer = [q for q in around if distance(q, seed) < distance(here, seed)]
            out[here] = tuple(sorted(closer, key=lambda q: (distance(q, here), q)))
    return out


# ---------------------------------------------------------------- the job


def solve_point(step: ocp.Step, robot: ocp.Robot, cost: str, settings: Settings,
                guess: ocp.Solution | None) -> tuple[ocp.Solution, ocp.Solution, float]:
    """One grid point (a picklable job): the warm re-solve from a neighbour, then the repair.

    Parameters
    ----------
    step, robot, cost
        The problem.
    settings : Settings
        The library's mesh and options.
    guess : ocp.Solution or None
        The neighbour's solution on the library's mesh; ``None``: a cold solve (the seed).

    Returns
    -------
    warm : ocp.Solution
        The solve on the library's mesh (smooth sign), before the dense repair.
    solution : ocp.Solution
        After the dense repair (``warm`` itself when none was needed). With exact friction both
        are :func:`ocp.solve`'s result (its phase mesh moves with the solution).
    wall_time : float
        [s]
    """
    started = time.perf_counter()
    common = dict(cost=cost, degree=settings.degree, initial_guess=guess,
                  periodic_vertical_velocity=settings.periodic,
                  ipopt_options=dict(settings.ipopt_options) or None)
    if settings.friction_sign == "exact":
        solution = ocp.solve(step, robot, intervals=settings.intervals, friction_sign="exact",
                             dense_repair=settings.dense_repair, **common)
        return solution, solution, time.perf_counter() - started
    warm = ocp.solve(step, robot, intervals=settings.intervals, dense_repair=0, **common)
    solution = repair_dense(warm, settings.dense_repair)
    return warm, solution, time.perf_counter() - started


# ---------------------------------------------------------------- the sweep


def sweep(lengths: Any = DEFAULT_LENGTHS, durations: Any = DEFAULT_DURATIONS,
          costs: Sequence[str] = ("energy", "torque_change"), *, robot: ocp.Robot | None = None,
          settings: Settings | None = None, executor: Executor | None = None,
          out: str | Path | None = None, checkpoint_seconds: float = CHECKPOINT_SECONDS,
          progress: Callable[[int, int, int], None] | None = None,
          command: str | None = None) -> Library:
    """Solve every grid point of every cost by continuation from solved neighbours.

    Parameters
    ----------
    lengths : (start, stop, count), sequence of float, or ``"START:STOP:COUNT"``
        Step lengths [m]; default 0.02 to 0.12 m in 11.
    durations : same
        Step durations [s]; default 0.4 to 1.2 s in 9.
    costs : sequence of str
        Any of ``"energy"``, ``"torque_change"``.
    robot : ocp.Robot, optional
        Default the preset's (``settings.preset``).
    settings : Settings, optional
        Mesh, degree, repairs and Ipopt options; default :class:`Settings` (paper preset).
    executor : concurrent.futures.Executor, optional
        Where the jobs run (:func:`compare.workers.open_executor`: a process pool, a Dask
        client's executor); default in this process.
    out : path, optional
        The library's HDF5 file, written atomically every ``checkpoint_seconds`` and at the end.
        If it exists and holds a library of the same grid, robot and settings, only the missing
        points are solved (the result is the same as an uninterrupted sweep's).
    checkpoint_seconds : float
        Least time between two writes of ``out`` [s].
    progress : callable, optional
        ``progress(done, failed, total)`` after every finished point (and once at the start).
    command : str, optional
        Stored in the file.

    Returns
    -------
    Library

    Raises
    ------
    ValueError
        Bad grid, costs or settings (naming the parameter), or ``out`` holding another library;
        before any solve.
    KeyboardInterrupt
        Ctrl-C: pending jobs are cancelled; ``out`` keeps its last checkpoint, complete and
        valid (nothing half-written).
    """
    settings = Settings() if settings is None else settings
    if not isinstance(settings, Settings):
        raise ValueError(f"settings = {settings!r} is not allowed: pass a compare.library.Settings")
    check_int("settings.intervals", settings.intervals, 1, 2000)
    check_int("settings.dense_repair", settings.dense_repair, 0, 10)
    robot = ocp.Robot.preset(settings.preset) if robot is None else robot
    if not isinstance(robot, ocp.Robot):
        raise ValueError(f"robot = {robot!r} is not allowed: pass an ocp.Robot")
    lengths, durations = check_grid(lengths, durations, robot)
    costs = tuple(costs)
    if not costs or len(set(costs)) != len(costs) or any(c not in ocp.COSTS for c in costs):
        raise ValueError(f"costs = {costs!r} is not allowed: one or more distinct of {ocp.COSTS}")
    checkpoint_seconds = check_real("checkpoint_seconds", checkpoint_seconds, 0.0)
    from . import store

    library = Library(robot, settings, lengths, durations,
                      {cost: Sweep(cost, lengths, durations, {}) for cost in costs})
    if out is not None and Path(out).exists():
        library = store.resume_library(out, library)
    march = _March(library, ocp.Step.preset(settings.preset), executor or SerialExecutor(),
                   progress)
    started = time.perf_counter()
    last_write = started

    def write(final: bool) -> None:
        nonlocal last_write
        if out is None:
            return
        if final or time.perf_counter() - last_write >= checkpoint_seconds:
            store.save_library(out, march.library(time.perf_counter() - started),
                               command=command)
            last_write = time.perf_counter()

    march.run(lambda: write(False))
    write(True)
    return march.library(time.perf_counter() - started)


class _March:
    """The state of a running sweep: finished points, running jobs, the next attempts."""

    def __init__(self, library: Library, preset_step: ocp.Step, executor: Executor,
                 progress: Callable[[int, int, int], None] | None) -> None:
        self.base = library
        self.robot, self.settings = library.robot, library.settings
        self.lengths, self.durations = library.lengths, library.durations
        shape = (self.lengths.size, self.durations.size)
        self.seed = seed_index(self.lengths, self.durations, preset_step)
        self.order = candidates(shape, self.seed)
        self.done = {cost: dict(sweep.points) for cost, sweep in library.sweeps.items()}
        self.attempt = {(cost, index): 0 for cost in self.done for index in self.order}
        self.running: dict[Future, tuple[str, tuple[int, int], tuple[int, int]]] = {}
        self.executor = executor
        self.progress = progress
        self.total = len(self.order) * len(self.done)
        self.spent: dict[tuple[str, tuple[int, int]], float] = {}
        self.tries: dict[tuple[str, tuple[int, int]], int] = {}
        self.last: dict[tuple[str, tuple[int, int]], Point] = {}

    def library(self, elapsed: float) -> Library:
        return dataclasses.replace(
            self.base, wall_time=self.base.wall_time + elapsed,
            sweeps={cost: Sweep(cost, self.lengths, self.durations, dict(points))
                    for cost, points in self.done.items()})

    def _report(self) -> None:
        if self.progress is not None:
            finished = [p for points in self.done.values() for p in points.values()]
            self.progress(len(finished), sum(p.status == FAILED for p in finished), self.total)

    def _busy(self) -> set[tuple[str, tuple[int, int]]]:
        return {(cost, index) for cost, index, _ in self.running.values()}

    def _submit(self, cost: str, index: tuple[int, int], source: tuple[int, int]) -> None:
        step = ocp.Step(float(self.lengths[index[0]]), float(self.durations[index[1]]))
        guess = None if source == (-1, -1) else self.done[cost][source].warm
        future = self.executor.submit(solve_point, step, self.robot, cost, self.settings, guess)
        self.running[future] = (cost, index, source)

    def _advance(self) -> None:
        """Submit every point whose next candidate is solved; fail those with none left."""
        changed = True
        while changed:
            changed = False
            busy = self._busy()
            for cost, points in self.done.items():
                for index, options in self.order.items():
                    if index in points or (cost, index) in busy:
                        continue
                    if index == self.seed:
                        self._submit(cost, index, (-1, -1))
                        busy.add((cost, index))
                        continue
                    k = self.attempt[(cost, index)]
                    while k < len(options) and options[k] in points \
                            and not _starts_neighbours(points[options[k]]):
                        k += 1
                    self.attempt[(cost, index)] = k
                    if k == len(options):
                        points[index] = self.last.get((cost, index)) or Point(
                            FAILED, "no neighbour closer to the seed converged (nothing to start from)", (-1, -1), 0,
                            None, None, 0.0)
                        changed = True
                    elif options[k] in points:       # solved: start from it
                        self._submit(cost, index, options[k])
                        busy.add((cost, index))

    def _finish(self, future: Future) -> None:
        cost, index, source = self.running.pop(future)
        key = (cost, index)
        try:
            warm, solution, wall = future.result()
        except Exception as error:     # a crashed or lost worker, an error inside the solve:
            self.tries[key] = self.tries.get(key, 0) + 1          # a failed attempt, retried
            point = Point(FAILED, f"the job raised {type(error).__name__}: {error}"[:300],
                          source, self.tries[key], None, None, self.spent.get(key, 0.0))
            if source == (-1, -1):
                self.done[cost][index] = point
            else:
                self.last[key] = point
                self.attempt[key] += 1
            return
        self.spent[key] = self.spent.get(key, 0.0) + wall
        self.tries[key] = self.tries.get(key, 0) + 1
        point = Point(SOLVED if solution.success else FAILED, solution.failure, source,
                      self.tries[key], solution, warm, self.spent[key])
        if solution.success or source == (-1, -1):
            self.done[cost][index] = point
            return
        self.last[key] = point          # tried again from the next candidate, if any
        self.attempt[key] += 1

    def run(self, checkpoint: Callable[[], None]) -> None:
        """Until every point is finished; ``checkpoint()`` after each finished job."""
        self._report()
        try:
            self._advance()
            while self.running:
                finished, _ = wait(list(self.running), return_when=FIRST_COMPLETED)
                for future in finished:
                    self._finish(future)
                self._advance()
                self._report()
                checkpoint()
        except BaseException:
            for future in self.running:
                future.cancel()
            raise
