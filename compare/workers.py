"""Jobs in worker processes that stop when the user stops them.

``ProcessPoolExecutor``'s own ``with`` block waits for every submitted job on the way out, even
after Ctrl-C: an interrupted sweep would go on for minutes. :func:`run_in_processes` cancels the
pending jobs and ends the running workers on any exception, ``KeyboardInterrupt`` included.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any


def run_in_processes(function: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
                     workers: int) -> Iterator[Any]:
    """``function(*job)`` for every job in ``workers`` processes, results in job order.

    Parameters
    ----------
    function : callable
        A picklable (module-level) function.
    jobs : sequence of tuple
        Positional arguments of each call.
    workers : int
        Worker processes (at least 1).

    Yields
    ------
    object
        Each job's result, in the order of ``jobs``, as soon as it and those before it are done.

    Raises
    ------
    KeyboardInterrupt, Exception
        Whatever a job or the caller raised; pending jobs are cancelled and the workers ended.
    """
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        futures = [pool.submit(function, *job) for job in jobs]
        for future in futures:
            yield future.result()
    except BaseException:
        workers_running = list((getattr(pool, "_processes", None) or {}).values())  # CPython's
        pool.shutdown(wait=False, cancel_futures=True)
        for process in workers_running:
            process.terminate()
        raise
    pool.shutdown()
