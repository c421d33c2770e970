"""``ocp.solve`` on the paper's step: convergence, constraints between knots, accuracy, errors."""

import casadi as ca
import numpy as np
import pytest

import ocp
from conftest import StatesAt

ZMP_TOLERANCE = 1e-6   # m, on samples between collocation points
CONTACT_TOLERANCE = 1e-6  # m/s², idem


@pytest.mark.parametrize("name", ["energy", "torque_change", "height_100mm"])
def test_paper_step_converges_and_keeps_constraints_between_knots(paper_solutions, robot, name):
    solution = paper_solutions[name]
    assert solution.converged and not solution.violations and solution.status == "Solve_Succeeded"
    # the free minimum CE's J is its quadrature's, not its walk's (docs/model.md §5): no success
    assert solution.success == (name != "energy")
    if name == "energy":
        assert "the reported J is not the integral of the walk: J_CE by -0." in solution.failure
    samples = solution.sample(2001)
    assert samples["t"].size == 2001
    normal = samples["ydd"] + robot.gravity
    assert np.min(normal) >= -CONTACT_TOLERANCE
    assert np.min(samples["y"]) >= robot.height_min - 1e-6
    assert np.max(np.hypot(samples["x"], samples["y"])) <= robot.leg_length_max + 1e-5
    # The ZMP constraint as imposed, |x_zmp| (ÿ + g) <= zmp_limit (ÿ + g), everywhere ...
    moment = np.abs(samples["zmp"]) * normal
    assert np.max(moment - robot.zmp_limit * normal) <= 1e-6
    # ... and the ZMP itself wherever the ground pushes (it is undefined at zero normal force:
    # the free minimum-CE step flies ballistically for part of the step, docs/model.md §8).
    pushing = normal > 0.01 * robot.gravity
    assert np.max(np.abs(samples["zmp"][pushing])) <= robot.zmp_limit + ZMP_TOLERANCE
    if name != "energy":
        assert pushing.all()


def test_free_energy_minimum_exploits_the_step_change(paper_solutions, robot):
    # docs/model.md §8: without periodic ẏ the free minimum-CE step hops (ÿ ≈ −g for a while) and
    # leaves the step with a vertical-velocity jump the cost does not see.
    s = paper_solutions["energy"].sample(2001)
    assert np.mean(s["ydd"] + robot.gravity < 0.01 * robot.gravity) > 0.05
    assert abs(s["yd"][0] - s["yd"][-1]) > 0.1


def test_boundary_conditions(paper_solutions, step):
    for solution in paper_solutions.values():
        s = solution.sample(11)
        assert s["x"][0] == pytest.approx(-step.length / 2, abs=1e-7)
        assert s["x"][-1] == pytest.approx(step.length / 2, abs=1e-7)
        assert s["xd"][0] == pytest.approx(s["xd"][-1], abs=1e-7)
        assert s["y"][0] == pytest.approx(s["y"][-1], abs=1e-7)


def test_constant_height_is_exactly_constant(paper_solutions):
    y = paper_solutions["height_100mm"].sample(2001)["y"]
    assert np.allclose(y, 0.100, atol=1e-7)


def test_both_costs_are_reported_and_each_minimum_wins_its_own_cost(paper_solutions):
    energy, torque = paper_solutions["energy"], paper_solutions["torque_change"]
    assert energy.energy < torque.energy
    assert torque.torque_change < energy.torque_change
    assert all(np.isfinite([s.energy, s.torque_change]).all() for s in paper_solutions.values())


@pytest.mark.parametrize("name", ["torque_change", "height_100mm"])
def test_energy_agrees_with_independent_quadrature(paper_solutions, name):
    solution = paper_solutions[name]
    assert solution.energy == pytest.approx(ocp.accuracy.independent_quadrature(solution)[0], rel=5e-3)


def test_well_posed_energy_minimum_is_mesh_converged(step, robot):
    # Periodic ẏ and no friction close the two loopholes of docs/model.md §8: the minimum-CE step is
    # then a well-posed problem whose J_CE must converge with the mesh.
    clean = robot.replace(friction="none")
    coarse = ocp.solve(ocp.Problem(clean, step, periodic_vertical_velocity=True), ocp.DirectCollocation(intervals=40))
    fine = ocp.solve(ocp.Problem(clean, step, periodic_vertical_velocity=True), ocp.DirectCollocation(intervals=80))
    assert coarse.success and fine.success
    assert fine.energy == pytest.approx(coarse.energy, rel=1e-2)
    assert coarse.energy == pytest.approx(ocp.accuracy.independent_quadrature(coarse)[0], rel=5e-3)
    s = coarse.sample(2001)
    assert s["yd"][0] == pytest.approx(s["yd"][-1], abs=1e-8)


