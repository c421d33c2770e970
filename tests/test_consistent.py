"""The physically consistent problem: ground-force margin and actuator limits in the one model,
the preset that names the set, and what the collocation, the GA's fitness and ga.refine_genes see."""

import dataclasses
import math
import re

import numpy as np
import pytest

import ga
import ocp
from ocp.parameters import load_preset
from ocp.solution import dense_tolerance

INDEX = {name: i for i, name in enumerate(ocp.CONSTRAINTS)}


@pytest.fixture(scope="module")
def consistent() -> ocp.Robot:
    return ocp.Robot.consistent()


@pytest.fixture(scope="module")
def consistent_energy(step, consistent) -> ocp.Solution:
    return ocp.solve(ocp.Problem(consistent, step, "energy", periodic_vertical_velocity=True))


def _constraints(robot, state, jerk=None):
    values = ocp.model.for_robot(robot).evaluate(np.asarray(state, float)[:, None],
                                           None if jerk is None else np.asarray(jerk)[:, None],
                                           robot)
    return values["constraints"][:, 0], values


def test_the_preset_is_the_paper_with_the_switches_set(robot, consistent):
    assert consistent.friction == "joint"
    assert consistent.contact_margin == 0.1
    assert (consistent.ankle_torque_max, consistent.prismatic_torque_max) == (1.0, 1.2)
    unchanged = ("mass", "gravity", "zmp_limit", "leg_length_max", "height_min",
                 "friction_force", "pinion_radius", "friction_smoothing")
    assert all(getattr(consistent, name) == getattr(robot, name) for name in unchanged)
    assert load_preset("consistent")["problem"]["periodic_vertical_velocity"] is True
    assert load_preset("paper")["problem"]["periodic_vertical_velocity"] is False
    assert load_preset("consistent")["ga"] == load_preset("paper")["ga"]
    assert ocp.Step.preset("consistent") == ocp.Step.paper()


def test_the_paper_robot_has_no_margin_and_no_limits(robot):
    assert robot.contact_margin == 0.0
    assert math.isinf(robot.ankle_torque_max) and math.isinf(robot.prismatic_torque_max)
    # so the collocation imposes exactly the paper's five path constraints
    assert ocp.model.imposed_constraints(robot) == ("zmp_front", "zmp_back", "contact", "leg_length",
                                              "height")
    assert ocp.model.imposed_constraints(ocp.Robot.consistent()) == ocp.CONSTRAINTS


def test_force_margin_by_hand(robot):
    # mass over the ankle, falling at 0.95 g: normal force 0.05 m g
    state = [0.0, 0.2, 0.0, 0.0, 0.0, -0.95 * robot.gravity]
    paper, _ = _constraints(robot, state)
    assert paper[INDEX["contact"]] == pytest.approx(-0.05 * robot.gravity)   # allowed: >= 0
    margin, _ = _constraints(robot.replace(contact_margin=0.1), state)
    assert margin[INDEX["contact"]] == pytest.approx(0.05 * robot.gravity)   # 0.05 < 0.1 m g


def test_torque_limits_by_hand(robot):
    limited = robot.replace(ankle_torque_max=0.5, prismatic_torque_max=1.0, friction="none")
    # at rest at x = 0.03 m: tau = -m g x, f = m g cos(theta), tau_f = f r
    x, y = 0.03, 0.2
    values, outputs = _constraints(limited, [x, y, 0, 0, 0, 0])
    tau = -limited.mass * limited.gravity * x
    tau_f = limited.mass * limited.gravity * y / math.hypot(x, y) * limited.pinion_radius
    assert outputs["ankle_torque"][0] == pytest.approx(tau)
    assert values[INDEX["ankle_torque_upper"]] == pytest.approx(tau / 0.5 - 1)
    assert values[INDEX["ankle_torque_lower"]] == pytest.approx(-tau / 0.5 - 1)
    assert values[INDEX["prismatic_torque_upper"]] == pytest.approx(tau_f / 1.0 - 1)
    unlimited, _ = _constraints(robot, [x, y, 0, 0, 0, 0])
    assert np.all(unlimited[5:] == -1.0)   # inf: never active


