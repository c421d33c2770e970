"""The NLP stage by stage (``ocp.stagewise``) and fatrop beside Ipopt: the same NLP, the same
optimum, the solver each stage used, the fallback, the warm start on the guess's own mesh."""

import casadi as ca
import numpy as np
import pytest

import compare
import ocp
from ocp.solution import START_DEFAULT, START_OWN

PAPER = ocp.Problem.paper(cost="energy")
INTERVALS = 16


@pytest.fixture(scope="module")
def both_at_height():
    """The paper's 0.125 m walk by Ipopt and by fatrop on one mesh."""
    problem = PAPER.replace(height=0.125)
    return {solver: ocp.solve(problem, ocp.DirectCollocation(intervals=INTERVALS, solver=solver))
            for solver in ("ipopt", "fatrop", "auto")}


def _arguments(solution, problem):
    transcription = solution.transcription
    robot, step = problem.robot, problem.step
    lbx, ubx = transcription.variable_bounds(problem.height)
    lbg, ubg = transcription.constraint_bounds(problem.periodic_vertical_velocity, False)
    p = transcription.parameters(np.concatenate([robot.vector(), step.vector(), problem.weights]))
    return {"p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}


def test_the_stagewise_nlp_is_the_same_nlp_in_another_order():
    """At any point, the rewritten NLP's objective and rows are the original's (a row read at
    the interval's end instead of the next start included: equal on a feasible point, so
    checked at a solution), its variables stage by stage with the copies of the carried ones."""
    problem = ocp.Problem.consistent().replace(friction_sign="smooth")
    solution = ocp.solve(problem, ocp.DirectCollocation(intervals=INTERVALS, solver="ipopt"))
    graph = solution.transcription._graph
    stagewise = graph.stagewise()
    arguments = _arguments(solution, problem)
    original = ca.Function("original", [graph.stage_pieces["x"], graph.stage_pieces["p"]],
                           [graph.nlp.nlp["f"], graph.nlp.nlp["g"]])
    rewritten = ca.Function("rewritten", [stagewise.nlp["x"], stagewise.nlp["p"]],
                            [stagewise.nlp["f"], stagewise.nlp["g"]])
    f_old, g_old = (np.asarray(v).ravel() for v in original(solution.w, arguments["p"]))
    w_new = stagewise.to_stagewise(solution.w)
    f_new, g_new = (np.asarray(v).ravel() for v in rewritten(w_new, arguments["p"]))
    assert f_new[0] == pytest.approx(f_old[0], rel=1e-12)
    np.testing.assert_allclose(stagewise.row_values(g_new), g_old, atol=1e-9)
    np.testing.assert_array_equal(stagewise.from_stagewise(w_new), solution.w)
    # stage by stage: N stages with controls, the start state 6, later ones carry y, xd, yd
    structure = stagewise.structure
    assert structure["N"] == solution.intervals
    assert structure["nx"][0] == 6 and set(structure["nx"][1:]) == {9}
    assert structure["nu"][-1] == 0 and set(structure["nu"][:-1]) == {6 * 3 + 2}
    assert sum(structure["nx"]) + sum(structure["nu"]) == w_new.size


def test_phase_durations_are_carried_states_of_every_stage(low_walk_exact):
    stagewise = low_walk_exact.transcription._graph.stagewise()
    phases = len(low_walk_exact.phase_signs)
    assert stagewise.structure["nx"][0] == 6 + phases
    assert set(stagewise.structure["nx"][1:]) == {6 + 3 + phases}
    # the durations in the original order are the first stage's copies
    w = stagewise.to_stagewise(low_walk_exact.w)
    np.testing.assert_array_equal(stagewise.from_stagewise(w), low_walk_exact.w)


@pytest.fixture(scope="module")
def low_walk_exact():
    problem = ocp.Problem.consistent().replace(height=0.2)
    return ocp.solve(problem, ocp.DirectCollocation(intervals=INTERVALS, dense_repair=0))


def test_fatrop_reaches_ipopts_optimum_at_a_constant_height(both_at_height):
    ipopt, fatrop = both_at_height["ipopt"], both_at_height["fatrop"]
    assert ipopt.success and fatrop.success
    assert fatrop.energy == pytest.approx(ipopt.energy, rel=1e-7)
    assert [stage.solver for stage in ipopt.stages] == ["ipopt"]
    assert [stage.solver for stage in fatrop.stages] == ["fatrop"]
    # the paper's friction acts on ẏ cos θ ≡ 0: one stage, no continuation over ε
    assert len(fatrop.stages) == 1
    assert fatrop.stages[0].friction_smoothing == PAPER.robot.friction_smoothing
    samples = fatrop.sample(401)
    np.testing.assert_allclose(samples["y"], 0.125, atol=1e-9)


def test_auto_takes_fatrop_only_where_it_was_measured_faster(both_at_height):
    assert [stage.solver for stage in both_at_height["auto"].stages] == ["fatrop"]
    free = ocp.solve(PAPER, ocp.DirectCollocation(intervals=INTERVALS, dense_repair=0))
    assert {stage.solver for stage in free.stages} == {"ipopt"}
    assert len(free.stages) == len(ocp.solver.default_continuation(PAPER.robot))
    # an Ipopt option is asked of Ipopt
    given = ocp.solve(PAPER.replace(height=0.125), ocp.DirectCollocation(
        intervals=INTERVALS, ipopt_options={"tol": 1e-9}))
    assert [stage.solver for stage in given.stages] == ["ipopt"]


def test_auto_takes_ipopt_on_a_mesh_finer_than_fatrop_was_measured_on():
    from ocp.one_mesh import FATROP_MAX_INTERVALS, SolveShape, pick_solver

    shape = SolveShape(PAPER.replace(height=0.1), ocp.DirectCollocation())
    assert pick_solver(shape, None, FATROP_MAX_INTERVALS) == "fatrop"
    assert pick_solver(shape, None, FATROP_MAX_INTERVALS + 1) == "ipopt"
    assert pick_solver(SolveShape(shape.problem, ocp.DirectCollocation(solver="fatrop")), None,
                       10 * FATROP_MAX_INTERVALS) == "fatrop"      # asked for, not chosen
    from ocp.collocation import FATROP_OPTIONS
    assert 0 < FATROP_OPTIONS["max_iter"] <= 100        # a failing stage hands over early


def test_a_fatrop_stage_that_does_not_converge_is_solved_again_by_ipopt(monkeypatch):
    from ocp import collocation
    monkeypatch.setattr(collocation, "FATROP_OPTIONS", {"tol": 1e-8, "max_iter": 1})
    problem = PAPER.replace(height=0.11, step=ocp.Step(length=0.071, duration=0.8))
    solution = ocp.solve(problem, ocp.DirectCollocation(intervals=INTERVALS, solver="fatrop"))
    assert [stage.solver for stage in solution.stages] == ["fatrop", "ipopt"]
    assert solution.stages[0].status != "Solve_Succeeded"
    assert solution.success and solution.stages[-1].status == "Solve_Succeeded"


def test_solver_setting_is_checked():
    with pytest.raises(ValueError, match=r"solver.*'ipopt'"):
        ocp.DirectCollocation(solver="mumps")


def test_a_warm_start_takes_the_guesss_own_mesh_without_naming_it():
    method = ocp.DirectCollocation(intervals=INTERVALS, dense_repair=0)
    first = ocp.solve(PAPER, method)     # (a dense repair's NLP starts from the one before)
    assert first.start == START_DEFAULT
    neighbour = PAPER.replace(step=ocp.Step(length=0.0705, duration=0.8))
    again = ocp.solve(neighbour, method, initial_guess=first)
    assert again.start == START_OWN
    assert again.transcription is first.transcription          # nothing built, its duals used
    assert len(again.stages) >= 1 and again.stages[0].friction_smoothing == \
        PAPER.robot.friction_smoothing
    # another asked mesh (not the guess's with splits) is read at its own points
    other = ocp.solve(neighbour, ocp.DirectCollocation(intervals=INTERVALS - 3),
                      initial_guess=first)
    assert other.transcription is not first.transcription
    assert other.start != START_OWN


def test_the_stage_solver_and_the_start_are_stored(both_at_height, tmp_path):
    path = compare.save(tmp_path / "walk.h5", both_at_height["fatrop"], samples=101)
    loaded = compare.load(path)
    run = next(iter(loaded.runs.values()))
    assert [stage.solver for stage in run.stages] == ["fatrop"]
    assert run.start == START_DEFAULT