def test_constant_height_energy_is_mesh_converged(paper_solutions, step, robot):
    fine = ocp.solve(ocp.Problem(robot, step, "energy", 0.100), ocp.DirectCollocation(intervals=80))
    assert [stage.solver for stage in fine.stages] == ["ipopt"]     # auto: a fine mesh
    assert fine.energy == pytest.approx(paper_solutions["height_100mm"].energy, rel=1e-2)


def test_lipm_bounds_the_constant_height_minimum(paper_solutions, robot, step):
    # The linear inverted pendulum x = A sinh(ω (t − T/2)) meets every boundary condition at
    # constant height; its J_CE bounds the collocation minimum from above, and the optimum has
    # nearly the LIPM's zero ankle torque (ZMP near the ankle).
    h, T, L = 0.100, step.duration, step.length
    omega = np.sqrt(robot.gravity / h)
    t = np.linspace(0, T, 20001)
    amplitude = L / 2 / np.sinh(omega * T / 2)
    x = amplitude * np.sinh(omega * (t - T / 2))
    xd = amplitude * omega * np.cosh(omega * (t - T / 2))
    states = np.vstack([x, h + 0 * t, xd, 0 * t, omega**2 * x, 0 * t])
    rates = ocp.model.for_robot(robot).evaluate(states, None, robot)
    lipm_energy = np.trapezoid(rates["energy_rate"], t)
    assert np.allclose(rates["ankle_torque"], 0, atol=1e-12)
    optimum = paper_solutions["height_100mm"]
    assert optimum.energy <= lipm_energy * (1 + 1e-4)
    assert optimum.energy >= 0.95 * lipm_energy
    assert np.max(np.abs(optimum.sample(2001)["zmp"])) < 0.25 * robot.zmp_limit


def test_samples_come_from_the_collocation_polynomials(paper_solutions):
    s = paper_solutions["torque_change"].sample(4001)
    for position, velocity in (("x", "xd"), ("y", "yd"), ("xd", "xdd"), ("yd", "ydd")):
        numeric = np.gradient(s[position], s["t"])
        assert np.allclose(numeric[2:-2], s[velocity][2:-2], atol=1e-3 * np.ptp(s[velocity]) + 1e-9)
    assert set(s) == set(ocp.SAMPLE_FIELDS)


def test_warm_resolve_reuses_the_nlp(paper_solutions, step, robot):
    base = paper_solutions["height_100mm"]
    again = ocp.solve(ocp.Problem(robot, step.replace(length=0.075), "energy", 0.100), initial_guess=base)
    assert again.success
    assert again.transcription is base.transcription
    assert again.energy > base.energy  # a longer step at the same height costs more


def test_radau_agrees_with_legendre(paper_solutions, step, robot):
    radau = ocp.solve(ocp.Problem(robot, step, "energy", 0.100), ocp.DirectCollocation(scheme="radau", degree=3))
    assert radau.success
    assert radau.energy == pytest.approx(paper_solutions["height_100mm"].energy, rel=1e-2)


def test_guess_from_arrays_and_from_other_mesh(paper_solutions, step, robot):
    tc = paper_solutions["torque_change"]
    from_arrays = ocp.solve(ocp.Problem(robot, step, "torque_change"), ocp.DirectCollocation(intervals=30), initial_guess=tc.sample(201))
    assert from_arrays.success
    assert from_arrays.energy == pytest.approx(tc.energy, rel=1e-2)


def test_guess_from_states_at_is_read_at_the_nlps_own_times(paper_solutions, step, robot):
    tc = paper_solutions["torque_change"]
    guess = StatesAt(tc)
    assert isinstance(tc, ocp.Trajectory) and isinstance(guess, ocp.Trajectory)
    again = ocp.solve(ocp.Problem(robot, step, "torque_change"), ocp.DirectCollocation(intervals=30), initial_guess=guess)
    assert again.success
    times = again.transcription.node_times(step.duration)
    np.testing.assert_array_equal(guess.times[0], np.append(times.ravel(), step.duration))
    # a Solution of another NLP shape is read the same way (with the same continuation: from
    # a converged Solution ocp.solve would skip it by default, the fast warm re-solve)
    direct = ocp.solve(ocp.Problem(robot, step, "torque_change"), ocp.DirectCollocation(intervals=30, continuation=ocp.solver.default_continuation(robot)), initial_guess=tc)
    assert direct.energy == again.energy and direct.iterations == again.iterations


