"""The generation loop: determinism, parallel = serial, history, elitism, re-use of costs."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import ga
import ocp
from ga.engine import run
from ga.operators import Uniform
from ga.schedule import Schedule
from ga.selection import NormalizedGeometric

STEP, ROBOT = ocp.Step.paper(), ocp.Robot.paper()


class Counting:
    """A sphere cost that records every batch it is given."""

    def __init__(self):
        self.batches = []

    def __call__(self, genes):
        self.batches.append(genes.copy())
        return np.sum((genes - 0.3) ** 2, axis=1)


def sphere_run(seed, generations=30, schedule=None):
    cost = Counting()
    record = run(cost, np.zeros(4), np.ones(4), 20, schedule or Schedule.gaot(),
                 NormalizedGeometric(0.08), generations,
                 np.random.default_rng(seed))
    return record, cost


def test_sphere_converges_and_best_never_rises():
    record, cost = sphere_run(0, generations=60)
    best = record.history[:, 1]
    assert record.history.shape == (60, 4)
    assert np.array_equal(record.history[:, 0], np.arange(1, 61))
    assert np.all(np.diff(best) <= 0)
    assert best[-1] < 1e-3
    assert record.evaluations == sum(len(b) for b in cost.batches)


def test_children_equal_to_a_parent_are_not_evaluated():
    record, cost = sphere_run(1)
    per_generation = [len(b) for b in cost.batches[1:]]
    # at most 12 crossover children + 18 mutants are new per generation
    assert record.evaluations <= 20 + 29 * 30
    assert sum(per_generation) < 29 * 30
    for batch in cost.batches:
        assert len(np.unique(batch, axis=0)) == len(batch)          # never twice in a batch


def test_operators_can_be_switched_off_or_reweighted():
    schedule = Schedule.gaot()
    assert schedule.counts == {"arithmetic": 2, "heuristic": 2, "simple": 2, "boundary": 4,
                               "multi_non_uniform": 6, "non_uniform": 4, "uniform": 4}
    mutation_only = schedule
    for name in ("arithmetic", "heuristic", "simple"):
        mutation_only = mutation_only.replace(name, count=0)
    record, cost = sphere_run(2, schedule=mutation_only)
    assert record.evaluations <= 20 + 29 * 18
    more = schedule.replace("uniform", operator=Uniform(), count=10)
    assert more.counts["uniform"] == 10
    with pytest.raises(ValueError, match="name"):
        schedule.replace("gaussian", count=1)
    with pytest.raises(ValueError, match="count"):
        schedule.replace("uniform", count=-1)


def test_same_seed_same_run_and_serial_equals_threads():
    first = ga.optimize(STEP, ROBOT, seed=3, generations=12)
    again = ga.optimize(STEP, ROBOT, seed=3, generations=12)
    other = ga.optimize(STEP, ROBOT, seed=4, generations=12)
    assert np.array_equal(first.genes, again.genes)
    assert np.array_equal(first.history, again.history)
    assert not np.array_equal(first.genes, other.genes)
    with ThreadPoolExecutor(2) as pool:
        threaded = ga.optimize(STEP, ROBOT, seed=3, generations=12, executor=pool)
    assert np.array_equal(first.genes, threaded.genes)
    assert np.array_equal(first.history, threaded.history)
    assert first.evaluations == threaded.evaluations


def test_paper_run_history_and_feasible_best():
    result = ga.optimize(STEP, ROBOT, cost="energy", seed=0)
    assert result.history.shape == (50, 4)
    assert np.all(np.diff(result.history[:, 1]) <= 0)
    assert result.history[-1, 1] == pytest.approx(result.value)
    assert result.success and result.penalty == 0
    assert result.value == pytest.approx(result.energy)
    samples = result.sample(2001)
    assert tuple(samples) == ocp.SAMPLE_FIELDS
    assert np.max(np.abs(samples["zmp"])) <= ROBOT.zmp_limit
    assert samples["x"][0] == pytest.approx(-STEP.length / 2)
    assert samples["x"][-1] == pytest.approx(STEP.length / 2)
    assert result.evaluations < 80 + 49 * 30
    assert 1 <= result.converged_generation() <= 50
    assert result.wall_time > 0.0  # measured, not asserted: see benchmarks/ga.py


def test_process_pool_gives_the_serial_run():
    from concurrent.futures import ProcessPoolExecutor

    serial = ga.optimize(STEP, ROBOT, seed=5, generations=6)
    with ProcessPoolExecutor(2) as pool:
        parallel = ga.optimize(STEP, ROBOT, seed=5, generations=6, executor=pool)
    assert np.array_equal(serial.genes, parallel.genes)
    assert np.array_equal(serial.history, parallel.history)
