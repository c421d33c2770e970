"""Progress bars of the long commands (tqdm, on standard error).

One place for how a sweep shows its progress: points done, failed, rate and time left. The
Python API's ``progress`` parameters take ``None`` (the default: a bar when standard error is a
terminal, nothing elsewhere), ``True`` (a bar), ``False`` (nothing) or a callable of their own
(:func:`check_progress`). The bar (:func:`progress_bar`) is off when standard error is not a
terminal unless asked for; where a log should still see the progress (``biped library`` under
``nohup`` or in CI), :func:`progress_lines` gives the bar on a terminal and
:class:`ProgressLines`, a plain line now and then, elsewhere.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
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


def progress_lines(total: int, description: str, initial: int = 0) -> Any:
    """A tqdm bar (:func:`progress_bar`) when standard error is a terminal, else
    :class:`ProgressLines`: a log gets a plain line now and then instead of nothing."""
    if sys.stderr.isatty():
        return progress_bar(total, description, initial=initial)
    return ProgressLines(total, description, initial=initial)


def check_progress(progress: Any) -> Any:
    """``progress`` as given if it is ``None``, ``True``, ``False`` or a callable, else a
    ``ValueError`` naming it."""
    if progress is None or progress is True or progress is False or callable(progress):
        return progress
    raise ValueError(f"progress = {progress!r} is not allowed: None (a bar on a terminal), "
                     f"True, False or a callable")


def silent(*progress: Any) -> None:
    """A progress callback that shows nothing (what ``progress=False`` becomes)."""


def _bar_enabled(progress: bool | None) -> bool:
    return sys.stderr.isatty() if progress is None else bool(progress)


@contextmanager
def message_bar(total: int, description: str, progress: bool | None = None
                ) -> Iterator[Callable[[str], None] | None]:
    """A bar over ``total`` jobs announced by a message each (the message shown after the
    bar), as a callable ``say(message)``; ``None`` when the bar is off (``progress`` as for
    :func:`check_progress`, not a callable).
    """
    if not _bar_enabled(progress):
        yield None
        return
    with progress_bar(total, description, enabled=True, unit="run") as bar:
        count = 0

        def say(message: str) -> None:
            nonlocal count
            if count:
                bar.update(1)
            count += 1
            bar.set_postfix_str(message)

        yield say
        bar.update(max(total - bar.n, 0))


@contextmanager
def count_bar(description: str, progress: bool | None = None, lines: bool = False
              ) -> Iterator[Callable[[int, int, int], None] | None]:
    """A bar fed by ``report(done, failed, total)`` calls (a sweep's progress callback), the
    failures after it; ``None`` when the bar is off. ``lines``: off a terminal, plain lines
    (:func:`progress`) instead of nothing, as a command's log wants them."""
    if not lines and not _bar_enabled(progress):
        yield None
        return
    bar: Any = None
    try:
        def report(done: int, failed: int, total: int) -> None:
            nonlocal bar
            if bar is None:
                bar = (progress_lines(total, description, initial=done) if lines else
                       progress_bar(total, description, enabled=True, initial=done))
            bar.set_postfix(failed=failed)
            bar.update(done - bar.n)

        yield report
    finally:
        if bar is not None:
            bar.close()


@contextmanager
def evaluation_bar(total: int, description: str, progress: bool | None = None,
                   initial: int = 0) -> Iterator[Callable[[int, float], None] | None]:
    """A bar over ``total`` evaluations fed by ``advance(evaluations_done, distance)`` (the
    calibration study's progress callback), the smallest distance after it; ``None`` when the
    bar is off."""
    if not _bar_enabled(progress):
        yield None
        return
    with progress_bar(total, description, enabled=True, initial=initial) as bar:
        def advance(evaluations: int, distance: float) -> None:
            bar.update(evaluations - bar.n)
            bar.set_postfix(distance=f"{distance:.3g}")

        yield advance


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