def test_guess_from_states_at_on_the_same_mesh_is_the_solution(paper_solutions, step, robot):
    from ocp.one_mesh import initial_from_states

    solution = paper_solutions["height_100mm"]
    other = ocp.collocation.transcription(solution.transcription.mesh, "legendre", 3, robot.friction,
                              constraint_points=5)   # another NLP, the same polynomials
    states, end, jerks = other.layout.unpack(initial_from_states(other, step, StatesAt(solution)))
    nodes, own_end, own_jerks = solution.transcription.layout.unpack(solution.w)
    np.testing.assert_allclose(states, nodes, rtol=0, atol=1e-14)
    # the collocation's own jerk, to the continuity Ipopt reached
    np.testing.assert_allclose(jerks, own_jerks, rtol=0, atol=1e-9 * np.abs(own_jerks).max())
    np.testing.assert_array_equal(end, solution.states_at([step.duration])[0][:, 0])
    np.testing.assert_allclose(end, own_end, atol=1e-8)      # X_end is continuous to Ipopt's tol


def test_guess_for_another_step_time_is_read_at_the_same_fractions(paper_solutions, step, robot):
    from ocp.one_mesh import initial_from_states

    solution = paper_solutions["height_100mm"]
    shorter = step.replace(duration=0.6)
    problem = ocp.collocation.transcription(np.linspace(0, 1, 21), "legendre", 3, robot.friction)
    guess = StatesAt(solution)
    w = initial_from_states(problem, shorter, guess)
    np.testing.assert_allclose(guess.times[0][:problem.intervals * 4],
                               problem.node_times(0.8).ravel(), rtol=0, atol=1e-15)
    states, end, jerks = problem.layout.unpack(w)
    reference, _ = solution.states_at(problem.node_times(0.8).ravel())
    np.testing.assert_allclose(states.reshape(6, -1), reference, rtol=0, atol=1e-15)
    # the mean jerk of two intervals of the guess, per second of the shorter step
    _, _, own_jerks = solution.transcription.layout.unpack(solution.w)
    np.testing.assert_allclose(jerks, own_jerks.reshape(2, -1, 2).mean(axis=2) * 0.8 / 0.6,
                               rtol=1e-9, atol=1e-9 * np.abs(own_jerks).max())


PAPER_STEP = ocp.Step.paper()


class BadGuess:
    def __init__(self, step=PAPER_STEP, rows=6):
        self.step, self.rows = step, rows

    def states_at(self, t):
        return np.zeros((self.rows, np.size(t))), np.zeros((2, np.size(t)))


@pytest.mark.parametrize("guess, message", [
    (BadGuess(rows=4), r"initial_guess.states_at\(t\) returned a state of shape \(4, "),
    (BadGuess(step=None), r"initial_guess.step.duration = None is out of range"),
])
def test_bad_states_at_guesses_fail_before_the_solve(step, robot, guess, message):
    with pytest.raises(ValueError, match=message):
        ocp.solve(ocp.Problem(robot, step), initial_guess=guess)


def test_periodic_vertical_velocity(step, robot):
    solution = ocp.solve(ocp.Problem(robot, step, periodic_vertical_velocity=True))
    s = solution.sample(3)
    assert solution.success and s["yd"][0] == pytest.approx(s["yd"][-1], abs=1e-8)


def test_failed_solve_is_reported_not_optimal(step, robot):
    failed = ocp.solve(ocp.Problem(robot, step, "energy"), ocp.DirectCollocation(ipopt_options={"max_iter": 2}))
    assert not failed.success
    assert failed.status == "Maximum_Iterations_Exceeded"
    with pytest.raises(ocp.SolveError, match="Maximum_Iterations_Exceeded") as error:
        ocp.solve(ocp.Problem(robot, step, "energy"), ocp.DirectCollocation(ipopt_options={"max_iter": 2}), raise_on_failure=True)
    assert error.value.solution.success is False


def test_continuation_stages_end_at_the_robot_smoothing(paper_solutions, robot):
    solution = paper_solutions["energy"]
    stages, continuation = solution.stages, ocp.solver.default_continuation(robot)
    assert [s.friction_smoothing for s in stages[:len(continuation)]] == continuation
    # a dense repair adds one stage per re-solve, at the final smoothing, on a finer mesh
    repairs = stages[len(continuation):]
    assert all(s.friction_smoothing == robot.friction_smoothing for s in repairs)
    assert (solution.intervals > 40) == bool(repairs)
    assert stages[-1].friction_smoothing == robot.friction_smoothing
    assert paper_solutions["energy"].iterations == sum(s.iterations for s in stages)
    assert ocp.solver.default_continuation(robot.replace(friction="none")) == [robot.friction_smoothing]


