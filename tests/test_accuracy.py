"""Error estimates, dense constraint checks and mesh refinement of collocation solutions."""

import numpy as np
import pytest

import ocp
from ocp.accuracy import MECHANICAL_STATE, constraint_violation, estimate_error, refine_mesh

TIGHT = {"tol": 1e-10}


@pytest.fixture(scope="module")
def constant_height(step, robot):
    """The 100 mm constant-height step on coarse meshes and a 16 times finer reference."""
    meshes = {n: ocp.solve(ocp.Problem(robot, step, "energy", 0.100), ocp.DirectCollocation(intervals=n, ipopt_options=TIGHT))
              for n in (10, 20, 40)}
    reference = ocp.solve(ocp.Problem(robot, step, "energy", 0.100), ocp.DirectCollocation(intervals=160, ipopt_options=TIGHT))
    return meshes, reference


def _real_error(solution, reference, scale, points=21):
    n = solution.intervals
    t = np.linspace(0.0, solution.step.duration, n * points + 1)[:-1].reshape(n, points)
    rows = [ocp.STATE.index(name) for name in MECHANICAL_STATE]
    a, _ = solution.states_at(t.ravel())
    b, _ = reference.states_at(t.ravel())
    return (np.abs(a[rows] - b[rows]) / scale[:, None]).reshape(len(rows), n, points).max(axis=(0, 2))


def test_estimate_bounds_the_error_on_every_interval(constant_height):
    meshes, reference = constant_height
    for n in (10, 20):
        estimate = estimate_error(meshes[n])
        real = _real_error(meshes[n], reference, estimate.scale)
        assert estimate.interval_error.shape == (n,)
        assert np.all(estimate.interval_error >= real), (n, estimate.interval_error / real)
        assert estimate.max_error < 2.0 * real.max()  # and it is not a wild over-estimate


