"""Exact Coulomb friction in the collocation (docs/model.md §10) and the multi-start solve."""

from __future__ import annotations

import dataclasses
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np
import pytest

import ocp
from ocp.collocation import Layout, Phases
from ocp.solver import detect_phases, phase_mesh

STEP = ocp.Step.preset("consistent")
ROBOT = ocp.Robot.consistent()


@pytest.fixture(scope="module")
def min_energy() -> ocp.Solution:
    """The consistent minimum CE with exact friction, 40 intervals asked."""
    return ocp.solve(ocp.Problem(ROBOT, STEP, "energy", periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=40))


@pytest.fixture(scope="module")
def low_walk() -> ocp.Solution:
    return ocp.solve(ocp.Problem(ROBOT, STEP, "energy", 0.100, periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=40))


class _Walk:
    """A trajectory whose joint velocity changes sign where we say: x from -L/2 at constant
    speed, y chosen so that l̇ = (x ẋ + y ẏ) / l has the sign of sin(2 π f t)."""

    def __init__(self, switches: list[float]):
        self.step, self.robot, self.switches = STEP, ROBOT, np.array(switches)

    def states_at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        speed = STEP.length / STEP.duration
        x = -STEP.length / 2 + speed * t
        # l² = x² + y²: make d(l²)/dt ∝ Π (t - t_s), y from it (the sign of l̇ is that product's)
        sign_product = np.prod([t - s for s in self.switches], axis=0)
        y = np.sqrt(0.3**2 - x**2 + 1e-3 * np.cumsum(sign_product) * (t[1] - t[0]
                                                                        if t.size > 1 else 0))
        yd = np.gradient(y, t) if t.size > 1 else np.zeros_like(t)
        zeros = np.zeros_like(t)
        return np.stack([x, y, zeros + speed, yd, zeros, zeros]), np.stack([zeros, zeros])


def test_detected_phases_follow_the_sign_of_the_joint_velocity():
    signs, bounds = detect_phases(_Walk([0.2, 0.5]))
    assert signs == (1, -1, 1)
    np.testing.assert_allclose(bounds, [0.0, 0.25, 0.625, 1.0], atol=2e-3)


def test_a_flicker_shorter_than_the_shortest_phase_is_merged():
    signs, bounds = detect_phases(_Walk([0.4, 0.405]))     # 5 ms of the other sign
    assert signs == (-1,) or signs == (1,)
    assert len(bounds) == 2
    kept_signs, _ = detect_phases(_Walk([0.4, 0.405]), shortest=0.0)
    assert len(kept_signs) == 3


def test_phase_mesh_keeps_each_phase_whole():
    mesh, nodes = phase_mesh(np.array([0.0, 0.1, 1.0]), 40)
    assert nodes[0] == 0 and nodes[-1] == mesh.size - 1 == 40
    np.testing.assert_allclose(mesh[list(nodes)], [0.0, 0.1, 1.0], atol=1e-15)
    assert nodes[1] >= 4                                    # at least PHASE_INTERVALS per phase
    assert np.all(np.diff(mesh) > 0)


def test_bad_phases_and_signs_are_refused():
    with pytest.raises(ValueError, match="phase signs"):
        Phases((1, 2), (0, 2, 4))
    with pytest.raises(ValueError, match="phase nodes"):
        Phases((1, -1), (0, 3, 3))
    with pytest.raises(ValueError, match="friction = 'none'"):
        ocp.collocation.transcription(np.linspace(0, 1, 5), "legendre", 3, "none", phases=Phases((1,), (0, 4)))
    with pytest.raises(ValueError, match="friction_sign"):
        ocp.solve(ocp.Problem(ROBOT, STEP, friction_sign="sgn"))
    with pytest.raises(ValueError, match="starts"):
        ocp.solve(ocp.Problem(ROBOT, STEP), ocp.DirectCollocation(starts=0))
    with pytest.raises(ValueError, match="initial_guess"):
        ocp.solve(ocp.Problem(ROBOT, STEP), initial_guess=[])
    with pytest.raises(ValueError, match="durations"):
        Layout(2, 3, 1).pack(np.zeros((6, 2, 4)), np.zeros(6), np.zeros((2, 2)))


