"""The executor layer (compare.workers): serial, local pool and Dask give the same results."""

from __future__ import annotations

import importlib.util
import operator
import os

import pytest

from compare.workers import (Beside, SerialExecutor, check_scheduler, open_executor,
                             run_in_processes)


def _fail_on_three(value: int) -> int:
    if value == 3:
        raise ArithmeticError("three")
    return value * value


def test_serial_executor_runs_at_submit_and_stores_errors():
    executor = SerialExecutor()
    assert executor.submit(operator.add, 2, 3).result() == 5
    failed = executor.submit(_fail_on_three, 3)
    assert failed.done() and isinstance(failed.exception(), ArithmeticError)
    executor.shutdown()
    with pytest.raises(RuntimeError, match="after shutdown"):
        executor.submit(operator.add, 1, 1)


@pytest.mark.parametrize("workers", [1, 2])
def test_run_in_processes_keeps_job_order_and_raises(workers):
    jobs = [(value,) for value in (5, 1, 4)]
    assert list(run_in_processes(_fail_on_three, jobs, workers)) == [25, 1, 16]
    with pytest.raises(ArithmeticError):
        list(run_in_processes(_fail_on_three, [(1,), (3,)], workers))


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, 1025])
def test_bad_workers_named(workers):
    with pytest.raises(ValueError, match="workers must be an integer 1 to 1024"):
        with open_executor(workers):
            pass


def test_no_more_local_processes_than_jobs():
    with open_executor(40, jobs=3) as pool:
        assert pool._max_workers == 3            # CPython's ProcessPoolExecutor
        assert sorted(pool.map(abs, [-1, -2, -3, -4])) == [1, 2, 3, 4]
    with open_executor(40, jobs=1) as serial:
        assert isinstance(serial, SerialExecutor)


@pytest.mark.parametrize("scheduler", ["localhost", "", 8786])
def test_bad_scheduler_named(scheduler):
    with pytest.raises(ValueError, match="scheduler must be"):
        check_scheduler(scheduler)


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="Dask is the optional extra: pip install '.[distributed]'")
def test_dask_local_cluster_gives_the_same_results():
    jobs = [(value,) for value in range(6)]
    trim_before = os.environ.get("MALLOC_TRIM_THRESHOLD_")
    with open_executor(2, scheduler="local") as executor:
        on_dask = list(run_in_processes(_fail_on_three, jobs[:3], 1, executor=executor))
        futures = [executor.submit(_fail_on_three, *job) for job in jobs[4:]]
        assert [future.result() for future in futures] == [16, 25]
        # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers (and in this process),
        # which made every Ipopt solve slower; the local cluster leaves the setting as it was
        trim = executor.submit(_environment, "MALLOC_TRIM_THRESHOLD_").result()
        assert trim == trim_before == os.environ.get("MALLOC_TRIM_THRESHOLD_")
    assert on_dask == [0, 1, 4]


def _environment(name: str) -> str | None:
    """The variable ``name`` of the process that runs this."""
    return os.environ.get(name)


def _counting(count: int, *, progress) -> tuple[int, int]:
    """Sends ``count`` messages, then returns its process id and ``count``."""
    for index in range(count):
        progress(f"message {index}")
    return os.getpid(), count


def _failing(value: int, *, progress) -> None:
    progress("about to fail")
    raise ValueError(f"value = {value} is not allowed")


def test_beside_runs_in_another_process_and_relays_its_messages():
    said: list[str] = []
    beside = Beside(_counting, (3,), said.append)
    pid, count = beside.result()
    assert pid != os.getpid() and count == 3
    assert said == ["message 0", "message 1", "message 2"]


def test_beside_raises_the_functions_exception_here():
    said: list[str] = []
    beside = Beside(_failing, (7,), said.append)
    with pytest.raises(ValueError, match="value = 7 is not allowed"):
        beside.result()
    assert said == ["about to fail"]


def test_beside_raises_the_exception_of_its_progress_callback():
    """A progress callback that raises ends the process beside, and :meth:`Beside.result`
    raises the callback's exception (the relay thread that called it has ended)."""
    def refuse(message: str) -> None:
        raise LookupError(f"no room for {message!r}")

    beside = Beside(_counting, (3,), refuse)
    with pytest.raises(LookupError, match="no room for 'message 0'"):
        beside.result()
    assert not beside._process.is_alive()

