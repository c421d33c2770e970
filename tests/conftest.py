"""Shared fixtures: the paper's preset and solves reused across tests."""

import signal

import numpy as np
import pytest

import ocp
from ga import kernel
from ga.compiled import CACHE_VARIABLE


LONGEST_FIRST = ("test_library.py", "test_figures.py", "test_solve.py", "test_simulate.py",
                 "test_exact_friction.py", "test_accuracy.py", "test_consistent.py",
                 "test_reliability.py", "test_calibration.py", "test_store_reliability.py",
                 "test_compare.py", "test_nlp_reuse.py")
"""The test files whose tests take longest in all (``pytest --durations=0``), longest first.
Each file's tests run on one worker (``--dist loadfile``, files in the order collected with
``--no-loadscope-reorder``); handing the longest files out first lets the workers end together
(longest-processing-time-first), where a long file collected last keeps one worker busy while
the other waits."""


LONGEST_FIRST_SLOW = ("test_exact_friction.py", "test_stick.py", "test_consistent.py",
                      "test_library.py", "test_ga_periodic.py", "test_compare.py",
                      "test_working_set.py", "test_ga_margin.py", "test_constant_torque.py")
"""The same for the slow part (``pytest -m slow``), whose long files are others."""


def pytest_collection_modifyitems(config, items):
    """The files of :data:`LONGEST_FIRST` (:data:`LONGEST_FIRST_SLOW` for ``-m slow``) first,
    in its order; the others after them as collected (the order of the tests within a file is
    kept)."""
    slow = config.getoption("markexpr", "").strip() == "slow"
    rank = {name: position for position, name in
            enumerate(LONGEST_FIRST_SLOW if slow else LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def pytest_configure(config):
    """Ctrl-C as in a terminal, in the test process and in every xdist worker: a suite started
    from a shell's background job (``cmd &``, nohup) inherits SIGINT ignored, and the tests of
    interrupts would wait for a KeyboardInterrupt that never comes."""
    if signal.getsignal(signal.SIGINT) in (signal.SIG_IGN, signal.SIG_DFL):
        signal.signal(signal.SIGINT, signal.default_int_handler)


class StatesAt:
    """The trajectory interface (``states_at``, ``.step``, ``.robot``) of a Solution, seen from
    outside ocp as the GA's result is; it records the times it was asked for."""

    def __init__(self, solution: ocp.Solution) -> None:
        self.solution, self.step, self.robot = solution, solution.step, solution.robot
        self.times: list[np.ndarray] = []

    def states_at(self, t):
        self.times.append(np.array(t, dtype=float))
        return self.solution.states_at(t)


@pytest.fixture
def interpreted_fitness(monkeypatch):
    """The GA's fitness in CasADi's virtual machine (``PRISMATIC_BIPED_CACHE=off``) for one
    test, whose fitness kernels (a user's terms, a differenced J_TC) no other test compiles: on
    a cold cache each would cost 5 to 12 s of gcc beside the other worker. The VM and the
    compiled kernel agree to 1e-12 (tests/test_ga_speed.py). The kernels are cached per
    process, so they are dropped before and after it: no VM kernel outlives the test, and the
    next test loads its compiled ones again."""
    kernel._single.cache_clear()
    kernel.batch_kernel.cache_clear()
    monkeypatch.setenv(CACHE_VARIABLE, "off")
    yield
    kernel._single.cache_clear()
    kernel.batch_kernel.cache_clear()


@pytest.fixture(scope="session")
def robot() -> ocp.Robot:
    return ocp.Robot.paper()


@pytest.fixture(scope="session")
def step() -> ocp.Step:
    return ocp.Step.paper()


@pytest.fixture(scope="session")
def paper_solutions(step, robot) -> dict[str, ocp.Solution]:
    """The three solves of the paper's step the issue names, on the default mesh."""
    return {
        "energy": ocp.solve(ocp.Problem(robot, step, "energy")),
        "torque_change": ocp.solve(ocp.Problem(robot, step, "torque_change")),
        "height_100mm": ocp.solve(ocp.Problem(robot, step, "energy", 0.100)),
    }