@pytest.mark.slow
def test_exact_friction_is_plus_or_minus_the_coulomb_force(min_energy):
    solution = min_energy
    assert solution.success and solution.friction_sign == "exact"
    t = np.linspace(0.0, STEP.duration, 4001)
    state, jerk = solution.states_at(t)
    signs = solution.friction_sign_at(t)
    values = ocp.model.model("joint").evaluate(state, jerk, ROBOT, signs)
    np.testing.assert_array_equal(np.abs(values["friction_force"]), ROBOT.friction_force)
    # the joint velocity never runs against its phase's friction sign (beyond the tolerance)
    assert np.all(values["friction_velocity"] * signs >= -1e-6)
    # the motor torque is r (m (ẍ sin θ + ÿ cos θ + g cos θ) + σ F_c), by hand
    x, y, _, _, xdd, ydd = state
    length = np.hypot(x, y)
    by_hand = ROBOT.pinion_radius * (ROBOT.mass * (xdd * x + (ydd + ROBOT.gravity) * y) / length
                                     + signs * ROBOT.friction_force)
    np.testing.assert_allclose(solution.sample(4001)["prismatic_torque"], by_hand, atol=1e-12)
    # at a switch the joint is at rest
    for switch in solution.switch_times:
        state, jerk = solution.states_at(np.array([switch]))
        velocity = ocp.model.model("joint").evaluate(state, jerk, ROBOT)["friction_velocity"]
        assert abs(velocity[0]) < 1e-6


@pytest.mark.slow
def test_the_consistent_walk_meets_every_constraint_on_the_dense_grid(min_energy):
    samples = min_energy.sample(8001)
    g = ROBOT.gravity
    assert np.all(samples["ydd"] + g >= ROBOT.contact_margin * g - 1e-6)           # force margin
    assert np.max(np.abs(samples["zmp"])) <= ROBOT.zmp_limit + 1e-9                 # ZMP in sole
    assert np.max(np.abs(samples["ankle_torque"])) <= ROBOT.ankle_torque_max + 1e-6
    assert np.max(np.abs(samples["prismatic_torque"])) <= ROBOT.prismatic_torque_max + 1e-6
    assert abs(samples["yd"][0] - samples["yd"][-1]) < 1e-9                          # continuity
    assert min_energy.loopholes == ()
    assert min_energy.violations == {}


@pytest.mark.slow
def test_reported_cost_equals_an_independent_quadrature(min_energy, low_walk):
    for solution in (min_energy, low_walk):
        energy, _ = ocp.accuracy.independent_quadrature(solution, 40001)
        assert energy == pytest.approx(solution.energy, rel=1e-3)


@pytest.mark.slow
def test_exact_energy_converges_with_the_mesh(low_walk):
    finer = ocp.solve(ocp.Problem(ROBOT, STEP, "energy", 0.100, periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=80))
    assert finer.success and low_walk.success
    assert finer.energy == pytest.approx(low_walk.energy, rel=1e-3)


def test_smooth_sign_is_not_the_exact_one(low_walk):
    """The ε of tanh moves J; the exact problem has none (a test that the option does anything)."""
    smooth = ocp.solve(ocp.Problem(ROBOT, STEP, "energy", 0.100, periodic_vertical_velocity=True), ocp.DirectCollocation(intervals=40))
    assert smooth.friction_sign == "smooth" and smooth.switch_times.size == 0
    assert abs(smooth.energy / low_walk.energy - 1) > 1e-3


def test_an_exact_solution_restarts_from_its_own_phases(low_walk):
    again = ocp.solve(ocp.Problem(ROBOT, STEP, "energy", 0.100, periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=40), initial_guess=low_walk)
    assert again.phase_signs == low_walk.phase_signs
    assert all(stage.friction_smoothing == 0.0 for stage in again.stages)  # no smooth solve
    assert again.energy == pytest.approx(low_walk.energy, rel=1e-6)


