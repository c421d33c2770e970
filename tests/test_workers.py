"""The executor layer (compare.workers): serial, local pool and Dask give the same results."""

from __future__ import annotations

import importlib.util
import operator

import pytest

from compare.workers import (SerialExecutor, check_scheduler, open_executor,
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
    with open_executor(2, scheduler="local") as executor:
        on_dask = list(run_in_processes(_fail_on_three, jobs[:3], 1, executor=executor))
        futures = [executor.submit(_fail_on_three, *job) for job in jobs[4:]]
        assert [future.result() for future in futures] == [16, 25]
    assert on_dask == [0, 1, 4]
