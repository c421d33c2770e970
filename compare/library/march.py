"""The state machine of a running gait-library sweep (:class:`March`): which points are
finished, which jobs run, which candidate each point tries next. It submits
:func:`compare.library.solve.solve_point` jobs to any :class:`concurrent.futures.Executor` and
never waits on anything but their futures; the order of the candidates, fixed before the sweep,
makes the library independent of which job finishes first (see :mod:`compare.library`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait

import ocp

from ..progress import Progress, Update
from ..workers import SerialExecutor
from . import solve as library_solve
from .grid import candidates, seed_index
from .points import FAILED, SOLVED, Library, Point, Retry, Sweep, starts_neighbours

Key = tuple[str, tuple[int, int]]
"""A point of one cost: ``(cost, (i, j))``."""

NOTHING_TO_START_FROM = "no neighbour closer to the seed converged (nothing to start from)"
"""The message of a point none of whose candidates converged."""


class March:
    """The state of a running sweep: finished points, running jobs, the next attempts.

    Parameters
    ----------
    library : Library
        The library so far (empty, or read from its file with its finished points and the
        :class:`Retry` state of the unfinished ones).
    preset_step : ocp.Step
        The seed is the grid point nearest to it.
    executor : concurrent.futures.Executor
        Where the jobs run.
    progress : callable, optional
        Called with an :class:`compare.progress.Update` (points finished, failed and in all)
        after every finished batch of jobs (and at the start).
    """

    def __init__(self, library: Library, preset_step: ocp.Step, executor: Executor,
                 progress: Progress | None) -> None:
        self.base = library
        self.robot, self.settings = library.robot, library.settings
        self.lengths, self.durations = library.lengths, library.durations
        shape = (self.lengths.size, self.durations.size)
        self.seed = seed_index(self.lengths, self.durations, preset_step)
        self.order = candidates(shape, self.seed)
        self.done = {cost: dict(sweep.points) for cost, sweep in library.sweeps.items()}
        self.attempt: dict[Key, int] = {(cost, index): 0 for cost in self.done
                                        for index in self.order}
        self.spent: dict[Key, float] = {}
        self.tries: dict[Key, int] = {}
        self.last: dict[Key, Point] = {}
        for cost, sweep in library.sweeps.items():      # a resumed sweep's retry state
            for index, retry in sweep.pending.items():
                key = (cost, index)
                self.attempt[key], self.tries[key] = retry.candidate, retry.tries
                self.spent[key] = retry.spent
                if retry.last is not None:
                    self.last[key] = retry.last
        self.running: dict[Future, tuple[str, tuple[int, int], tuple[int, int]]] = {}
        self.executor = executor
        self.progress = progress
        self.total = len(self.order) * len(self.done)

    def library(self, elapsed: float) -> Library:
        """The library so far (finished points and the retry state of the others), with
        ``elapsed`` [s] added to the wall time."""
        sweeps = {}
        for cost, points in self.done.items():
            pending = {index: Retry(self.attempt[(cost, index)], self.tries.get((cost, index), 0),
                                    self.spent.get((cost, index), 0.0),
                                    self.last.get((cost, index)))
                       for index in self.order if index not in points
                       and (self.attempt[(cost, index)] or (cost, index) in self.tries)}
            sweeps[cost] = Sweep(cost, self.lengths, self.durations, dict(points), pending)
        return dataclasses.replace(self.base, wall_time=self.base.wall_time + elapsed,
                                   sweeps=sweeps)

    @property
    def finished(self) -> int:
        """Finished points (solved or failed) of every cost."""
        return sum(len(points) for points in self.done.values())

    def _report(self) -> None:
        if self.progress is not None:
            finished = [p for points in self.done.values() for p in points.values()]
            self.progress(Update(len(finished), self.total,
                                 failed=sum(p.status == FAILED for p in finished)))

    def _busy(self) -> set[Key]:
        return {(cost, index) for cost, index, _ in self.running.values()}

    def _submit(self, cost: str, index: tuple[int, int], source: tuple[int, int]) -> None:
        step = ocp.Step(float(self.lengths[index[0]]), float(self.durations[index[1]]))
        neighbour = None if source == (-1, -1) else self.done[cost][source]
        future = self.executor.submit(
            library_solve.solve_point, step, self.robot, cost, self.settings,
            None if neighbour is None else neighbour.warm,
            repaired=None if neighbour is None else neighbour.solution)
        self.running[future] = (cost, index, source)

    def _advance(self) -> None:
        """Submit every point whose next candidate is solved; fail those with none left.

        A :class:`~compare.workers.SerialExecutor` runs a job at its submission: there one job
        is submitted at a time, so that every finished point is reported and can be
        checkpointed before the next one runs.
        """
        serial = isinstance(self.executor, SerialExecutor)
        changed = True
        while changed and not (serial and self.running):
            changed = False
            busy = self._busy()
            for cost, points in self.done.items():
                for index, options in self.order.items():
                    if index in points or (cost, index) in busy:
                        continue
                    if serial and self.running:
                        return
                    if index == self.seed:
                        self._submit(cost, index, (-1, -1))
                        busy.add((cost, index))
                        continue
                    k = self.attempt[(cost, index)]
                    while k < len(options) and options[k] in points \
                            and not starts_neighbours(points[options[k]]):
                        k += 1
                    self.attempt[(cost, index)] = k
                    if k == len(options):
                        points[index] = self.last.get((cost, index)) or Point(
                            FAILED, NOTHING_TO_START_FROM, (-1, -1), 0, None, None, 0.0)
                        changed = True
                    elif options[k] in points:       # solved: start from it
                        self._submit(cost, index, options[k])
                        busy.add((cost, index))

    def _finish(self, future: Future) -> None:
        cost, index, source = self.running.pop(future)
        key = (cost, index)
        self.tries[key] = self.tries.get(key, 0) + 1
        try:
            warm, solution, wall = future.result()
            warm = solution if warm is None else warm
        except Exception as error:     # a crashed or lost worker, an error inside the solve:
            point = Point(FAILED, f"the job raised {type(error).__name__}: {error}"[:300],
                          source, self.tries[key], None, None, self.spent.get(key, 0.0))
        else:
            self.spent[key] = self.spent.get(key, 0.0) + wall
            # a walk the robot can make: converged, every constraint holding between the
            # points; a J that is not its walk's integral is said in the message, not failed
            point = Point(SOLVED if solution.feasible else FAILED, solution.failure, source,
                          self.tries[key], solution, warm, self.spent[key])
        if point.status == SOLVED or source == (-1, -1):
            self.done[cost][index] = point
            return
        self.last[key] = point          # a failed attempt: tried again from the next candidate
        self.attempt[key] += 1

    def run(self, checkpoint: Callable[[], None]) -> None:
        """Until every point is finished; ``checkpoint()`` after each finished batch of jobs,
        before the next jobs are submitted (a :class:`~compare.workers.SerialExecutor` runs them
        at once, and an interruption there must find a failed attempt in the file)."""
        self._report()
        try:
            self._advance()
            while self.running:
                finished, _ = wait(list(self.running), return_when=FIRST_COMPLETED)
                for future in finished:
                    self._finish(future)
                self._report()
                checkpoint()
                self._advance()
            self._report()      # points failed for want of a converged candidate at the end
        except BaseException:
            for future in self.running:
                future.cancel()
            raise