@pytest.mark.slow
def test_refine_and_dense_repair_keep_the_phase_boundaries(low_walk):
    finer_mesh = np.sort(np.concatenate([low_walk.transcription.mesh,
                                         (low_walk.transcription.mesh[:-1]
                                          + low_walk.transcription.mesh[1:]) / 2]))
    again = ocp.solver.resolve_on_mesh(low_walk, finer_mesh)
    assert again.intervals == 2 * low_walk.intervals
    np.testing.assert_allclose(again.switch_times, low_walk.switch_times, atol=1e-3)
    assert again.energy == pytest.approx(low_walk.energy, rel=1e-3)


@pytest.mark.slow
def test_multi_start_returns_the_best_of_its_starts():
    robot = ocp.Robot.paper()
    solution = ocp.solve(ocp.Problem(robot, ocp.Step.paper()), ocp.DirectCollocation(intervals=20, starts=3))
    optima = solution.local_optima
    assert [o.start for o in optima if o.start == "default"] == ["default"]
    assert len(optima) == 3
    assert solution.energy == optima[0].energy                 # best first
    objectives = [o.objective for o in optima if o.success]
    assert objectives == sorted(objectives)
    if objectives:                                             # the best success, if any
        assert solution.energy == min(objectives)
    levels = ocp.solver.spread_starts(ocp.Step.paper(), robot, None, 2)
    np.testing.assert_allclose(levels, 0.1 + (np.sqrt(0.4**2 - 0.035**2) - 0.1) * np.array(
        [0.25, 0.75]))
    assert {o.start for o in optima} == {"default"} | {f"height {v:.3f} m" for v in levels}
    assert ocp.solver.spread_starts(ocp.Step.paper(), robot, 0.2, 3) == []
    single = ocp.solve(ocp.Problem(robot, ocp.Step.paper()), ocp.DirectCollocation(intervals=20))
    assert single.local_optima == ()
    assert solution.energy <= single.energy + 1e-12


@pytest.mark.slow
def test_given_starts_come_first():
    robot = ocp.Robot.paper()
    first = ocp.solve(ocp.Problem(robot, ocp.Step.paper()), ocp.DirectCollocation(intervals=20))
    solution = ocp.solve(ocp.Problem(robot, ocp.Step.paper()), ocp.DirectCollocation(intervals=20, starts=2), initial_guess=[first, None])
    assert sorted(o.start for o in solution.local_optima) == ["guess 1", "guess 2"]


class RecordingPool(ProcessPoolExecutor):
    """A process pool that counts the jobs submitted to it."""

    def __init__(self, workers):
        super().__init__(workers)
        self.submitted = 0

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        return super().submit(fn, *args, **kwargs)


def test_starts_solved_on_a_process_pool_end_as_in_this_process():
    problem = ocp.Problem(ocp.Robot.paper(), ocp.Step.paper(), "torque_change")
    method = ocp.DirectCollocation(intervals=12, starts=3)
    here = ocp.solve(problem, method)
    with RecordingPool(1) as pool:
        there = ocp.solve(problem, method, executor=pool)
    assert pool.submitted == 2                     # the second and third starts went to the pool
    assert there.local_optima == here.local_optima          # every start's end, bit for bit
    assert len(here.local_optima) == 3
    assert there.objective == here.objective and np.array_equal(there.w, here.w)
    # an executor that never begins its jobs: they are taken back and solved here, not awaited
    idle = IdleExecutor()
    taken_back = ocp.solve(problem, method, executor=idle)
    assert len(idle.futures) == 2 and all(future.cancelled() for future in idle.futures)
    assert taken_back.local_optima == here.local_optima


class NeverBegun(Future):
    def result(self, timeout=None):
        raise AssertionError("awaited a job the executor never began")


