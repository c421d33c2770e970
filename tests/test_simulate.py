"""``ocp.simulate``: the paper's ZMP controller in closed loop, on cases with a known answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ocp
from conftest import StatesAt
from ocp.simulation import Gains, Simulation, simulate

OFFSET = (0.005, 0.005, 0.05, 0.05)   # dx, dy [m], dxd, dyd [m/s]
TIGHT = 1e-8                          # m, tracking error the integrator tolerances allow


class Exact:
    """A trajectory by ``states_at(t)`` (the interface it shares with ga.Result): x(t), y(t) and
    their first two derivatives as functions; the jerk, which the simulator does not read, is 0."""

    def __init__(self, duration, x, xd, xdd, y, yd, ydd):
        self.step = ocp.Step(length=0.07, duration=duration)
        self.functions = {"x": x, "xd": xd, "xdd": xdd, "y": y, "yd": yd, "ydd": ydd}
        self.calls = 0

    def states_at(self, t):
        self.calls += 1
        t = np.atleast_1d(np.asarray(t, dtype=float))
        state = np.stack([self.functions[name](t) + 0.0 * t for name in ocp.STATE])
        return state, np.zeros((2, t.size))

    def sample(self, n):   # for the tests' own comparisons
        t = np.linspace(0.0, self.step.duration, n)
        return dict(zip(("t",) + ocp.STATE, (t, *self.states_at(t)[0])))


class SampledOnly:
    """A trajectory with ``sample(n)`` only, as results were before ``states_at``."""

    def __init__(self, trajectory):
        self.trajectory = trajectory

    def sample(self, n):
        return self.trajectory.sample(n)


def constant(value):
    return lambda t: np.full_like(t, value)


def still(height):
    zero = constant(0.0)
    return Exact(0.8, zero, zero, zero, constant(height), zero, zero)


def lipm(robot, step, height):
    """Constant height, ``x = A sinh(ω (t − T/2))`` with ``ω² = g / h``: zero ZMP all along."""
    omega = math.sqrt(robot.gravity / height)
    half = step.duration / 2
    amplitude = (step.length / 2) / math.sinh(omega * half)
    zero = constant(0.0)
    return Exact(
        step.duration,
        lambda t: amplitude * np.sinh(omega * (t - half)),
        lambda t: amplitude * omega * np.cosh(omega * (t - half)),
        lambda t: amplitude * omega**2 * np.sinh(omega * (t - half)),
        constant(height), zero, zero)


def damped(t, e0, v0, omega, zeta):
    """Solution of ``ë + 2 ζ ω ė + ω² e = 0``, ``e(0) = e0``, ``ė(0) = v0`` (ζ < 1 or = 1)."""
    if zeta == 1.0:
        return (e0 + (v0 + omega * e0) * t) * np.exp(-omega * t)
    omega_d = omega * math.sqrt(1 - zeta**2)
    return np.exp(-zeta * omega * t) * (e0 * np.cos(omega_d * t)
                                        + (v0 + zeta * omega * e0) / omega_d * np.sin(omega_d * t))


# -- gains ----------------------------------------------------------------------------------


def test_default_gains_are_critically_damped_at_25_rad_s(robot):
    gains = Gains.tuned(robot)
    assert gains.k_px == pytest.approx(robot.mass * 25.0**2)
    assert gains.k_vx == pytest.approx(2 * robot.mass * 25.0)
    assert gains.vector() == pytest.approx([gains.k_px, gains.k_vx, gains.k_py, gains.k_vy])
    assert simulate(still(0.1), robot, samples=3).gains == gains


# -- holding still over the ankle -----------------------------------------------------------


@pytest.mark.parametrize("feed_forward", [False, True])
def test_holding_still_over_the_ankle(robot, feed_forward):
    height = 0.12
    sim = simulate(still(height), robot, feed_forward=feed_forward, samples=101)
    assert isinstance(sim, Simulation) and sim.success and sim.status == "success"
    np.testing.assert_allclose(sim.x, 0.0, atol=1e-14)
    np.testing.assert_allclose(sim.y, height, atol=1e-14)
    np.testing.assert_allclose(sim.zmp, 0.0, atol=1e-14)
    np.testing.assert_allclose(sim.u, robot.mass * robot.gravity / height, rtol=1e-12)
    np.testing.assert_allclose(sim.normal_force, robot.mass * robot.gravity, rtol=1e-12)
    assert sim.max_tracking_error < 1e-14
    assert sim.zmp_margin == pytest.approx(robot.zmp_limit)
    assert sim.left_sole_at is None and sim.lost_contact_at is None
    assert sim.t[0] == 0.0 and sim.t[-1] == pytest.approx(0.8) and sim.t.size == 101


# -- constant-height LIPM-like motion -------------------------------------------------------


def test_lipm_with_feed_forward_tracks_exactly_with_zero_zmp(robot, step):
    height = 0.1
    reference = lipm(robot, step, height)
    sim = simulate(reference, robot, feed_forward=True)
    assert sim.success
    assert sim.max_tracking_error < TIGHT
    # ξ = x − h ẍ / g on the reference, which is zero for the LIPM
    assert np.max(np.abs(sim.zmp)) < 1e-6
    assert sim.zmp_margin == pytest.approx(robot.zmp_limit, abs=1e-6)
    np.testing.assert_allclose(sim.x_ref, reference.sample(2001)["x"], atol=1e-12)


def test_simulated_zmp_is_the_models_zmp_of_the_simulated_motion(robot, step):
    sim = simulate(lipm(robot, step, 0.1), robot, initial_offset=OFFSET, samples=401)
    state = np.stack([sim.x, sim.y, sim.xd, sim.yd, sim.xdd, sim.ydd])
    model_zmp = ocp.model.for_robot(robot).evaluate(state, None, robot)["zmp"]
    np.testing.assert_allclose(sim.zmp, model_zmp, rtol=1e-9, atol=1e-12)


def test_perturbed_start_converges(robot, step):
    sim = simulate(lipm(robot, step, 0.1), robot, feed_forward=True, initial_offset=OFFSET)
    assert sim.success
    np.testing.assert_allclose(sim.initial_offset, OFFSET)
    start = math.hypot(OFFSET[0], OFFSET[1])
    assert sim.tracking_error[0] == pytest.approx(start)
    later = sim.t > 0.05                   # after the critically damped overshoot (11 ms)
    assert np.all(np.diff(sim.tracking_error[later]) <= 1e-12)
    assert np.max(sim.tracking_error[sim.t > 0.4]) < 1e-3 * start
    assert sim.tracking_error[-1] < 1e-6 * start


# -- closed-form checks of the linear closed loop -------------------------------------------


def test_feed_forward_error_is_the_damped_oscillator(paper_solutions, robot):
    omega, zeta = 20.0, 0.3
    gains = Gains.tuned(robot, frequency=omega, damping=zeta)
    solution = paper_solutions["torque_change"]
    sim = simulate(solution, robot, gains=gains, feed_forward=True, initial_offset=OFFSET)
    reference, _ = solution.states_at(sim.t)
    for position, velocity, index in ((sim.x, sim.xd, 0), (sim.y, sim.yd, 1)):
        expected = damped(sim.t, OFFSET[index], OFFSET[index + 2], omega, zeta)
        np.testing.assert_allclose(position - reference[index], expected, atol=TIGHT)
        assert np.max(np.abs(velocity - reference[index + 2]
                             - np.gradient(expected, sim.t))) < 1e-3


def test_paper_law_perturbation_is_the_damped_oscillator(paper_solutions, robot):
    # Without feed-forward the loop is still linear: the perturbed minus the nominal motion
    # obeys m δ̈ = −k_p δ − k_v δ̇.
    solution = paper_solutions["height_100mm"]
    nominal = simulate(solution, robot)
    perturbed = simulate(solution, robot, initial_offset=OFFSET)
    for delta, index in ((perturbed.x - nominal.x, 0), (perturbed.y - nominal.y, 1)):
        expected = damped(nominal.t, OFFSET[index], OFFSET[index + 2], 25.0, 1.0)
        np.testing.assert_allclose(delta, expected, atol=TIGHT)


def test_paper_law_lags_a_ramp_by_kv_v_over_kp(robot):
    # x_ref = v t, y_ref = h, start on the reference: e = e_ss (1 − (1 + ω t) e^{−ω t}),
    # e_ss = −k_v v / k_p = −2 v / ω (critical damping). ξ leaves the sole at once: the paper's
    # law damps the velocity itself, so it pushes back against the reference's own speed.
    speed, height, omega = 0.1, 0.1, 25.0
    zero = constant(0.0)
    ramp = Exact(0.8, lambda t: speed * t, constant(speed), zero, constant(height), zero, zero)
    sim = simulate(ramp, robot)
    steady = -2 * speed / omega
    np.testing.assert_allclose(sim.x - sim.x_ref,
                               steady * (1 - (1 + omega * sim.t) * np.exp(-omega * sim.t)),
                               atol=TIGHT)
    np.testing.assert_allclose(sim.y, height, atol=1e-12)
    gains = sim.gains
    expected_zmp0 = gains.k_vx * speed * height / (robot.mass * robot.gravity)
    assert sim.zmp[0] == pytest.approx(expected_zmp0)
    assert sim.left_sole_at == 0.0


# -- the sole and contact checks, with known crossing times ---------------------------------


def test_zmp_leaves_the_sole_at_the_known_time(robot):
    # Constant speed at constant height, tracked exactly: ξ = x = v t leaves at zmp_limit / v.
    speed, height = 0.1, 0.1
    zero = constant(0.0)
    ramp = Exact(0.8, lambda t: speed * t, constant(speed), zero, constant(height), zero, zero)
    sim = simulate(ramp, robot, feed_forward=True, zmp_tolerance=0.0)
    assert sim.left_sole_at == pytest.approx(robot.zmp_limit / speed, abs=1e-9)
    assert sim.zmp_margin == pytest.approx(robot.zmp_limit - 0.8 * speed)
    assert sim.lost_contact_at is None


def test_contact_is_lost_at_the_known_time(robot):
    # y = h + a sin(Ω t) tracked exactly: N = m (g − a Ω² sin Ω t) turns negative at
    # sin(Ω t) = g / (a Ω²). The ZMP is undefined (nan) where N <= 0.
    height, amplitude, rate = 0.15, 0.01, 40.0
    zero = constant(0.0)
    bounce = Exact(0.1, zero, zero, zero,
                     lambda t: height + amplitude * np.sin(rate * t),
                     lambda t: amplitude * rate * np.cos(rate * t),
                     lambda t: -amplitude * rate**2 * np.sin(rate * t))
    sim = simulate(bounce, robot, feed_forward=True, force_tolerance=0.0)
    crossing = math.asin(robot.gravity / (amplitude * rate**2)) / rate
    assert sim.lost_contact_at == pytest.approx(crossing, abs=1e-6)
    assert np.all(np.isnan(sim.zmp[sim.normal_force <= 0]))
    assert sim.left_sole_at is None   # ξ = x = 0 wherever it is defined


# -- collocation solutions ------------------------------------------------------------------


def test_the_integrators_reference_is_the_solution_polynomial(paper_solutions):
    # the ODE's reference is the collocation polynomial itself, to round-off, on the mesh nodes
    # (where the interval changes) and between them; beyond them it is not clipped
    from ocp.reference import collocation_polynomials, solution_reference

    solution = paper_solutions["energy"]
    n, d = solution.intervals, solution.degree
    data = solution_reference(solution).data
    mesh, nodes = data[:n + 1], data[n + 1:].reshape(len(ocp.STATE) * (d + 1), n, order="F")
    function = collocation_polynomials(n, solution.scheme, d).map(1000)
    t = np.concatenate([solution.mesh_times, solution.interval_times(9)[:, 1:-1].ravel(),
                        np.random.default_rng(0).uniform(0.0, solution.step.duration, 1000)])
    t = np.resize(t, 1000 * (t.size // 1000 + 1))
    values = np.hstack([np.asarray(function(chunk[None, :], mesh, nodes))
                        for chunk in t.reshape(-1, 1000)])
    expected, _ = solution.states_at(t)
    scale = np.abs(expected).max(axis=1, keepdims=True)
    np.testing.assert_allclose(values, expected, rtol=0, atol=1e-15 * scale.max())
    sim = simulate(solution, samples=1201)
    np.testing.assert_array_equal(sim.x_ref, solution.states_at(sim.t)[0][0])


def test_any_states_at_object_is_tracked_exactly(paper_solutions, robot):
    solution = paper_solutions["torque_change"]
    for feed_forward in (False, True):
        own = simulate(solution, feed_forward=feed_forward, initial_offset=OFFSET)
        other = simulate(StatesAt(solution), feed_forward=feed_forward, initial_offset=OFFSET)
        np.testing.assert_array_equal(other.x_ref, own.x_ref)
        for name in ("x", "y", "xd", "yd"):
            np.testing.assert_allclose(getattr(other, name), getattr(own, name), atol=1e-9)
    tracked = simulate(StatesAt(solution), feed_forward=True)
    assert tracked.max_tracking_error < TIGHT


def test_the_integrator_is_built_once_per_shape(paper_solutions, robot, step):
    from ocp.simulation import _integrator

    simulate(paper_solutions["height_100mm"], samples=301)
    before = _integrator.cache_info()
    # another solution on the same mesh, other gains, another offset: the same integrator
    simulate(paper_solutions["torque_change"], samples=301, initial_offset=OFFSET,
             gains=Gains.tuned(robot, frequency=10.0))
    simulate(lipm(robot, step, 0.1), robot, samples=301)
    simulate(lipm(robot, step.replace(duration=0.6), 0.12), robot, samples=301,
             gains=Gains.tuned(robot, 9.0))
    after = _integrator.cache_info()
    # one new shape (the first call of a states_at trajectory), every other call a hit
    assert after.misses - before.misses <= 1 and after.hits - before.hits >= 2


def test_an_error_in_states_at_reaches_the_caller(robot):
    def failing(t):
        if np.any(t > 0.4):
            raise ArithmeticError("no reference after 0.4 s")
        return 0.1 + 0.0 * t

    zero = constant(0.0)
    with pytest.raises(ArithmeticError, match="after 0.4 s"):
        simulate(Exact(0.8, zero, zero, zero, failing, zero, zero), robot)


def test_the_sampled_reference_is_close_to_the_exact_one(robot, step):
    exact = simulate(lipm(robot, step, 0.1), robot, initial_offset=OFFSET)
    sampled = simulate(SampledOnly(lipm(robot, step, 0.1)), robot, initial_offset=OFFSET)
    np.testing.assert_allclose(sampled.x, exact.x, atol=1e-9)
    np.testing.assert_allclose(sampled.x_ref, exact.x_ref, atol=1e-9)


@pytest.mark.parametrize("name", ["height_100mm", "torque_change"])
def test_feed_forward_reproduces_the_plan_and_its_zmp(paper_solutions, robot, name):
    solution = paper_solutions[name]
    sim = simulate(solution, robot, feed_forward=True)
    plan = solution.sample(sim.t.size)
    assert sim.success and sim.max_tracking_error < TIGHT
    np.testing.assert_allclose(sim.zmp, plan["zmp"], atol=1e-7)
    assert sim.zmp_margin >= -1e-6 and sim.left_sole_at is None and sim.lost_contact_at is None


def test_free_energy_plan_is_tracked_but_its_zmp_is_ill_defined_in_flight(paper_solutions, robot):
    # docs/model.md §8: the free minimum-CE step flies ballistically (normal force ≈ 0) for part of the
    # step; tracking is exact, but ξ = x − y F / N is 0/0 there. Where the ground pushes, the ZMP
    # is the plan's and inside the sole.
    solution = paper_solutions["energy"]
    sim = simulate(solution, robot, feed_forward=True)
    assert sim.max_tracking_error < TIGHT and sim.lost_contact_at is None
    assert np.mean(~sim.contact) > 0.05 and np.all(np.isnan(sim.zmp[~sim.contact]))
    # the plan leaves the sole only where the ground barely pushes (ξ = x − y F / N, N → 0)
    outside = sim.contact & (np.abs(sim.zmp) > robot.zmp_limit + 1e-6)
    assert np.all(sim.normal_force[outside] < 1e-4 * robot.mass * robot.gravity)
    pushing = sim.normal_force > 0.01 * robot.mass * robot.gravity
    plan = solution.sample(sim.t.size)
    np.testing.assert_allclose(sim.zmp[pushing], plan["zmp"][pushing], atol=1e-7)
    # with a zero tolerance the flight's 0/0 round-off counts as contact, and ξ is garbage there
    strict = simulate(solution, robot, feed_forward=True, force_tolerance=0.0)
    assert strict.contact.all() and strict.left_sole_at is not None


def test_idas_agrees_with_cvodes(robot, step):
    reference = lipm(robot, step, 0.1)
    cvodes = simulate(reference, robot, initial_offset=OFFSET, samples=201)
    idas = simulate(reference, robot, initial_offset=OFFSET, samples=201, integrator="idas")
    np.testing.assert_allclose(idas.x, cvodes.x, atol=1e-8)
    np.testing.assert_allclose(idas.y, cvodes.y, atol=1e-8)


def test_integrator_failure_is_reported_not_raised(robot):
    sim = simulate(still(0.1), robot, initial_offset=OFFSET, samples=11,
                   integrator_options={"max_num_steps": 1})
    assert not sim.success and "CV_TOO_MUCH_WORK" in sim.status
    assert np.all(np.isnan(sim.x[1:])) and math.isnan(sim.max_tracking_error)


# -- input validation -----------------------------------------------------------------------


class NoSample:
    pass


class BadSample:
    def __init__(self, **overrides):
        self.overrides = overrides

    def sample(self, n):
        t = np.linspace(0, 1, n)
        return {"t": t, **{k: 0 * t + 0.1 for k in ("x", "y", "xd", "yd", "xdd", "ydd")},
                **self.overrides}


@pytest.mark.parametrize("arguments, message", [
    ({"trajectory": NoSample()}, "trajectory"),
    ({"trajectory": BadSample(t=np.zeros(4001))}, "increasing"),
    ({"trajectory": BadSample(y=np.full(4001, np.nan))}, "non-finite"),
    ({"trajectory": BadSample(y=np.zeros(3))}, "sizes"),
    ({"robot": "paper"}, "robot"),
    ({"gains": (1, 2, 3, 4)}, "gains"),
    ({"feed_forward": 1}, "feed_forward"),
    ({"initial_offset": (0.0, 0.0, 0.0)}, "initial_offset"),
    ({"initial_offset": (0.0, math.inf, 0.0, 0.0)}, "initial_offset"),
    ({"initial_offset": "abcd"}, "initial_offset"),
    ({"initial_offset": (0.0, -0.2, 0.0, 0.0)}, "y = "),
    ({"samples": 1}, "samples"),
    ({"samples": 20.0}, "samples"),
    ({"reference_samples": 3}, "reference_samples"),
    ({"integrator": "rk4"}, "integrator"),
    ({"rtol": 0.0}, "rtol"),
    ({"atol": 2.0}, "atol"),
    ({"zmp_tolerance": -1e-3}, "zmp_tolerance"),
    ({"force_tolerance": math.nan}, "force_tolerance"),
    ({"integrator_options": [("max_num_steps", 10)]}, "integrator_options"),
])
def test_bad_inputs_raise_value_error_naming_the_parameter(robot, arguments, message):
    arguments = {"trajectory": still(0.1), "robot": robot, **arguments}
    with pytest.raises(ValueError, match=message):
        simulate(arguments.pop("trajectory"), arguments.pop("robot"), **arguments)


PAPER_STEP = ocp.Step(0.07, 0.8)


class BadStatesAt:
    def __init__(self, shape=(6, 2), value=0.1, step=PAPER_STEP):
        self.shape, self.value, self.step = shape, value, step

    def states_at(self, t):
        return np.full(self.shape, self.value), np.zeros((2, np.size(t)))


@pytest.mark.parametrize("trajectory, message", [
    (BadStatesAt(shape=(4, 2)), r"states_at\(t\) returned a state of shape \(4, 2\)"),
    (BadStatesAt(value=np.nan), r"shape \(6, 2\): expected finite values"),
    (BadStatesAt(step=None), "trajectory.step.duration = None"),
])
def test_bad_states_at_objects_raise_before_integrating(robot, trajectory, message):
    with pytest.raises(ValueError, match=message):
        simulate(trajectory, robot)


def test_missing_sample_fields_and_robot_raise(robot):
    class Partial:
        def sample(self, n):
            return {"t": np.linspace(0, 1, n), "x": np.zeros(n)}

    with pytest.raises(ValueError, match="missing"):
        simulate(Partial(), robot)
    with pytest.raises(ValueError, match="robot"):
        simulate(still(0.1))           # no robot given and none on the trajectory


@pytest.mark.parametrize("arguments, message", [
    ({"k_px": 0.0}, "k_px"), ({"k_vx": -1.0}, "k_vx"), ({"k_py": math.inf}, "k_py"),
    ({"k_vy": True}, "k_vy"),
])
def test_bad_gains_raise(arguments, message):
    values = {"k_px": 1.0, "k_vx": 1.0, "k_py": 1.0, "k_vy": 1.0, **arguments}
    with pytest.raises(ValueError, match=message):
        Gains(**values)


def test_bad_tuning_raises(robot):
    with pytest.raises(ValueError, match="frequency"):
        Gains.tuned(robot, frequency=0.0)
    with pytest.raises(ValueError, match="damping"):
        Gains.tuned(robot, damping=-1.0)
    with pytest.raises(ValueError, match="robot"):
        Gains.tuned(None)
