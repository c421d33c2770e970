"""Where jobs run: in this process, in a local process pool, or on a Dask cluster.

Every sweep of the project (the sensitivity study, the gait library, the calibration) takes an
``executor``: any :class:`concurrent.futures.Executor`. :func:`open_executor` makes the three
that the command line offers:

- ``workers=1``: :class:`SerialExecutor`, each job run in this process when submitted (no
  pickling, the same numbers as a plain loop, easy to debug);
- ``workers=n > 1``: a local :class:`~concurrent.futures.ProcessPoolExecutor`;
- ``scheduler="tcp://HOST:PORT"`` (or ``"local"`` for a :class:`distributed.LocalCluster` of
  ``workers`` processes): a Dask ``Client``'s :meth:`~distributed.Client.get_executor`. Dask is
  the optional extra ``pip install '.[distributed]'``; without it the call says so.

``ProcessPoolExecutor``'s own ``with`` block waits for every submitted job on the way out, even
after Ctrl-C: an interrupted sweep would go on for minutes. :func:`open_executor` cancels the
pending jobs and ends the running workers on any exception, ``KeyboardInterrupt`` included.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import queue as queues
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

LOCAL_CLUSTER = "local"
"""``scheduler`` value that starts a Dask ``LocalCluster`` on this machine."""


class SerialExecutor(Executor):
    """An executor that runs each job in the calling process, at :meth:`submit`.

    The returned future is already done; an exception of the job is stored in it, except
    ``KeyboardInterrupt`` and ``SystemExit``, which propagate at once.
    """

    def __init__(self) -> None:
        self._shut = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        if self._shut:
            raise RuntimeError("cannot submit to a SerialExecutor after shutdown")
        future: Future = Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as error:  # noqa: BLE001 - stored in the future like any executor does
            future.set_exception(error)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shut = True


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    workers_running = list((getattr(pool, "_processes", None) or {}).values())  # CPython's
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers_running:
        process.terminate()


class MissingExtra(ImportError):
    """An optional extra of the package is not installed; the message says how to install it."""


CONNECT_TIMEOUT = 5.0
"""Seconds a Dask scheduler's address has to answer before :func:`open_executor` gives up."""


def _dask():
    try:
        import distributed
    except ImportError as error:
        raise MissingExtra("a Dask scheduler needs the optional extra: "
                           "pip install 'prismatic-biped[distributed]' "
                           "(or pip install '.[distributed]' in a checkout)") from error
    return distributed


def _client(distributed: Any, scheduler: str) -> Any:
    """A Dask ``Client`` of the scheduler at ``scheduler``, connected within
    :data:`CONNECT_TIMEOUT`; ``OSError`` naming the address otherwise."""
    try:
        return distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
    except OSError as error:     # distributed's connection timeout is an OSError
        raise OSError(f"scheduler {scheduler!r}: no Dask scheduler answered within "
                      f"{CONNECT_TIMEOUT:g} s ({error})") from None


WORKER_ENVIRONMENT_UNSET = ("MALLOC_TRIM_THRESHOLD_",)
"""Variables Dask's nanny sets in the worker processes it spawns
(``distributed.nanny.pre-spawn-environ``) that a :func:`local_cluster` leaves unset. glibc's
``malloc`` with ``MALLOC_TRIM_THRESHOLD_=65536`` (Dask's default) gives memory back to the
system at every large ``free``: MUMPS allocates and frees its workspace at every factorization,
and each Ipopt solve took about 1.4 times as long (benchmarks/RESULTS.md)."""


def local_cluster(distributed: Any, workers: int) -> Any:
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes, their
    environment without :data:`WORKER_ENVIRONMENT_UNSET` (unless this process's own
    environment sets them)."""
    import dask

    unset = {f"distributed.nanny.pre-spawn-environ.{name}": None
             for name in WORKER_ENVIRONMENT_UNSET}
    with dask.config.set(unset):
        return distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None)


MAX_WORKERS = 1024
"""Most workers a command or a sweep accepts (local processes or Dask workers)."""


def check_workers(workers: int) -> int:
    """``workers`` as a checked int, 1 to :data:`MAX_WORKERS`; ``ValueError`` naming it
    otherwise."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers must be an integer 1 to {MAX_WORKERS}, got {workers!r}")
    return workers


