"""Progress bars of the long commands (tqdm, on standard error).

One protocol for every long job of ``compare``: its ``progress`` parameter takes ``None`` (the
default: a bar when standard error is a terminal, nothing elsewhere), ``True`` (a bar),
``False`` (nothing) or a callable of one :class:`Update` (:data:`Progress`: units done of the
total, what starts now, failures, the best value so far; :func:`check_progress`). One bar shows
any of them (:func:`update_bar`: done, rate and time left, then the failures, the best value and
the message); where a log should still see the progress (``biped library`` under ``nohup`` or
in CI), ``lines=True`` gives :class:`ProgressLines`, a plain line now and then, off a
terminal.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from tqdm.auto import tqdm


def progress_bar(total: int | None, description: str, enabled: bool | None = None,
                 **options: Any) -> tqdm:
    """A tqdm bar over ``total`` jobs, written to standard error.

    Parameters
    ----------
    total : int
        Jobs in the sweep.
    description : str
        Shown in front of the bar.
    enabled : bool, optional
        None (default) shows the bar only when standard error is a terminal.
    **options
        Passed on to :class:`tqdm.tqdm` (``initial`` for a resumed sweep, say).

    Returns
    -------
    tqdm.tqdm
        Use as a context manager; ``bar.set_postfix(failed=n)`` shows the failures.
    """
    disable = (not sys.stderr.isatty()) if enabled is None else not enabled
    options = {"unit": "pt", "dynamic_ncols": True, "smoothing": 0.1, **options}
    return tqdm(total=total, desc=description, file=sys.stderr, disable=disable, **options)


LINE_SECONDS = 60.0
"""Least time between two plain progress lines [s] (unless a tenth of the jobs is done)."""


class ProgressLines:
    """Plain progress lines for a log, where standard error is not a terminal (CI, ``nohup``).

    The text of each line is tqdm's own meter (points done, rate, time left); a line is written
    when a tenth of the jobs (at least ``points``) has finished since the last one, or
    ``seconds`` have passed, and at :meth:`close`. The same calls as a tqdm bar: ``n``,
    ``update(k)``, ``set_postfix(...)``, ``close()``.

    Parameters
    ----------
    total : int
        Jobs in the sweep.
    description : str
        Shown in front of each line.
    initial : int
        Jobs already done (a resumed sweep).
    points : int, optional
        A line every this many jobs; default a tenth of ``total`` (at least 1).
    seconds : float
        A line at least this often while jobs finish [s].
    file : text stream, optional
        Default standard error.
    """

    def __init__(self, total: int, description: str, initial: int = 0,
                 points: int | None = None, seconds: float = LINE_SECONDS,
                 file: Any = None) -> None:
        import time

        self._clock = time.monotonic
        self.total, self.description, self.n = int(total), description, int(initial)
        self.points = max(1, total // 10) if points is None else max(1, int(points))
        self.seconds, self.file = float(seconds), sys.stderr if file is None else file
        self.postfix: dict[str, Any] = {}
        self._started = self._clock()
        self._initial = self.n
        self._written_n, self._written_at = self.n, self._started

    def update(self, count: int = 1) -> None:
        """``count`` more jobs done; a line when due."""
        self.n += int(count)
        now = self._clock()
        if (self.n - self._written_n >= self.points or now - self._written_at >= self.seconds
                or self.n >= self.total):
            self._write(now)

    def set_postfix(self, **values: Any) -> None:
        """Shown after the meter (``failed=3``)."""
        self.postfix = dict(values)

    def close(self) -> None:
        """The last line, unless the last update wrote it."""
        if self.n != self._written_n:
            self._write(self._clock())

    def _write(self, now: float) -> None:
        postfix = ", ".join(f"{key}={value}" for key, value in self.postfix.items()) or None
        line = tqdm.format_meter(self.n, self.total, now - self._started, prefix=self.description,
                                 unit="pt", initial=self._initial, postfix=postfix, ncols=0)
        print(line, file=self.file, flush=True)
        self._written_n, self._written_at = self.n, now


def check_progress(progress: Any) -> Any:
    """``progress`` as given if it is ``None``, ``True``, ``False`` or a callable, else a
    ``ValueError`` naming it."""
    if progress is None or progress is True or progress is False or callable(progress):
        return progress
    raise ValueError(f"progress = {progress!r} is not allowed: None (a bar on a terminal), "
                     f"True, False or a callable")


def silent(*update: Any) -> None:
    """A progress callback that shows nothing (what ``progress=False`` becomes)."""


def _bar_enabled(progress: bool | None) -> bool:
    return sys.stderr.isatty() if progress is None else bool(progress)


@dataclass(frozen=True)
class Update:
    """Where a long job stands: what every ``progress`` callable of ``compare`` is called with.

    Parameters
    ----------
    done : int
        Units finished: runs of a reproduction or a cross-validation, points of a gait library,
        evaluations of a calibration.
    total : int or None
        Units in all (``None`` when not known ahead).
    message : str
        What starts now (``"ga energy"``), ``""`` when nothing new starts.
    failed : int
        Units that failed so far (a gait library's points).
    best : float or None
        The best value so far (a calibration's smallest distance).
    """

    done: int
    total: int | None
    message: str = ""
    failed: int = 0
    best: float | None = None


Progress = Callable[[Update], None]
"""The one progress protocol of ``compare``'s entry points (``reproduce``, ``crossvalidate``,
``sensitivity``, ``library.sweep``, ``calibration.calibrate``): ``progress(update)``."""


class Steps:
    """The :class:`Update` of a job announced step by step: ``steps(message)`` before each
    step sends ``Update(done=steps before it, total, message)``; :meth:`finish` the last one,
    ``done = total``. Thread-safe (a relay thread announces the steps of a part run beside).

    Parameters
    ----------
    progress : callable or None
        Where the updates go (nothing with ``None``).
    total : int
        The job's steps.
    """

    def __init__(self, progress: Progress | None, total: int) -> None:
        self.progress, self.total = progress, int(total)
        self._started = 0
        self._lock = threading.Lock()

    def __call__(self, message: str) -> None:
        with self._lock:              # one update at a time, in the order the steps are counted
            done, self._started = self._started, self._started + 1
            if self.progress is not None:
                self.progress(Update(min(done, self.total), self.total, message))

    def finish(self) -> None:
        """The job is done."""
        with self._lock:
            if self.progress is not None:
                self.progress(Update(self.total, self.total))


@contextmanager
def reporting(progress: Progress | bool | None, description: str, **bar: Any
              ) -> Iterator[Progress]:
    """Where a long job reports, ``progress`` checked first (:func:`check_progress`): the
    callable itself, else :func:`update_bar`'s bar of ``description`` (``None``: on a terminal,
    ``True``: always; ``bar`` its options), or :func:`silent` when the bar is off."""
    check_progress(progress)
    if callable(progress):
        yield progress
        return
    with update_bar(description, progress, **bar) as shown:
        yield shown or silent


@contextmanager
def update_bar(description: str, progress: bool | None = None, *, lines: bool = False,
               unit: str = "run", best: str = "best", failures: bool = False
               ) -> Iterator[Progress | None]:
    """A bar fed by :class:`Update` calls: ``done`` of ``total`` (created at the first update,
    from its ``done`` when a job resumes), the message, the failures and the best value after
    it (as ``best=...`` under the name ``best``; the failures also when none with
    ``failures``); ``None`` when the bar is off (``progress``
    as for :func:`check_progress`, not a callable). ``lines``: off a terminal, plain lines
    (:class:`ProgressLines`) instead of nothing, as a command's log wants them."""
    if not lines and not _bar_enabled(progress):
        yield None
        return
    bar: Any = None
    try:
        def show(update: Update) -> None:
            nonlocal bar
            if bar is None:
                if lines and not sys.stderr.isatty():
                    bar = ProgressLines(update.total or 0, description, initial=update.done)
                else:
                    bar = progress_bar(update.total, description, enabled=True,
                                       initial=update.done, unit=unit)
            postfix: dict[str, int | str] = {}
            if update.failed or failures:
                postfix["failed"] = update.failed
            if update.best is not None:
                postfix[best] = f"{update.best:.3g}"
            if update.message:
                postfix["now"] = update.message
            if postfix:
                bar.set_postfix(**postfix)
            bar.update(update.done - bar.n)

        yield show
    finally:
        if bar is not None:
            bar.close()


@contextmanager
def solve_progress(description: str) -> Iterator[None]:
    """Progress of work whose number of Ipopt solves is not known ahead (``biped solve``): on a
    terminal a counter of the NLPs solved, their iterations and the time so far
    (:func:`ocp.ipopt.observing`); elsewhere nothing (the command's output is its report)."""
    from ocp.ipopt import observing

    if not sys.stderr.isatty():
        yield
        return
    with progress_bar(None, description, enabled=True, unit=" NLP") as bar:
        iterations = 0

        def count(name: str, stats: dict[str, Any]) -> None:
            nonlocal iterations
            iterations += int(stats.get("iter_count", 0))
            bar.set_postfix_str(f"{iterations} Ipopt iterations, last {name}")
            bar.update(1)

        with observing(count):
            yield
