"""The minimum-TC reference: the cheapest walk of zero torque change (ocp.constant_torque)."""

from __future__ import annotations

import numpy as np
import pytest

import ocp
from ocp.constant_torque import FEASIBILITY_TOLERANCE, constant_torque_walk, forward_dynamics


@pytest.fixture(scope="module")
def consistent() -> tuple[ocp.Step, ocp.Robot]:
    return ocp.Step.preset("consistent"), ocp.Robot.consistent()


@pytest.fixture(scope="module")
def walk(consistent) -> ocp.ConstantTorqueWalk:
    step, robot = consistent
    return constant_torque_walk(step, robot, steps=200)


def test_forward_dynamics_inverts_the_model(consistent):
    _, robot = consistent
    rng = np.random.default_rng(3)
    dynamics = forward_dynamics(robot.friction)
    for _ in range(20):
        position_velocity = np.array([rng.uniform(-0.05, 0.05), rng.uniform(0.1, 0.39),
                                      rng.normal(0, 0.3), rng.normal(0, 0.3)])
        torques = np.array([rng.normal(0, 0.5), rng.uniform(5, 30)])
        acceleration = np.asarray(dynamics(position_velocity, torques, robot.vector())).ravel()
        out = ocp.model.model(robot.friction).evaluate(
            np.concatenate([position_velocity, acceleration])[:, None], None, robot,
            friction_sign=0.0)
        np.testing.assert_allclose([out["ankle_torque"][0], out["prismatic_force"][0]], torques,
                                   rtol=1e-12, atol=1e-12)


def test_a_mass_over_the_ankle_held_by_m_g_stays_at_rest(consistent):
    _, robot = consistent
    weight = robot.mass * robot.gravity
    dynamics = forward_dynamics(robot.friction)
    at_rest = np.asarray(dynamics([0.0, 0.3, 0.0, 0.0], [0.0, weight], robot.vector())).ravel()
    np.testing.assert_allclose(at_rest, 0.0, atol=1e-14)
    pushed = np.asarray(dynamics([0.0, 0.3, 0.0, 0.0], [0.0, weight + robot.mass * 2.0],
                                 robot.vector())).ravel()
    np.testing.assert_allclose(pushed, [0.0, 2.0], atol=1e-13)          # ÿ = ΔF / m


def test_the_walk_has_constant_torques_and_meets_the_consistent_problem(walk, consistent):
    step, robot = consistent
    assert walk.success, walk.status
    samples = walk.sample(4001)
    assert np.ptp(samples["ankle_torque"]) < 1e-9
    coulomb = robot.pinion_radius * robot.friction_force
    motor = robot.pinion_radius * walk.leg_force + np.array([-coulomb, coulomb])
    # the motor torque takes exactly the two values r (F ± F_c): constant between the switches
    distance = np.min(np.abs(samples["prismatic_torque"][:, None] - motor[None, :]), axis=1)
    assert np.max(distance) < 1e-9
    assert {-1.0, 1.0} <= set(np.sign(samples["prismatic_torque"] - robot.pinion_radius
                                      * walk.leg_force))
    np.testing.assert_allclose([samples["x"][0], samples["x"][-1]],
                               [-step.length / 2, step.length / 2], atol=1e-9)
    np.testing.assert_allclose(samples["xd"][-1], samples["xd"][0], atol=1e-8)
    np.testing.assert_allclose(samples["y"][-1], samples["y"][0], atol=1e-9)
    np.testing.assert_allclose(samples["yd"][-1], samples["yd"][0], atol=1e-8)
    normal = samples["ydd"] + robot.gravity                 # the path constraints, as success
    tolerance = FEASIBILITY_TOLERANCE                       # defines them (Ipopt's accuracy)
    assert np.min(normal) >= robot.contact_margin * robot.gravity - tolerance
    assert np.max(np.abs(samples["zmp"])) <= robot.zmp_limit
    assert np.max(np.abs(samples["prismatic_torque"])) <= robot.prismatic_torque_max + tolerance
    assert np.max(np.hypot(samples["x"], samples["y"])) <= robot.leg_length_max + tolerance
    assert walk.torque_change == 0.0


def test_the_energy_equals_an_independent_quadrature_of_the_sampled_torques(walk):
    samples = walk.sample(40001)
    rate = 0.5 * (samples["ankle_torque"] ** 2 + samples["prismatic_torque"] ** 2)
    independent = np.trapezoid(rate, samples["t"])
    assert independent == pytest.approx(walk.energy, rel=1e-4)


def test_the_energy_converges_in_steps_and_in_epsilon(walk, consistent):
    step, robot = consistent
    coarse = constant_torque_walk(step, robot, steps=100, starts=1)
    sharper = constant_torque_walk(step, robot, steps=200, starts=1, smoothing=1e-4)
    assert coarse.success and sharper.success
    assert coarse.energy == pytest.approx(walk.energy, rel=1e-6)
    assert sharper.energy == pytest.approx(walk.energy, rel=1e-6)
    # the smoothed objective is what moves with ε, not the walk's exact J_CE
    assert abs(sharper.energy_smoothed - walk.energy) < abs(walk.energy_smoothed - walk.energy)


@pytest.mark.slow
def test_it_is_no_cheaper_than_the_free_minimum_ce_and_records_every_start(walk, consistent):
    step, robot = consistent
    free = ocp.solve(ocp.Problem(robot, step, "energy", periodic_vertical_velocity=True))
    assert free.converged and not free.violations      # feasible (its smooth J: not a success)
    assert walk.energy > free.energy                  # a restriction of the free problem
    labels = [label for label, _, _ in walk.local_optima]
    assert len(labels) == 4 and labels[-1] == "best start on 200 steps"
    assert walk.local_optima[-1][1] == walk.energy


def test_an_impossible_torque_limit_fails_loudly(consistent):
    step, robot = consistent
    weak = robot.replace(prismatic_torque_max=0.3)        # below r (m g + F_c) = 1.17 N m
    result = constant_torque_walk(step, weak, steps=100, starts=1,
                                  ipopt_options={"ipopt.max_iter": 60})
    assert not result.success
    assert result.status


@pytest.mark.parametrize("changes, message", [
    ({"steps": 101}, "steps = 101 is not allowed: must be even"),
    ({"steps": 4}, "steps = 4 is out of range"),
    ({"smoothing": 0.0}, "smoothing = 0.0 is out of range"),
    ({"starts": 0}, "starts = 0 is out of range"),
    ({"periodic_vertical_velocity": "yes"}, "periodic_vertical_velocity"),
    ({"ipopt_options": {"ipopt.tol": -1}}, "ipopt"),
])
def test_bad_input_is_named(consistent, changes, message):
    step, robot = consistent
    with pytest.raises(ValueError, match=message):
        constant_torque_walk(step, robot, **changes)


def test_a_step_out_of_reach_and_wrong_types_are_refused(consistent):
    step, robot = consistent
    with pytest.raises(ValueError, match="reach|leg"):
        constant_torque_walk(ocp.Step(1.0, 0.8), robot)
    with pytest.raises(ValueError, match="step must be an ocp.Step"):
        constant_torque_walk((0.07, 0.8), robot)
    with pytest.raises(ValueError, match="robot must be an ocp.Robot"):
        constant_torque_walk(step, {"mass": 1.75})
