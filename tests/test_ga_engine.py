"""The generation loop: determinism, parallel = serial, history, elitism, re-use of costs."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import ga
import ocp
from ga import engine
from ga.engine import run
from ga.operators import Heuristic, Uniform
from ga.schedule import Application, Schedule
from ga.selection import NormalizedGeometric

PAPER_GA = ocp.parameters.load_preset("paper")["ga"]
"""The paper's ``[ga]``."""

STEP, ROBOT = ocp.Step.paper(), ocp.Robot.paper()


def sphere(genes):
    """A cost computed gene by gene, so that it is bit-identical in any batch."""
    return sum((genes[:, k] - 0.3) ** 2 for k in range(genes.shape[1]))


class Counting:
    """The sphere cost, recording every batch it is given."""

    def __init__(self):
        self.batches = []

    def __call__(self, genes):
        self.batches.append(genes.copy())
        return sphere(genes)


class Audit:
    """An operator that checks, every time it runs, that its parents carry their own costs.

    It reads costs (so the engine evaluates them first) and wraps another operator.
    """

    arity = 2
    reads_costs = True

    def __init__(self, inner):
        self.inner, self.name = inner, f"audit_{inner.name}"
        self.calls = self.mismatches = 0

    def __call__(self, rng, parents, context):
        self.calls += 1
        self.mismatches += int(not np.array_equal(context.costs, sphere(parents)))
        return self.inner(rng, parents, context)


class Calls:
    """An operator that counts its calls."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name
        self.arity, self.reads_costs = inner.arity, inner.reads_costs
        self.calls = 0

    def __call__(self, rng, parents, context):
        self.calls += 1
        return self.inner(rng, parents, context)


def sphere_run(seed, generations=30, schedule=None):
    cost = Counting()
    record = run(cost, np.zeros(4), np.ones(4), 20, schedule or Schedule.gaot(PAPER_GA),
                 NormalizedGeometric(0.08), generations, np.random.default_rng(seed))
    return record, cost


def test_sphere_converges_and_best_never_rises():
    record, cost = sphere_run(0, generations=60)
    best = record.history[:, 1]
    assert record.history.shape == (60, 4)
    assert np.array_equal(record.history[:, 0], np.arange(1, 61))
    assert np.all(np.diff(best) <= 0)
    assert best[-1] < 1e-3
    assert record.evaluations == sum(len(b) for b in cost.batches)
    assert record.batches == len(cost.batches)
    assert np.array_equal(record.costs, sphere(record.population))   # costs belong to their genes


def audited_run(seed=1, generations=30, count=10):
    """A run whose only operator is the heuristic crossover, audited at every application.

    Its second child is always a copy of the better parent (and the first one a copy of the worse
    when every retry leaves the box), so the copies must keep their parents' costs, and the only
    vectors ever evaluated are the initial population and the new extrapolations: no vector twice.
    """
    audit = Audit(Heuristic(3))
    record, cost = sphere_run(seed, generations, Schedule((Application(audit, count),)))
    evaluated = np.vstack(cost.batches)
    repeated = evaluated.shape[0] - np.unique(evaluated, axis=0).shape[0]
    return record, audit, repeated, evaluated.shape[0]


def test_children_equal_to_a_parent_keep_its_cost_and_are_not_evaluated():
    record, audit, repeated, evaluated = audited_run()
    assert audit.calls == 29 * 10 and audit.mismatches == 0
    assert repeated == 0
    assert record.evaluations == evaluated <= 20 + 29 * 10           # one new child per crossover
    assert np.array_equal(record.costs, sphere(record.population))


@pytest.mark.parametrize("defect", ["re-evaluates", "copies the other parent's cost"])
def test_the_audit_catches_an_engine_that_loses_parent_costs(monkeypatch, defect):
    def re_evaluate(child, genes, costs, parents):
        return np.nan

    def other_parent(child, genes, costs, parents):
        for k, parent in enumerate(parents):
            if np.array_equal(child, genes[parent]):
                return costs[parents[len(parents) - 1 - k]]
        return np.nan

    monkeypatch.setattr(engine, "_keep_cost",
                        re_evaluate if defect == "re-evaluates" else other_parent)
    record, audit, repeated, _ = audited_run()
    if defect == "re-evaluates":
        assert repeated > 0
    else:
        assert audit.mismatches > 0


def test_operators_can_be_switched_off_or_reweighted():
    schedule = Schedule.gaot(PAPER_GA)
    assert schedule.counts == {"arithmetic": 2, "heuristic": 2, "simple": 2, "boundary": 4,
                               "multi_non_uniform": 6, "non_uniform": 4, "uniform": 4}
    crossovers = {name: Calls(a.operator) for name, a in zip(schedule.names, schedule.applications)
                  if name in ("arithmetic", "heuristic", "simple")}
    uniform = Calls(Uniform())
    changed = schedule.replace("uniform", operator=uniform, count=10)
    for name, operator in crossovers.items():
        changed = changed.replace(name, operator=operator, count=0)
    assert changed.counts["uniform"] == 10 and changed.names == schedule.names
    record, cost = sphere_run(2, generations=30, schedule=changed)
    assert uniform.calls == 29 * 10
    assert all(operator.calls == 0 for operator in crossovers.values())
    assert record.evaluations == sum(len(b) for b in cost.batches)
    with pytest.raises(ValueError, match="name"):
        schedule.replace("gaussian", count=1)
    with pytest.raises(ValueError, match="count of operator uniform = -1 is out of range"):
        schedule.replace("uniform", count=-1)
    with pytest.raises(ValueError, match="generations = 0 is out of range"):
        sphere_run(0, generations=0)


def test_same_seed_same_run_and_serial_equals_threads():
    first = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', generations=12), seed=3)
    again = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', generations=12), seed=3)
    other = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', generations=12), seed=4)
    assert np.array_equal(first.genes, again.genes)
    assert np.array_equal(first.history, again.history)
    assert not np.array_equal(first.genes, other.genes)
    with ThreadPoolExecutor(2) as pool:
        threaded = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', generations=12), seed=3, executor=pool)
    assert np.array_equal(first.genes, threaded.genes)
    assert np.array_equal(first.history, threaded.history)
    assert first.evaluations == threaded.evaluations


def test_paper_run_history_and_feasible_best():
    result = ga.optimize(ocp.Problem(ROBOT, STEP, "energy"), seed=0)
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
    assert 1 <= result.converged_generation() <= 50
    fitness = ga.fitness.Fitness.from_config(STEP, ROBOT, "energy", ocp.parameters.load_preset()["ga"])
    assert np.array_equal(result.population_costs, fitness(result.population).cost)


def test_process_pool_gives_the_serial_run():
    from concurrent.futures import ProcessPoolExecutor

    serial = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', generations=6), seed=5)
    with ProcessPoolExecutor(2) as pool:
        parallel = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', generations=6), seed=5, executor=pool)
    assert np.array_equal(serial.genes, parallel.genes)
    assert np.array_equal(serial.history, parallel.history)
