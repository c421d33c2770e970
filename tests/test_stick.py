"""Stick phases of exact Coulomb friction (sign 0: the joint at rest, the friction anywhere within
±F_c; docs/model.md §10)."""

from __future__ import annotations

import numpy as np
import pytest

import compare
import ocp
from ocp.collocation import Layout, Phases
from ocp.exact import (EXACT_REST_SPEED, detect_phases, phase_mesh, resolve_jumps)
from ocp.model import for_robot
from ocp.one_mesh import SolveShape, solve_on_mesh
from ocp.phases import direction_conditions

CONSISTENT = ocp.Problem.consistent()
HOLDING = CONSISTENT.robot.replace(friction_force=20.0)   # F_c above the leg's load m g cos θ
REACH = 0.398                                             # m, the leg nearly at full length


class _Circle:
    """The mass on a circle of radius REACH about the ankle at a constant angular speed: the
    joint rests (l̇ ≡ 0) and the load along the leg is m (g cos θ − l θ̇²) ≈ 17.1 N."""

    def __init__(self, robot: ocp.Robot):
        self.step, self.robot = CONSISTENT.step, robot
        half = np.arcsin(self.step.length / 2 / REACH)
        self.angle, self.rate = -half, 2 * half / self.step.duration

    def states_at(self, t):
        theta = self.angle + self.rate * np.atleast_1d(np.asarray(t, dtype=float))
        w = self.rate
        state = np.stack([REACH * np.sin(theta), REACH * np.cos(theta),
                          REACH * w * np.cos(theta), -REACH * w * np.sin(theta),
                          -REACH * w**2 * np.sin(theta), -REACH * w**2 * np.cos(theta)])
        return state, np.zeros((2, theta.size))


def _values(solution: ocp.Solution, samples: int = 4001) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, solution.step.duration, samples)
    values = for_robot(solution.robot).evaluate(*solution.states_at(t), solution.robot,
                                               solution.friction_sign_at(t))
    values["fraction"] = solution.friction_sign_at(t)
    return values


def test_a_resting_joint_sticks_where_the_friction_can_hold_its_load():
    circle = _Circle(HOLDING)
    load = for_robot(HOLDING).evaluate(*circle.states_at(np.linspace(0, 0.8, 5)), HOLDING)
    assert np.all(np.abs(load["joint_velocity"]) < 1e-12)
    assert np.all(load["prismatic_force"] - load["friction_force"] < HOLDING.friction_force)
    signs, bounds = detect_phases(circle, stick=True)
    assert signs == (0,)
    np.testing.assert_array_equal(bounds, [0.0, 1.0])
    # without stick phases, or with a friction below the load, a joint at rest is no phase
    assert detect_phases(circle)[0] == ()
    assert detect_phases(_Circle(CONSISTENT.robot), stick=True)[0] == ()


class _Dip(_Circle):
    """:class:`_Circle` with the leg shortened and extended again by 0.1 mm over 1 % of the step
    at its middle: a short sink and rise between two rests."""

    def position(self, t):
        theta = self.angle + self.rate * t
        phase = np.clip((t - 0.4) / 0.008, 0.0, 1.0)
        length = REACH - 1e-4 * (1 - np.cos(2 * np.pi * phase)) / 2
        return np.stack([length * np.sin(theta), length * np.cos(theta)])

    def states_at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        h = 1e-5
        at = [self.position(t + k * h) for k in (-1, 0, 1)]
        velocity = (at[2] - at[0]) / (2 * h)
        acceleration = (at[2] - 2 * at[1] + at[0]) / h**2
        return np.concatenate([at[1], velocity, acceleration]), np.zeros((2, t.size))


def test_a_short_motion_between_two_rests_is_kept_as_its_own_phases():
    signs, bounds = detect_phases(_Dip(HOLDING), stick=True)
    assert signs == (0, -1, 1, 0)            # each sliding run 0.5 % of the step, kept
    np.testing.assert_allclose(bounds[1:4], [0.5, 0.505, 0.51], atol=1e-3)
    # without stick phases the rests take the signs of the motion next to them
    signs, bounds = detect_phases(_Dip(HOLDING))
    assert signs == (-1, 1) and bounds[1] == pytest.approx(0.505, abs=1e-3)