@pytest.mark.parametrize("field", ["ankle_torque_max", "prismatic_torque_max"])
def test_limits_are_positive_or_inf(robot, field):
    assert getattr(robot.replace(**{field: math.inf}), field) == math.inf
    for bad in (0.0, -1.0, math.nan, -math.inf):
        with pytest.raises(ValueError, match=f"Robot.{field}"):
            robot.replace(**{field: bad})
    with pytest.raises(ValueError, match="Robot.contact_margin"):
        robot.replace(contact_margin=1.0)


def test_consistent_minimum_energy_walks(consistent_energy, consistent):
    solution = consistent_energy
    assert solution.converged and not solution.violations, solution.failure
    # the smooth sign switches within ε inside an interval: its J is not the walk's (exact
    # friction's is, docs/results.md)
    assert not solution.success and "not the integral of the walk" in solution.failure
    samples = solution.sample(4001)
    state, jerk = solution.states_at(samples["t"])
    constraints = ocp.model.for_robot(consistent).evaluate(state, jerk, consistent)["constraints"]
    assert constraints.max() <= dense_tolerance()
    g = consistent.gravity
    assert np.all(samples["ydd"] + g >= consistent.contact_margin * g - 1e-6)   # no flight
    assert np.max(np.abs(samples["ankle_torque"])) <= consistent.ankle_torque_max + 1e-6
    assert np.max(np.abs(samples["prismatic_torque"])) <= consistent.prismatic_torque_max + 1e-6
    assert np.max(np.abs(samples["zmp"])) <= consistent.zmp_limit + 1e-6
    assert samples["yd"][0] == pytest.approx(samples["yd"][-1], abs=1e-9)        # ẏ continuous


def test_consistent_energy_is_above_the_paper_loophole(consistent_energy, paper_solutions):
    # closing the loopholes can only cost energy (different friction argument, so only roughly)
    assert consistent_energy.energy > paper_solutions["energy"].energy


def test_ga_fitness_penalizes_a_broken_force_margin(step, robot):
    best = ga.optimize(ocp.Problem(robot, step), ga.GASettings.preset('paper', generations=5), seed=0)
    assert best.penalty == 0
    strict = robot.replace(contact_margin=0.9)       # only the contact row can change
    fitness = ga.fitness.Fitness(step, strict, "energy", ga.QuadratureRule.from_config(
        load_preset()["ga"]), float(load_preset()["ga"]["penalty"]))
    values = fitness(best.genes[None, :])
    assert values.penalty[0] > 0
    assert values.energy[0] == pytest.approx(best.energy, rel=1e-12)        # same J, new penalty


def test_gene_refinement_keeps_the_force_margin(step, robot):
    margin = robot.replace(contact_margin=0.6)
    settings = ga.GASettings.preset('paper', generations=10)
    start = ga.optimize(ocp.Problem(margin, step), settings, seed=0)
    refined = ga.refine_genes(start, settings)
    assert refined.constraint_max[INDEX["contact"]] <= float(load_preset()["ga"]["refine_tolerance"])


@pytest.mark.slow
def test_cli_solve_consistent(capsys):
    from compare import cli

    assert cli.main(["solve", "--consistent", "--intervals", "20"]) in (0, 1)
    out = capsys.readouterr().out
    assert "flight 0.0 %" in out
    jump = float(re.search(r"yd\(0\) - yd\(T\) = ([-+][0-9.]+) m/s", out).group(1))
    assert abs(jump) < 1e-4


@pytest.fixture(scope="module")
def consistent_comparison():
    """The consistent comparison on a small grid: two heights, 20 intervals."""
    from compare.reproduction import comparison_of, run_both, run_names

    from compare.settings import Study

    study = Study.preset("consistent")
    assert (study.problem.step, study.problem.robot) == (ocp.Step.preset("consistent"),
                                                         ocp.Robot.consistent())
    heights = [0.100, 0.398]
    runs = run_both(study, heights, intervals=20)
    return runs, comparison_of(runs, run_names(heights), study)