def test_estimate_falls_at_the_order_of_the_scheme(constant_height):
    meshes, _ = constant_height
    errors = [estimate_error(meshes[n]).max_error for n in (10, 20, 40)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # piecewise-constant jerk: order 2 at least (measured about 2.9 here)
    assert np.all(rates > 2.0), rates


def test_refinement_reaches_the_tolerance(step, robot):
    start = ocp.solve(ocp.Problem(robot, step, "energy", 0.100), ocp.DirectCollocation(intervals=10))
    result = refine_mesh(start, tolerance=1e-4)
    assert result.converged and result.solution.success
    final = result.solution
    assert final.interval_error is not None and final.interval_error.max() <= 1e-4
    assert final.intervals > 10 and [h[0] for h in result.history][0] == 10
    assert final.energy == pytest.approx(start.energy, rel=1e-3)


def test_dense_constraint_check(paper_solutions, robot):
    height = constraint_violation(paper_solutions["height_100mm"])
    assert height.shape == (len(ocp.CONSTRAINTS), 40)
    assert np.all(height <= 1e-7)
    # the free minimum-CE step rides its ZMP and contact constraints: values near zero are
    # reported per interval, a violation between the imposed points shows as a positive entry
    free = constraint_violation(paper_solutions["energy"])
    # it flies (contact constraint active, ÿ + g = 0) and keeps the ZMP constraint to 1e-6
    # between the imposed points; the leg overshoots its length by micrometres there, reported
    assert abs(np.max(free[ocp.CONSTRAINTS.index("contact")])) < 1e-5
    assert np.max(free[[ocp.CONSTRAINTS.index("zmp_front"), ocp.CONSTRAINTS.index("zmp_back")]]) < 1e-6
    leg = np.max(free[ocp.CONSTRAINTS.index("leg_length")])
    assert -1e-9 < leg < 1e-5
    assert np.array_equal(paper_solutions["energy"].constraint_max, free.max(axis=1))


@pytest.mark.parametrize("call, message", [
    (lambda s: refine_mesh(s, tolerance=0.0), r"tolerance = 0.0 is out of range: allowed \(0, 1\)"),
    (lambda s: refine_mesh(s, tolerance=1e-6, max_rounds=0), "max_rounds = 0 is out of range"),
    (lambda s: refine_mesh(s, max_intervals=1001), r"max_intervals = 1001 is out of range"),
    (lambda s: estimate_error(s, points_per_interval=1), "points_per_interval = 1"),
    (lambda s: estimate_error(3.0), "solution = float"),
])
def test_accuracy_errors(paper_solutions, call, message):
    with pytest.raises(ValueError, match=message):
        call(paper_solutions["height_100mm"])


def test_a_long_mesh_is_named_by_its_size_in_its_error():
    from ocp.mesh import check_mesh

    with pytest.raises(ValueError) as error:
        check_mesh(np.linspace(0.0, 1.0, 2561))
    message = str(error.value)
    assert message == "mesh = <2561 nodes from 0 to 1>: expected 2 to 2001 finite nodes from 0 to 1"
    with pytest.raises(ValueError, match=r"mesh = \(0.0, 0.5, 0.4\): nodes must rise"):
        check_mesh((0.0, 0.5, 0.4))


class Still:
    """At rest at height ``h`` over the ankle: τ = 0, τ_f = m g r, all rates constant."""

    def __init__(self, robot, step, height):
        self.robot, self.step, self.height = robot, step, height

    def states_at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        state = np.zeros((6, t.size))
        state[1] = self.height
        return state, np.zeros((2, t.size))


def test_independent_quadrature_of_a_known_trajectory(robot, step):
    energy, torque_change = ocp.accuracy.independent_quadrature(Still(robot, step, 0.2), n=11)
    weight_torque = robot.mass * robot.gravity * robot.pinion_radius
    assert energy == pytest.approx(0.5 * weight_torque**2 * step.duration, rel=1e-14)
    assert torque_change == 0.0


def test_independent_quadrature_of_samples_agrees_with_states_at(paper_solutions):
    class Sampled:
        def __init__(self, solution):
            self.solution, self.robot = solution, solution.robot

        def sample(self, n):
            return self.solution.sample(n)

    solution = paper_solutions["torque_change"]
    exact = ocp.accuracy.independent_quadrature(solution)
    sampled = ocp.accuracy.independent_quadrature(Sampled(solution))
    assert sampled[0] == exact[0]                      # the same states at the same times
    assert sampled[1] == pytest.approx(exact[1], rel=1e-2)   # jerk: differentiated, smeared at nodes
    assert exact == pytest.approx((solution.energy, solution.torque_change), rel=5e-3)
    with pytest.raises(ValueError, match="robot"):
        ocp.accuracy.independent_quadrature(Still(None, solution.step, 0.2))
    with pytest.raises(ValueError, match="trajectory = float"):
        ocp.accuracy.independent_quadrature(3.0, robot=solution.robot)


def test_walk_integrals_of_a_known_trajectory(robot, step):
    still = Still(robot, step, 0.2)
    energy, torque_change = ocp.integrals.walk_integrals(still, points=4)
    weight_torque = robot.mass * robot.gravity * robot.pinion_radius
    assert energy == pytest.approx(0.5 * weight_torque**2 * step.duration, rel=1e-13)
    assert torque_change == 0.0
    with pytest.raises(ValueError, match="points = 1 is out of range"):
        ocp.integrals.walk_integrals(still, points=1)


def test_every_reported_J_against_the_integral_of_its_walk(paper_solutions):
    # a walk of smooth friction that never switches: its J are its integrals
    gaps = ocp.integrals.integral_gap(paper_solutions["height_100mm"])
    assert abs(gaps["energy"]) < 1e-8 and abs(gaps["torque_change"]) < 1e-6
    # Gauss on the mesh intervals is the trapezoid of 200,001 points, where both resolve
    dense = ocp.accuracy.independent_quadrature(paper_solutions["torque_change"], n=200001)
    walk = ocp.integrals.walk_integrals(paper_solutions["torque_change"])
    assert walk == pytest.approx(dense, rel=1e-6)
    # the paper's free minimum CE: the collocation's quadrature misses the smoothed friction's
    # sharp switches inside its intervals, so its reported J is not its walk's (docs/model.md §5)
    free = ocp.integrals.integral_gap(paper_solutions["energy"])
    assert free["energy"] < -1e-3 and free["torque_change"] > 0.1