def check_scheduler(scheduler: str | None) -> str | None:
    """``scheduler`` as given when it is None, ``"local"`` or an address ``tcp://HOST:PORT``."""
    if scheduler is None or scheduler == LOCAL_CLUSTER:
        return scheduler
    if not isinstance(scheduler, str) or "://" not in scheduler:
        raise ValueError(f"scheduler must be {LOCAL_CLUSTER!r} or an address such as "
                         f"'tcp://HOST:PORT', got {scheduler!r}")
    return scheduler


@contextlib.contextmanager
def open_executor(workers: int = 1, scheduler: str | None = None,
                  jobs: int | None = None) -> Iterator[Executor]:
    """An executor for ``workers`` local processes or a Dask scheduler, closed on exit.

    Parameters
    ----------
    workers : int
        1 to :data:`MAX_WORKERS`. 1 runs the jobs in this process (:class:`SerialExecutor`);
        more start a local process pool; with ``scheduler="local"``, the number of Dask worker
        processes. No more local processes are started than ``jobs``.
    scheduler : str, optional
        A Dask scheduler's address (``"tcp://HOST:PORT"``), or ``"local"`` for a
        ``LocalCluster`` on this machine. Needs the ``distributed`` extra.
    jobs : int, optional
        How many jobs there are at most (a sweep's grid points); default no bound.

    Yields
    ------
    concurrent.futures.Executor
        On any exception, ``KeyboardInterrupt`` included, pending jobs are cancelled and a
        local pool's workers are ended before the exception goes on.

    Raises
    ------
    ValueError
        ``workers`` out of range or a ``scheduler`` that is not an address.
    MissingExtra
        A scheduler without the ``distributed`` extra installed (an ``ImportError``).
    OSError
        No scheduler answers at the address within :data:`CONNECT_TIMEOUT` seconds.
    """
    check_workers(workers)
    check_scheduler(scheduler)
    if jobs is not None:
        workers = max(1, min(workers, jobs))
    if scheduler is not None:
        distributed = _dask()
        cluster = None
        if scheduler == LOCAL_CLUSTER:
            cluster = local_cluster(distributed, workers)
            client = distributed.Client(cluster)
        else:
            client = _client(distributed, scheduler)
        try:
            yield client.get_executor()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        return
    if workers == 1:
        yield SerialExecutor()
        return
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        yield pool
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown()


def check_executor(executor: Any) -> Executor | None:
    """``executor`` as given when it is ``None`` or a :class:`concurrent.futures.Executor`
    (a Dask client's executor is one), else a ``ValueError`` naming it."""
    if executor is None or isinstance(executor, Executor):
        return executor
    raise ValueError(f"executor = {executor!r:.80} is not allowed: None (this process) or a "
                     f"concurrent.futures.Executor (compare.workers.open_executor)")


def parallelism(executor: Executor | None) -> int:
    """How many jobs ``executor`` runs at once: 1 for ``None`` and a :class:`SerialExecutor`,
    a process pool's ``max_workers``, a Dask executor's worker threads (at least 1)."""
    if executor is None or isinstance(executor, SerialExecutor):
        return 1
    if isinstance(executor, ProcessPoolExecutor):
        return max(1, int(getattr(executor, "_max_workers", 1)))   # CPython's attribute
    client = getattr(executor, "_client", None)                     # distributed's executor
    if client is not None:
        try:
            return max(1, sum(client.nthreads().values()))
        except Exception:  # noqa: BLE001 - a client that cannot say counts as one worker
            return 1
    return 1