class IdleExecutor:
    """Accepts jobs and never runs them."""

    def __init__(self):
        self.futures = []

    def submit(self, fn, /, *args, **kwargs):
        self.futures.append(NeverBegun())
        return self.futures[-1]


def test_exact_solution_survives_the_results_file(tmp_path, low_walk):
    import compare

    path = tmp_path / "exact.h5"
    compare.save(path, low_walk)
    (back,) = compare.load(path).runs.values()
    assert back.friction_sign == "exact"
    assert back.phase_signs == low_walk.phase_signs
    np.testing.assert_allclose(back.switch_times, low_walk.switch_times, rtol=0, atol=1e-15)
    assert back.energy == low_walk.energy
    assert back.success == low_walk.success
    with_optima = dataclasses.replace(low_walk, local_optima=(
        ocp.solution.LocalOptimum("default", 1.0, 1.0, 2.0, True, "Solve_Succeeded"),))
    compare.save(path, with_optima)
    (back,) = compare.load(path).runs.values()
    assert back.local_optima == with_optima.local_optima


def test_a_joint_at_rest_has_no_phases_and_the_smooth_solution_is_exact():
    """With the paper's friction argument a constant height has v = ẏ cos θ = 0: no friction acts,
    and the exact solve returns the smooth one instead of fitting a sign to round-off."""
    robot = ocp.Robot.paper()
    exact = ocp.solve(ocp.Problem(robot, ocp.Step.paper(), "energy", 0.1, friction_sign="exact"), ocp.DirectCollocation(intervals=20))
    smooth = ocp.solve(ocp.Problem(robot, ocp.Step.paper(), "energy", 0.1), ocp.DirectCollocation(intervals=20))
    assert exact.friction_sign == "smooth"
    assert exact.energy == pytest.approx(smooth.energy, rel=1e-9)
    assert detect_phases(smooth) == ((), pytest.approx(np.array([0.0, 1.0])))


def test_more_guesses_than_starts_is_refused():
    with pytest.raises(ValueError, match="initial_guess has 2 starts but method.starts = 1"):
        ocp.solve(ocp.Problem(ROBOT, STEP), initial_guess=[None, None])


def test_radau_imposes_rest_at_the_switch(low_walk):
    radau = ocp.solve(ocp.Problem(ROBOT, STEP, "energy", 0.100, periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=40, scheme="radau"), initial_guess=low_walk)
    assert radau.success
    assert radau.energy == pytest.approx(low_walk.energy, rel=2e-3)
    for switch in radau.switch_times:
        state, jerk = radau.states_at(np.array([switch]))
        assert abs(ocp.model.model("joint").evaluate(state, jerk, ROBOT)["friction_velocity"][0]) < 1e-6


def test_an_exact_guess_for_another_step_time(low_walk):
    shorter = ocp.solve(ocp.Problem(ROBOT, STEP.replace(duration=0.6), "energy", 0.100, periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=40), initial_guess=low_walk)
    assert shorter.success, shorter.failure
    assert shorter.mesh_times[-1] == pytest.approx(0.6)
    assert np.all(np.diff(shorter.mesh_times) > 0)


@pytest.mark.slow
def test_a_fine_exact_solve_also_carries_the_phases_of_a_coarse_one():
    """Above 40 intervals, with no guess, one more start: the 40-interval solve's phases on the
    asked mesh; the best end is returned and both are listed."""
    robot = ocp.Robot.paper(friction="joint")
    problem = ocp.Problem(robot, ocp.Step.paper(), height=0.125, friction_sign="exact")
    solution = ocp.solve(problem, ocp.DirectCollocation(intervals=44))
    labels = [optimum.start for optimum in solution.local_optima]
    assert sorted(labels) == ["default", "phases of 40 intervals"]
    best = min(o.objective for o in solution.local_optima if o.success)
    assert solution.success and solution.objective == best
    single = ocp.solve(problem, ocp.DirectCollocation(intervals=44, coarse_phases=False))
    assert single.local_optima == ()
    assert ocp.solve(problem, ocp.DirectCollocation(intervals=40)).local_optima == ()
