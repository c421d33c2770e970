"""Progress bars of the long commands (tqdm, on standard error).

One place for how a sweep shows its progress: points done, failed, rate and time left. The bar
(:func:`progress_bar`) is off when standard error is not a terminal unless asked for; where a log
should still see the progress (``biped library`` under ``nohup`` or in CI), :func:`progress`
gives the bar on a terminal and :class:`ProgressLines`, a plain line now and then, elsewhere.
"""

from __future__ import annotations

import sys
from typing import Any

from tqdm.auto import tqdm


def progress_bar(total: int, description: str, enabled: bool | None = None, **options: Any) -> tqdm:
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
    return tqdm(total=total, desc=description, file=sys.stderr, disable=disable,
                unit="pt", dynamic_ncols=True, smoothing=0.1, **options)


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


def progress(total: int, description: str, initial: int = 0) -> Any:
    """A tqdm bar (:func:`progress_bar`) when standard error is a terminal, else
    :class:`ProgressLines`: a log gets a plain line now and then instead of nothing."""
    if sys.stderr.isatty():
        return progress_bar(total, description, initial=initial)
    return ProgressLines(total, description, initial=initial)