def run_in_processes(function: Callable[..., Any], jobs: Sequence[tuple[Any, ...]],
                     workers: int, executor: Executor | None = None) -> Iterator[Any]:
    """``function(*job)`` for every job, results in job order.

    Parameters
    ----------
    function : callable
        A picklable (module-level) function.
    jobs : sequence of tuple
        Positional arguments of each call.
    workers : int
        Worker processes (at least 1) of the local pool, when no ``executor`` is given.
    executor : concurrent.futures.Executor, optional
        Where to run the jobs instead (a Dask client's executor, say); not shut down here.

    Yields
    ------
    object
        Each job's result, in the order of ``jobs``, as soon as it and those before it are done.

    Raises
    ------
    KeyboardInterrupt, Exception
        Whatever a job or the caller raised; pending jobs are cancelled (and a local pool's
        workers ended).
    """
    if isinstance(executor, SerialExecutor):   # one job at a time, as the caller takes them
        for job in jobs:                        # (a stop keeps what it took)
            yield function(*job)
        return
    if executor is not None:
        futures = [executor.submit(function, *job) for job in jobs]
        try:
            for future in futures:
                yield future.result()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        return
    with open_executor(check_workers(workers)) as pool:
        futures = [pool.submit(function, *job) for job in jobs]
        for future in futures:
            yield future.result()


def _run_beside(messages: Any, function: Callable[..., Any], arguments: tuple[Any, ...]) -> None:
    """The body of :class:`Beside`'s process: ``function(*arguments, progress=...)``, its
    messages, then its result or its exception, on ``messages``."""
    try:
        result = function(*arguments, progress=lambda message: messages.put(("message", message)))
    except BaseException as error:  # noqa: BLE001 - handed to the parent, which raises it
        messages.put(("error", error))
    else:
        messages.put(("result", result))


class Beside:
    """``function(*arguments, progress=say)`` in another process, started at once, while this
    process goes on with other work: two independent parts of one job on two cores.

    The function's ``progress`` messages reach ``progress`` in this process as they are sent
    (a thread relays them); :meth:`result` waits for the result and raises the function's
    exception, if any. An exception of ``progress`` itself (or of the relay) ends the process,
    and :meth:`result` raises it. :meth:`cancel` ends the process (Ctrl-C in this one, say).

    Parameters
    ----------
    function : callable
        A module-level function taking a keyword ``progress`` (a callable of one message).
    arguments : tuple
        Its positional arguments (picklable).
    progress : callable, optional
        Called with each message here.
    """

    POLL = 0.5
    """Seconds between two checks that the process is still alive while no message comes."""

    def __init__(self, function: Callable[..., Any], arguments: tuple[Any, ...],
                 progress: Callable[[str], None] | None = None) -> None:
        context = multiprocessing.get_context()
        self._messages = context.Queue()
        self._process = context.Process(target=_run_beside,
                                        args=(self._messages, function, arguments))
        self._progress = progress
        self._outcome: tuple[str, Any] | None = None
        self._process.start()
        self._relay = threading.Thread(target=self._listen, daemon=True)
        self._relay.start()

    def _listen(self) -> None:
        """The relay thread: every message to ``progress``, then the outcome; an exception
        here (of ``progress``, or a message that cannot be unpickled) ends the process and
        becomes the outcome."""
        try:
            self._relay_messages()
        except BaseException as error:  # noqa: BLE001 - raised by result()
            self._outcome = ("error", error)
            self.cancel()

    def _relay_messages(self) -> None:
        while True:
            try:
                kind, value = self._messages.get(timeout=self.POLL)
            except queues.Empty:
                if not self._process.is_alive():
                    self._outcome = ("error", RuntimeError(
                        f"the process beside ended (exit code {self._process.exitcode}) "
                        f"without a result"))
                    return
                continue
            if kind == "message":
                if self._progress is not None:
                    self._progress(value)
                continue
            self._outcome = (kind, value)
            return

    def result(self) -> Any:
        """The function's result (waits for it); its exception is raised here."""
        try:
            while self._relay.is_alive():
                self._relay.join(self.POLL)
        except BaseException:
            self.cancel()
            raise
        self._process.join()
        assert self._outcome is not None      # the relay sets it on every way out
        kind, value = self._outcome
        if kind == "error":
            raise value
        return value

    def cancel(self) -> None:
        """End the process (its result is lost)."""
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