@pytest.mark.parametrize("kwargs, message", [
    ({"cost": "time"}, "cost = 'time' is not allowed"),
    ({"height": 0.05}, r"height = 0.05 is out of range: allowed \[0.1, 0.3985\]"),
    ({"height": 0.5}, "height = 0.5 is out of range"),
    ({"intervals": 0}, "intervals = 0 is out of range: allowed integers 1 to 2000"),
    ({"mesh": [0.0, 0.6, 0.5, 1.0]}, "nodes must rise strictly from 0 to 1"),
    ({"mesh": [0.1, 1.0]}, "nodes must rise strictly from 0 to 1"),
    ({"degree": 0}, "degree = 0 is out of range: allowed integers 1 to 9"),
    ({"scheme": "chebyshev"}, "scheme = 'chebyshev' is not allowed"),
    ({"continuation": [0.1, -1.0]}, "continuation = .*positive friction smoothings"),
    ({"initial_guess": 3.0}, "initial_guess = float"),
    ({"initial_guess": {"t": [0, 1]}}, "initial guess is missing"),
    ({"ipopt_options": ["tol"]}, "ipopt_options = .*mapping"),
    ({"periodic_vertical_velocity": "yes"}, "periodic_vertical_velocity = 'yes'"),
    ({"executor": 2}, "executor = 2 is not allowed: pass a concurrent.futures.Executor"),
])
def test_solve_rejects_bad_input_before_solving(step, robot, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ocp.solver.solve_with(step, robot, **kwargs)


def test_solve_rejects_wrong_types_and_unreachable_steps(step, robot):
    with pytest.raises(ValueError, match="step = .*ocp.Step"):
        ocp.solve(ocp.Problem(robot, 0.07))
    with pytest.raises(ValueError, match="robot = .*ocp.Robot"):
        ocp.solve(ocp.Problem(None, step))
    with pytest.raises(ValueError, match="Step.length = 0.9"):
        ocp.solve(ocp.Problem(robot, ocp.Step(0.9, 0.8)))


def test_sample_errors(paper_solutions):
    solution = paper_solutions["height_100mm"]
    with pytest.raises(ValueError, match="n = 1 is out of range"):
        solution.sample(1)
    with pytest.raises(ValueError, match=r"t must lie in \[0, 0.8\]"):
        solution.states_at([0.9])


@pytest.mark.parametrize("scheme", ocp.collocation.SCHEMES)
@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_collocation_quadrature_is_exact_to_its_order(scheme, degree):
    coefficients = ocp.collocation.collocation_coefficients(scheme, degree)
    assert coefficients.weights.sum() == pytest.approx(1.0, abs=1e-12)
    exact_degree = 2 * degree - 1 if scheme == "legendre" else 2 * degree - 2
    roots = coefficients.tau[1:]
    for k in range(exact_degree + 1):
        assert coefficients.weights @ roots**k == pytest.approx(1.0 / (k + 1), abs=1e-12)
    # the derivative matrix differentiates the interpolating polynomial exactly
    for k in range(degree + 1):
        values = coefficients.tau**k
        expected = k * roots ** max(k - 1, 0) if k else np.zeros(degree)
        assert np.allclose(values @ coefficients.derivative, expected, atol=1e-10)


@pytest.mark.parametrize("scheme", ocp.collocation.SCHEMES)
@pytest.mark.parametrize("degree", [1, 2, 3, 6])
def test_collocation_matrices_are_casadis_to_round_off(scheme, degree):
    coefficients = ocp.collocation.collocation_coefficients(scheme, degree)
    C, D, B = (np.asarray(m) for m in ca.collocation_coeff(list(coefficients.tau[1:])))
    scale = np.abs(C).max()
    np.testing.assert_allclose(coefficients.derivative, C, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(coefficients.end, D.ravel(), rtol=0, atol=1e-12 * scale)
    if (scheme, degree) == ("radau", 1):   # CasADi's B puts half the weight on τ_0 = 0
        assert coefficients.weights.tolist() == [1.0] and B.ravel().tolist() == [0.5]
    else:
        np.testing.assert_allclose(coefficients.weights, B.ravel(), rtol=0, atol=1e-12)
    # the basis in CasADi is the same arithmetic as in NumPy
    s = ca.SX.sym("s")
    symbolic = ca.Function("basis", [s], [ca.vertcat(*coefficients.lagrange(s))])
    points = np.linspace(0.0, 1.0, 7)
    values = np.hstack([np.asarray(symbolic(point)) for point in points]).T
    np.testing.assert_allclose(values, coefficients.basis(points), rtol=0, atol=1e-15)


@pytest.mark.slow
def test_radau_degree_one_energy_matches_the_samples(step, robot):
    solution = ocp.solve(ocp.Problem(robot, step, "energy", 0.100), ocp.DirectCollocation(scheme="radau", degree=1, intervals=80))
    assert solution.converged and not solution.violations
    assert solution.energy == pytest.approx(ocp.accuracy.independent_quadrature(solution)[0], rel=2e-2)
    # a one-point quadrature is not its walk's integral to 1e-4: success says so
    gap = ocp.integrals.integral_gap(solution)
    assert solution.success == (max(abs(g) for g in gap.values()) <= 1e-4)
    assert solution.success or "not the integral of the walk" in solution.failure


def test_continuation_must_end_at_the_robot_smoothing(step, robot):
    with pytest.raises(ValueError, match=r"continuation\[-1\] = 0.1 must equal "
                                         r"robot.friction_smoothing = 0.001"):
        ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(continuation=[0.1]))


@pytest.mark.parametrize("kwargs, message", [
    ({"ipopt_options": {"no_such_option": 1}}, "ipopt_options = .*rejected .*no_such_option"),
    ({"initial_guess": {"t": [0.0, 0.8], "x": [0, 1, 2], "y": [0, 1], "xd": [0, 0], "yd": [0, 0],
                        "xdd": [0, 0], "ydd": [0, 0]}}, "initial guess arrays have lengths"),
    ({"initial_guess": {"t": [0.0, 0.0], "x": [0, 1], "y": [0, 1], "xd": [0, 0], "yd": [0, 0],
                        "xdd": [0, 0], "ydd": [0, 0]}}, "expected times rising strictly from 0"),
    ({"continuation": "fast"}, "continuation = 'fast'"),
    ({"ipopt_options": {"linear_solver": "no_such_solver"}}, "Invalid_Option|rejected"),
    ({"height": True}, "height = True is out of range"),
])
def test_more_bad_input(step, robot, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ocp.solver.solve_with(step, robot, **kwargs)


def test_numpy_heights_are_accepted(step, robot):
    assert ocp.solve(ocp.Problem(robot, step, "energy", np.float32(0.12))).success


def test_dense_check_after_every_solve(paper_solutions):
    for name, solution in paper_solutions.items():
        dense = solution.constraint_max
        assert dense.shape == (len(ocp.CONSTRAINTS),)
        if name != "energy":
            assert np.all(dense <= 1e-7), (name, dense)
    # the free minimum-CE step rides its constraints: the check sees values at zero, not below
    assert np.max(paper_solutions["energy"].constraint_max) > -1e-5


@pytest.mark.parametrize("call, message", [
    (lambda: ocp.DirectCollocation(continuation_paths=((0.01, -1.0),)),
     r"continuation_paths\[0\] = \(0.01, -1.0\): expected positive friction smoothings"),
    (lambda: ocp.DirectCollocation(continuation_paths=3), "continuation_paths = 3: expected a"),
    (lambda: ocp.solve(ocp.Problem.paper(), ocp.DirectCollocation(continuation_paths=((0.01,),))),
     r"continuation_paths\[0\]\[-1\] = 0.01 must equal robot.friction_smoothing = 0.001"),
])
def test_bad_continuation_paths_are_refused_before_any_solve(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_a_feasible_end_ranks_before_an_infeasible_one(paper_solutions):
    import dataclasses

    free = paper_solutions["energy"]               # feasible, its J not its walk's integral
    success = paper_solutions["height_100mm"]
    infeasible = dataclasses.replace(free, constraint_max=free.constraint_max + 1.0)
    stopped = dataclasses.replace(free, converged=False)
    assert [s.rank[0] for s in (success, free, infeasible, stopped)] == [0, 0, 1, 2]
    assert success.success and not free.success           # both walks the robot can make:
    assert free.rank < success.rank                       # the cheaper first, its J aside


@pytest.mark.slow
def test_a_continuation_path_is_one_more_start_of_the_multi_start():
    problem = ocp.Problem.paper(cost="energy")
    solution = ocp.solve(problem, ocp.DirectCollocation(continuation_paths=((0.01, 0.001),)))
    labels = [optimum.start for optimum in solution.local_optima]
    assert sorted(labels) == ["default", "ε 0.01→0.001"]
    # the best feasible end is returned, every end kept: on the paper's free problem the path
    # ends at a lower minimum CE than the default continuation (docs/results.md)
    assert solution.energy == min(optimum.energy for optimum in solution.local_optima)
    assert solution.converged and not solution.violations
