"""``ga.optimize`` input checks, constant height, torque change and ``ga.refine_genes``."""

import dataclasses

import numpy as np
import pytest

import ga
import ocp
from ga.gene_refinement import ACCEPTED
from ocp.ipopt import SUCCESS

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""

STEP, ROBOT = ocp.Step.paper(), ocp.Robot.paper()
CONFIG = ocp.parameters.load_preset()["ga"]


@pytest.mark.parametrize("changes, match", [
    ({"step": 0.07}, "step = 0.07"),
    ({"robot": "paper"}, "robot = 'paper'"),
    ({"cost": "speed"}, r"cost = 'speed' is not allowed: use one of \('energy', 'torque_change'\)"),
    ({"height": 0.05}, r"height = 0.05 is out of range: allowed \[0.1, 0.3985\]"),
    ({"height": 0.5}, "height = 0.5 is out of range"),
    ({"population": 1}, r"population = 1 is out of range: allowed integers 2 to 10000000"),
    ({"population": True}, "population = True is out of range"),
    ({"population": 80.0}, "population = 80.0"),
    ({"generations": 0}, r"generations = 0 is out of range: allowed integers 1 to 1000000"),
    ({"seed": -1}, r"seed = -1 is out of range: allowed integers 0 to 9223372036854775807"),
    ({"seed": 1.5}, "seed = 1.5"),
    ({"executor": "threads"}, "executor = 'threads' is not allowed"),
    ({"friction_sign": 1}, "friction_sign = 1 is not allowed"),
    ({"schedule": [1]}, "schedule = "),
    ({"selection": 0.08}, "selection = 0.08"),
    ({"bounds": {}}, "bounds = "),
    ({"quadrature": 10}, "quadrature = 10"),
    ({"penalty": -1.0}, r"penalty = -1.0 is out of range: allowed \[0, inf\)"),
    ({"penalty": np.inf}, "penalty = inf is out of range"),
    ({"penalty": True}, "penalty = True is out of range"),
])
def test_bad_input_raises_before_running(changes, match):
    arguments = {"step": STEP, "robot": ROBOT, **changes}
    with pytest.raises(ValueError, match=match):
        ga.api.optimize_with(**arguments)


def test_optimize_takes_a_problem_and_settings():
    with pytest.raises(ValueError, match="problem = .*ocp.Problem"):
        ga.optimize(STEP)
    with pytest.raises(ValueError, match="settings = 'paper' is not allowed: pass a ga.GASettings"):
        ga.optimize(ocp.Problem(ROBOT, STEP), "paper")


def test_unreachable_step_raises():
    with pytest.raises(ValueError, match="Step.length"):
        ga.optimize(ocp.Problem(ROBOT, STEP.replace(length=0.9)))


def test_constant_height_run_keeps_the_height():
    result = ga.optimize(ocp.Problem(ROBOT, STEP, "energy", 0.125), ga.GASettings.preset('paper', generations=20), seed=1)
    assert result.genes[0] == 0.125 and result.genes[3] == 1.0 and result.genes[6] == 1.0
    assert np.allclose(result.sample(501)["y"], 0.125)
    assert result.height == 0.125 and result.gene_names == ga.GENE_NAMES
    assert result.bounds.free.sum() == 5


def test_torque_change_run_reports_both_costs():
    result = ga.optimize(ocp.Problem(ROBOT, STEP, "torque_change"), ga.GASettings.preset('paper', population=30, generations=10), seed=0)
    assert result.cost == "torque_change" and result.objective == result.torque_change
    assert result.value == pytest.approx(result.torque_change + result.penalty)  # ranked by J_TC
    assert result.history.shape == (10, 4) and result.history[-1, 1] == result.value
    both = ga.fitness.Fitness.from_config(STEP, ROBOT, "energy", CONFIG)(result.genes)
    assert (result.energy, result.torque_change) == (both.energy[0], both.torque_change[0])
    exact = ga.optimize(ocp.Problem(ROBOT, STEP, friction_sign="exact"), ga.GASettings.preset('paper', population=20, generations=5), seed=0)
    sign = ga.fitness.Fitness.from_config(STEP, ROBOT, "energy", CONFIG, exact_sign=True)(exact.genes)
    smooth = ga.fitness.Fitness.from_config(STEP, ROBOT, "energy", CONFIG)(exact.genes)
    assert exact.energy == sign.energy[0] != smooth.energy[0]       # J_CE with sgn, not tanh
    assert exact.torque_change == smooth.torque_change[0]           # J_TC always with tanh


def test_refine_starts_from_the_ga_and_does_not_get_worse():
    settings = ga.GASettings.preset('paper', generations=20)
    result = ga.optimize(ocp.Problem(ROBOT, STEP), settings, seed=2)
    local = ga.refine_genes(result, settings)
    assert local.start_objective == pytest.approx(result.energy)
    assert local.objective <= local.start_objective * (1 + 1e-9)
    assert local.nlp_objective == pytest.approx(local.objective, rel=1e-6)
    assert np.all(local.constraint_max <= 1e-5)
    assert result.bounds.contains(local.genes)
    assert local.status in ACCEPTED and local.iterations > 0 and local.rounds >= 1
    assert local.success == (local.status == SUCCESS
                             and bool(np.all(local.constraint_max <= CONFIG["refine_tolerance"])))
    with pytest.raises(ValueError, match="start = "):
        ga.refine_genes(result.genes, settings)
    with pytest.raises(ValueError, match="cost = "):
        ga.refine_genes(result, settings, cost="speed")