@pytest.mark.slow
def test_the_consistent_comparison_solves_the_consistent_problem(consistent_comparison):
    runs, table = consistent_comparison
    for name in ("energy", "torque_change", "height_100mm"):
        solution = runs[("collocation", name)]
        assert solution.periodic_vertical_velocity and solution.friction_sign == "exact"
        assert solution.robot == ocp.Robot.consistent()
    assert len(runs[("collocation", "energy")].local_optima) == 2      # [comparison] starts = 2
    assert runs[("ga", "energy")].preset == "consistent"
    # both methods' reductions against TC use the cheapest walk of zero torque change
    assert table.torque_change_baseline == "constant_torque"
    reference = ocp.constant_torque_walk(ocp.Step.preset("consistent"), ocp.Robot.consistent())
    assert table.torque_change_baseline_success and reference.success
    baseline = reference.energy
    assert table.torque_change_baseline_energy == pytest.approx(baseline, rel=1e-9)
    # a global minimum of J_TC (0); the collocation's minimum TC on its coarse mesh is not
    assert runs[("collocation", "torque_change")].torque_change > reference.torque_change == 0
    for method in ("ga", "collocation"):
        energy = runs[(method, "energy")].energy
        assert table.reductions[method].vs_torque_change == pytest.approx(1 - energy / baseline)


@pytest.mark.slow
def test_the_consistent_part_survives_the_results_file(consistent_comparison, tmp_path):
    import compare

    runs, table = consistent_comparison
    paper = compare.Reproduction(ocp.Robot.paper(), ocp.Step.paper(), {}, table)
    inner = compare.Reproduction(ocp.Robot.consistent(), ocp.Step.preset("consistent"), runs, table)
    path = compare.save(tmp_path / "both.h5", dataclasses.replace(paper, consistent=inner))
    back = compare.load(path).consistent
    assert back.robot == ocp.Robot.consistent()
    assert back.comparison.torque_change_baseline == "constant_torque"
    assert back.comparison.torque_change_baseline_energy == table.torque_change_baseline_energy
    assert back.comparison.torque_change_baseline_success
    assert back.comparison.preset == "consistent"
    loaded = back.runs[("collocation", "energy")]
    assert loaded.switch_times.tolist() == runs[("collocation", "energy")].switch_times.tolist()
    assert loaded.local_optima == runs[("collocation", "energy")].local_optima


def test_a_bad_torque_change_baseline_is_refused():
    from compare.settings import Study

    comparison = Study.preset("consistent").comparison
    with pytest.raises(ValueError, match="torque_change_baseline = 'best' is not allowed: use "
                                         "one of \\('own', 'ga_polynomial', 'constant_torque'\\)"):
        comparison.replace(torque_change_baseline="best")


def test_cli_ga_consistent_runs_from_the_consistent_preset(tmp_path, capsys):
    import compare
    from compare import cli

    out = tmp_path / "ga.h5"
    assert cli.main(["ga", "--consistent", "--generations", "3", "--out", str(out)]) in (0, 1)
    printed = capsys.readouterr().out
    assert "yd(0) = yd(T) imposed: y(t) is the quartic" in printed
    jump = float(re.search(r"yd\(0\) - yd\(T\) = ([-+][0-9.]+) m/s", printed).group(1))
    assert jump == 0
    run = compare.load(out).runs[("ga", "energy")]
    assert run.preset == "consistent" and run.robot == ocp.Robot.consistent()
    assert run.periodic_vertical_velocity is True
    sign = load_preset("consistent")["problem"].get("friction_sign", "smooth")
    assert run.exact_sign == (sign == "exact")
    cli.main(["ga", "--generations", "3"])
    assert "quartic" not in capsys.readouterr().out                # the paper's keeps the cubic


def test_the_paper_loopholes_are_said_in_words(paper_solutions, consistent_energy):
    free = paper_solutions["energy"].loopholes
    assert any(w.startswith("flies") for w in free) and any(w.startswith("jumps") for w in free)
    assert paper_solutions["height_100mm"].loopholes == ()       # walks on the ground, no jump
    assert consistent_energy.loopholes == ()


@pytest.mark.slow
def test_cli_says_the_loopholes(capsys):
    from compare import cli

    cli.main(["solve", "--intervals", "20"])
    assert "LOOPHOLES of the paper's problem: it flies" in capsys.readouterr().out
    cli.main(["solve", "--intervals", "20", "--height", "0.1"])
    assert "LOOPHOLES" not in capsys.readouterr().out