@pytest.fixture(scope="module")
def holding() -> ocp.Solution:
    """The minimum CE with F_c = 20 N (above the leg's load) and no periodic ẏ, one stick
    phase over the whole step: the mass swings about the ankle on a leg of fixed length."""
    problem = CONSISTENT.replace(robot=HOLDING, periodic_vertical_velocity=False)
    shape = SolveShape(problem, ocp.DirectCollocation(intervals=40))
    return solve_on_mesh(shape, np.linspace(0.0, 1.0, 41), Phases((0,), (0, 40)), None,
                         [HOLDING.friction_smoothing])


def test_a_stuck_leg_holding_a_load_below_f_c_needs_no_motor_force(holding):
    stuck = holding
    assert stuck.success, stuck.failure
    assert stuck.phase_signs == (0,)
    values = _values(stuck)
    # l̇ = 0 between the points too (the dense check), the leg's length constant
    assert np.max(np.abs(values["joint_velocity"])) <= ocp.solution.dense_tolerance()
    assert np.ptp(values["leg_length"]) < 1e-6
    # the friction takes the load: within ±F_c, off its bound, the motor force nearly zero
    assert np.all(np.abs(values["fraction"]) < 1.0)
    load = values["prismatic_force"] - values["friction_force"]
    np.testing.assert_allclose(values["fraction"], -load / HOLDING.friction_force, atol=2e-3)
    assert np.max(np.abs(values["prismatic_force"])) < 0.01 * np.max(np.abs(load))
    frictions = stuck.transcription.layout.frictions(stuck.w)
    assert frictions.size == 40 and np.all(np.abs(frictions) < 1.0)


def test_the_friction_at_rest_is_what_the_stuck_walk_saves(holding):
    # the same walk with the friction at its bound −F_c (a sliding phase at rest) costs
    # ½ r² ∫ (F_c − load)² more on the motor; stuck, the motor's share of J_CE is nearly zero
    values = _values(holding)
    load = values["prismatic_force"] - values["friction_force"]
    t = np.linspace(0.0, holding.step.duration, load.size)
    radius = HOLDING.pinion_radius
    motor = 0.5 * np.trapezoid(values["prismatic_torque"]**2, t)
    at_bound = 0.5 * radius**2 * np.trapezoid((load - HOLDING.friction_force)**2, t)
    assert at_bound > 0.5 * radius**2 * (HOLDING.friction_force - 17.2)**2 * t[-1]
    assert motor < 1e-4 * at_bound
    assert holding.energy < 0.01 * at_bound


def test_detection_and_the_nlp_rest_on_the_radau_points_too():
    problem = CONSISTENT.replace(robot=HOLDING, periodic_vertical_velocity=False)
    shape = SolveShape(problem, ocp.DirectCollocation(intervals=30, scheme="radau"))
    solution = solve_on_mesh(shape, np.linspace(0.0, 1.0, 31), Phases((0,), (0, 30)), None,
                             [HOLDING.friction_smoothing])
    assert solution.converged, solution.failure
    assert np.max(np.abs(_values(solution)["joint_velocity"])) < 1e-5


def test_the_direction_rows_of_a_switch_next_to_a_stick_phase():
    # rows: three points of phase +1, a node of phase 0, its switch row with the other sign
    signs, kind = direction_conditions(np.array([1.0, 1.0, 1.0, 0.0, 1.0]),
                                       np.array([False, False, True, True, True]),
                                       np.array([4]), np.array([3]))
    np.testing.assert_array_equal(kind, [1, 1, 1, 0, -1])   # v = 0 at the node, once
    # a stick phase imposes nothing at points other than its nodes
    _, kind = direction_conditions(np.array([0.0, 0.0]), np.array([False, True]),
                                   np.array([], int), np.array([], int))
    np.testing.assert_array_equal(kind, [-1, 0])