def test_states_at_is_the_exact_trajectory_in_the_solution_layout():
    result = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', population=10, generations=2), seed=0)
    t = np.linspace(0.0, STEP.duration, 9)
    state, jerk = result.states_at(t)
    assert state.shape == (6, 9) and jerk.shape == (2, 9)
    exact_state, exact_jerk = ga.genes.polynomials(result.genes, STEP).states(t)
    assert np.array_equal(state, exact_state[0]) and np.array_equal(jerk, exact_jerk[0])
    genes = result.genes_by_name()
    assert state[0, [0, -1]] == pytest.approx([-STEP.length / 2, STEP.length / 2], abs=1e-14)
    assert state[1, [0, -1]] == pytest.approx([genes["y0"]] * 2, abs=1e-14)
    assert state[2, [0, -1]] == pytest.approx([genes["xd0"]] * 2, abs=1e-13)
    one_state, one_jerk = result.states_at([genes["t1"]])
    assert one_state[:2, 0] == pytest.approx([genes["x1"], genes["k1"] * genes["y0"]], abs=1e-14)
    assert np.allclose(jerk[1], one_jerk[1, 0])                  # y is a cubic
    edges, _ = result.states_at([-1e-13, STEP.duration * (1 + 1e-13)])  # round-off at the ends
    assert np.allclose(edges, state[:, [0, -1]], rtol=1e-9, atol=1e-12)
    samples = result.sample(9)
    for i, name in enumerate(ocp.STATE):
        assert np.array_equal(samples[name], state[i])
    for bad, match in (([0.1, np.nan], r"t = nan is out of range: allowed \[0, 0.8\] s"),
                       ([0.2, -0.01], r"t = -0.01 is out of range: allowed \[0, 0.8\] s"),
                       ([0.81], r"t = 0.81 is out of range"),
                       ([np.inf], r"t = inf is out of range"),
                       (np.zeros((2, 2)), r"t has shape \(2, 2\)")):
        with pytest.raises(ValueError, match=match):
            result.states_at(bad)


def test_sample_rejects_bad_n():
    result = ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', population=10, generations=2), seed=0)
    with pytest.raises(ValueError, match="n = 1 is out of range"):
        result.sample(1)
    with pytest.raises(ValueError, match="tolerance = -0.1 is out of range"):
        result.converged_generation(-0.1)


def test_the_refinement_takes_the_ga_s_settings_and_reads_no_preset(monkeypatch):
    settings = ga.GASettings.preset("paper", population=10, generations=2)
    result = ga.optimize(ocp.Problem.preset("paper", robot=ROBOT, step=STEP), settings, seed=0)
    assert result.preset == "paper"
    with pytest.raises(TypeError, match="settings"):
        ga.refine_genes(result)                                     # no default: the GA's own
    with pytest.raises(ValueError, match="settings = 'paper' is not allowed"):
        ga.refine_genes(result, "paper")
    monkeypatch.setattr(ga.GASettings, "preset",
                        classmethod(lambda cls, *args, **kwargs: pytest.fail("preset read")))
    elsewhere = dataclasses.replace(result, preset="no_such_preset")
    local = ga.refine_genes(elsewhere, settings, ipopt_options={"max_iter": 0})
    assert local.start_objective == pytest.approx(result.energy)
    monkeypatch.undo()
    with pytest.raises(ValueError, match="other_preset"):
        ga.GASettings.preset("other_preset")
    with pytest.raises(ValueError, match="no_such_preset"):
        ga.optimize(ocp.Problem.preset("no_such_preset", robot=ROBOT, step=STEP), ga.GASettings.preset("no_such_preset", generations=2))


def test_refine_rejects_unknown_ipopt_options():
    settings = ga.GASettings.preset('paper', generations=3)
    best = ga.optimize(ocp.Problem(ROBOT, STEP), settings)
    with pytest.raises(ValueError, match="ipopt_options = .*rejected .*bogus_option"):
        ga.refine_genes(best, settings, ipopt_options={"bogus_option": 1})


def test_bounds_that_do_not_fit_the_step_fail_before_the_run():
    other = ga.GeneBounds.from_ranges(PAPER_RANGES, ocp.Step(0.3, 2.0))
    with pytest.raises(ValueError, match="bounds of t1 .* 0 < t1 < t2 < T = 0.8 s"):
        ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', bounds=other))
    wide_x = ga.GeneBounds.from_ranges(PAPER_RANGES, ocp.Step(0.3, 0.8))
    with pytest.raises(ValueError, match=r"bounds of x1 = \[-0.15, 0\] m are out of range"):
        ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', bounds=wide_x))
