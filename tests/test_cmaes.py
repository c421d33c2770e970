"""CMA-ES on the GA's genes and fitness: seeded, within its budget and box, better than chance."""

import numpy as np
import pytest

import ga
import ocp
from ga.problem import Problem

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

STEP, ROBOT = ocp.Step.paper(), ocp.Robot.paper()


@pytest.fixture
def evaluated(monkeypatch):
    """Every batch of free genes the fitness is asked for."""
    batches = []
    costs = Problem.costs

    def recording(self, free_genes):
        batches.append(np.array(free_genes))
        return costs(self, free_genes)

    monkeypatch.setattr(Problem, "costs", recording)
    return batches


def test_a_seeded_run_is_reproducible_and_another_seed_differs():
    first, again, other = (ga.optimize_cmaes(ocp.Problem(ROBOT, STEP), evaluations=120, seed=seed)
                           for seed in (3, 3, 4))
    for field in ("genes", "history", "population", "population_costs"):
        assert np.array_equal(getattr(first, field), getattr(again, field)), field
    assert not np.array_equal(first.genes, other.genes)
    assert first.optimizer == "cmaes" and first.seed == 3


def test_numpy_global_random_state_is_left_as_it_was():
    np.random.seed(12)
    expected = np.random.random()
    np.random.seed(12)
    ga.optimize_cmaes(ocp.Problem(ROBOT, STEP), evaluations=32, seed=0)
    assert np.random.random() == expected


def test_the_budget_is_spent_exactly_and_every_sample_is_in_the_box(evaluated, monkeypatch):
    import cma

    asked = []
    ask = cma.CMAEvolutionStrategy.ask

    def recording(self, *args, **kwargs):
        samples = ask(self, *args, **kwargs)
        asked.append(np.array(samples))
        return samples

    monkeypatch.setattr(cma.CMAEvolutionStrategy, "ask", recording)
    result = ga.optimize_cmaes(ocp.Problem(ROBOT, STEP), evaluations=50, seed=1, population=16)
    raw = np.vstack(asked)                 # pycma's own samples, before any clipping of ours
    assert np.all(raw >= 0.0) and np.all(raw <= 1.0)
    sizes = [batch.shape[0] for batch in evaluated if batch.shape[0] > 1]
    assert sizes == [16, 16, 16, 2]                  # the last iteration takes what is left
    assert result.evaluations == 50
    genes = np.vstack(evaluated)
    bounds = result.bounds
    assert np.all(genes >= bounds.free_lower) and np.all(genes <= bounds.free_upper)
    assert result.history.shape == (4, 4)
    assert np.all(np.diff(result.history[:, 1]) <= 0)          # best so far never rises


def test_the_result_is_its_best_sample_with_the_ga_fitness():
    result = ga.optimize_cmaes(ocp.Problem(ROBOT, STEP, "torque_change"), evaluations=64, seed=2)
    assert result.cost == "torque_change"
    assert result.value == np.min(result.population_costs) == result.history[-1, 1]
    fitness = ga.fitness.Fitness.from_config(STEP, ROBOT, "torque_change", ocp.parameters.load_preset()["ga"])
    values = fitness(result.genes)
    assert values.cost[0] == result.value                     # the same fitness, penalty too
    assert result.torque_change == values.torque_change[0]


def test_a_constant_height_run_keeps_the_fixed_genes():
    result = ga.optimize_cmaes(ocp.Problem(ROBOT, STEP, "energy", 0.25), evaluations=48, seed=0)
    by_name = result.genes_by_name()
    assert by_name["y0"] == 0.25 and by_name["k1"] == by_name["k2"] == 1.0
    assert result.height == 0.25


@pytest.mark.parametrize("height, budget, seeds", [(0.25, 200, range(3)), (None, 1095, [0])])
def test_it_beats_random_search_at_the_same_budget(height, budget, seeds):
    """The easy constant-height problem (5 genes, 200 evaluations, three seeds) and the paper's
    8 genes at the GA's budget: CMA-ES's best is below the best of as many uniform samples of
    the same box (measured: 0.1899 against 0.1925 at 0.25 m; 0.115 against 0.189)."""
    bounds = ga.GeneBounds.from_ranges(PAPER_RANGES, STEP, height)
    problem = Problem(bounds, ga.fitness.Fitness.from_config(STEP, ROBOT, "energy",
                                                     ocp.parameters.load_preset()["ga"]))
    for seed in seeds:
        rng = np.random.default_rng(seed)
        samples = problem.lower + rng.random((budget, problem.lower.size)) * (
            problem.upper - problem.lower)
        chance = float(np.min(problem.costs(samples)))
        result = ga.optimize_cmaes(ocp.Problem(ROBOT, STEP, "energy", height), evaluations=budget, seed=seed)
        assert result.value <= chance, (seed, result.value, chance)


@pytest.mark.parametrize("keywords, message", [
    ({"evaluations": 10}, "evaluations = 10 is out of range"),
    ({"evaluations": 100, "population": 1}, "population = 1 is out of range"),
    ({"evaluations": 100, "sigma": 0.0}, "sigma = 0"),
    ({"evaluations": 100, "sigma": 1.5}, "sigma = 1.5"),
    ({"evaluations": 100, "seed": -1}, "seed = -1"),
    ({"evaluations": 100, "cost": "speed"}, "cost"),
])
def test_bad_input_is_refused_before_the_run(keywords, message, evaluated):
    with pytest.raises(ValueError, match=message):
        ga.optimize_cmaes(ocp.Problem(ROBOT, STEP, **{k: v for k, v in keywords.items() if k == "cost"}), **{k: v for k, v in keywords.items() if k != "cost"})
    assert evaluated == []


def test_every_seed_the_ga_accepts_is_accepted():
    from ga.cmaes import pycma_seed

    assert pycma_seed(0) == 1 and pycma_seed(2**32 - 2) == 2**32 - 1 and pycma_seed(2**32 - 1) == 1
    result = ga.optimize_cmaes(ocp.Problem(ROBOT, STEP), evaluations=16, seed=2**40)
    assert result.evaluations == 16 and result.seed == 2**40