def test_bad_stick_input_is_refused():
    with pytest.raises(ValueError, match="stick_phases"):
        ocp.DirectCollocation(stick_phases="yes")
    with pytest.raises(ValueError, match="stick"):
        detect_phases(_Circle(HOLDING), stick=1.5)
    with pytest.raises(ValueError, match="rest_speed"):
        detect_phases(_Circle(HOLDING), stick=True, rest_speed=-1.0)
    with pytest.raises(ValueError, match="phase signs"):
        Phases((0, 2), (0, 2, 4))
    with pytest.raises(ValueError, match="frictions"):
        Layout(2, 3, 1, 2).pack(np.zeros((6, 2, 4)), np.zeros(6), np.zeros((2, 2)), [0.8],
                                [0.0])


@pytest.mark.slow
def test_on_the_papers_step_a_stick_phase_where_the_joint_rests_gives_the_same_j():
    """The consistent minimum CE rests at full reach for most of the step with the friction
    holding 12 of its ~17 N: a stick phase there binds at −F_c and J is today's."""
    sliding = ocp.solve(CONSISTENT, ocp.DirectCollocation(stick_phases=False))
    assert sliding.success and _slides_only(sliding)
    # the phases with the rest made a stick phase, whatever the load (the detection would not:
    # the load is above F_c, where a sliding phase rests as cheaply)
    t = np.linspace(0.0, sliding.step.duration, 4001)
    values = for_robot(sliding.robot).evaluate(*sliding.states_at(t), sliding.robot)
    sign = np.where(np.abs(values["friction_velocity"]) <= EXACT_REST_SPEED, 0,
                    np.sign(values["friction_velocity"])).astype(int)
    cuts = np.flatnonzero(np.diff(sign)) + 1
    signs = tuple(int(sign[a]) for a in np.concatenate([[0], cuts]))
    bounds = np.concatenate([[0.0], t[cuts] / sliding.step.duration, [1.0]])
    assert 0 in signs and len(signs) <= 4
    mesh, nodes = phase_mesh(bounds, 40)
    stuck = resolve_jumps(solve_on_mesh(SolveShape(CONSISTENT, ocp.DirectCollocation()), mesh,
                                        Phases(signs, nodes), sliding,
                                        [CONSISTENT.robot.friction_smoothing]))
    assert stuck.success, stuck.failure
    assert stuck.energy == pytest.approx(sliding.energy, rel=2e-3)
    frictions = stuck.transcription.layout.frictions(stuck.w)
    assert np.all(frictions < -0.999)                  # the bound binds, helping the motor
    # and ocp.solve with stick phases detects none here: the same J as without
    assert ocp.solve(CONSISTENT).energy == pytest.approx(sliding.energy, rel=1e-6)


def _slides_only(solution: ocp.Solution) -> bool:
    return 0 not in solution.phase_signs


def test_a_results_file_keeps_the_stick_phase_and_its_friction(holding, tmp_path):
    path = tmp_path / "stick.h5"
    compare.save(path, holding)
    (loaded,) = compare.load(path).runs.values()
    assert loaded.phase_signs == (0,)
    t = np.linspace(0.0, holding.step.duration, 101)
    np.testing.assert_array_equal(loaded.friction_sign_at(t), holding.friction_sign_at(t))
    assert loaded.energy == holding.energy and loaded.success == holding.success


@pytest.mark.slow
def test_where_the_friction_can_hold_the_rest_a_stick_phase_lowers_j():
    """F_c = 20 N, above the leg's load, and a 2 N m motor (so that the leg can still be
    extended against the friction): the sliding optimum rests with the friction at −F_c, the
    motor pulling the difference; stuck, the friction takes the load."""
    robot = CONSISTENT.robot.replace(friction_force=20.0, prismatic_torque_max=2.0)
    problem = CONSISTENT.replace(robot=robot)
    sliding = ocp.solve(problem, ocp.DirectCollocation(stick_phases=False))
    assert sliding.success and _slides_only(sliding)
    stuck = ocp.solve(problem, initial_guess=sliding)
    assert stuck.success, stuck.failure
    assert 0 in stuck.phase_signs
    assert stuck.energy < 0.7 * sliding.energy
    t = np.linspace(0.0, stuck.step.duration, 2001)
    fraction = stuck.friction_sign_at(t)
    assert np.all(np.abs(fraction) <= 1.0) and np.any(np.abs(fraction) < 0.95)
