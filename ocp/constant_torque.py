"""The minimum-torque-change reference: the cheapest walk with constant torques (docs/model.md §11).

``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt`` is never negative, and for this robot it is zero on a whole family
of walks: hold the ankle torque ``τ`` and the leg's net force ``F`` (the prismatic force without
the friction, ``τ_f / r − f_f``) constant, and a step from ``x = −L/2`` to ``L/2`` leaves five
unknowns (``τ``, ``F``, ``y(0)``, ``ẋ(0)``, ``ẏ(0)``) for four end conditions (``x(T) = L/2``,
``ẋ(T) = ẋ(0)``, ``y(T) = y(0)``, ``ẏ(T) = ẏ(0)``). The free minimum-TC problem therefore has no
unique optimum: its collocation solutions drift along the family as the mesh changes (their
``J_TC → 0``, their ``J_CE`` moves). The motor torque ``τ_f = r (F + f_f)`` jumps where the
friction changes sign; that jump is not a rate of the motor command (docs/model.md §10).

The well-posed reference chosen here is the lexicographic one: among the walks of zero torque
change (global minima of ``J_TC``), the one of least ``J_CE``. It is the *most favourable*
TC-optimal walk for the comparison, so a reduction of CE against it is a lower bound of the
saving against any TC-optimal walk.

Numerics: single shooting with ``steps`` classical Runge-Kutta steps of the smooth ODE
``(ẍ, ÿ) = A(x, y)⁻¹ ((τ, F) − b(x, y, ẋ, ẏ))`` (the model's ankle torque and net leg force are
affine in the accelerations; ``A`` and ``b`` are read off :func:`ocp.model.model`, so no equation
is written again). The objective's ``sgn`` is smoothed by ``tanh(v / ε)`` for Ipopt only; the
reported ``J_CE`` uses the exact sign, with the switch times located on a re-integration with
``refine × steps`` steps. The motor-torque limits are imposed for both friction directions (a
step with ``l(0) = l(T)`` has both). ``success`` needs Ipopt's convergence, the end conditions
within ``1e-6`` and every path constraint within ``1e-6`` on the re-integration.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cache, lru_cache
from typing import Any, Mapping

import casadi as ca
import numpy as np

from . import ipopt
from .accuracy import IPOPT_TOLERANCE
from .checks import check_flag, check_int, check_real
from .interrupts import stop_on_interrupt
from .model import CONSTRAINTS, for_robot, model
from .parameters import ROBOT_PARAMETERS, Robot, Step, check_reachable
from .solution import DENSE_TOLERANCE, sample_trajectory
from .exact import RESTING_VELOCITY

UNKNOWNS = ("ankle_torque", "leg_force", "y0", "xd0", "yd0")
"""The decision variables, in order: ``τ`` [N m], ``F`` [N], ``y(0)`` [m], ``ẋ(0)``, ``ẏ(0)`` [m/s]."""

FEASIBILITY_TOLERANCE = DENSE_TOLERANCE
"""Largest end-condition residual [m, m/s] and path-constraint value allowed for ``success``:
the collocation's dense-check tolerance (:data:`ocp.solution.DENSE_TOLERANCE`, 1e-6)."""

REFINE = 8
"""Re-integration steps per shooting step for the exact ``J_CE`` and the check."""

COARSE_FACTOR = 8
"""The starts are solved on ``steps / COARSE_FACTOR`` shooting steps (at least
:data:`COARSE_STEPS_MIN`); the best is then solved again on ``steps``."""

COARSE_STEPS_MIN = 24

_DEFAULT_IPOPT = {"ipopt.tol": IPOPT_TOLERANCE, "ipopt.print_level": 0, "print_time": False,
                  "ipopt.max_iter": 500, "expand": True,
                  "ipopt.hessian_approximation": "limited-memory"}


@cache
def forward_dynamics(friction: str) -> ca.Function:
    """``(position_velocity[4], torques[2], robot[11]) -> accelerations[2]`` for constant torques.

    ``torques`` are the ankle torque ``τ`` [N m] and the leg's net force ``F`` [N] (the model's
    ``prismatic_force`` with the friction sign 0); the model's expressions of both are affine in
    ``(ẍ, ÿ)``, so the accelerations solve a 2 × 2 system (its determinant is the leg length).
    """
    point = model(friction).signed_point
    position_velocity = ca.SX.sym("position_velocity", 4)
    acceleration = ca.SX.sym("acceleration", 2)
    torques = ca.SX.sym("torques", 2)
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    out = point(state=ca.vertcat(position_velocity, acceleration), jerk=ca.SX.zeros(2),
                robot=robot, friction_sign=0)
    produced = ca.vertcat(out["ankle_torque"], out["prismatic_force"])
    matrix = ca.jacobian(produced, acceleration)
    offset = ca.substitute(produced, acceleration, ca.SX.zeros(2))
    solved = ca.solve(matrix, torques - offset)
    return ca.Function(f"constant_torque_dynamics_{friction}",
                       [position_velocity, torques, robot], [solved],
                       ["position_velocity", "torques", "robot"], ["accelerations"])


@lru_cache(maxsize=32)
def _mapped_dynamics(friction: str, count: int) -> ca.Function:
    """:func:`forward_dynamics` mapped over ``count`` states (torques and robot shared)."""
    return forward_dynamics(friction).map(f"constant_torque_dynamics_map{count}", "serial",
                                          count, [1, 2], [])


@lru_cache(maxsize=32)
def _integrator(friction: str, steps: int) -> ca.Function:
    """``(z0[4], torques, robot, h) -> z[4, steps + 1]``: ``steps`` RK4 steps of size ``h``."""
    dynamics = forward_dynamics(friction)
    z = ca.SX.sym("z", 4)
    torques = ca.SX.sym("torques", 2)
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    h = ca.SX.sym("h")

    def rate(at: ca.SX) -> ca.SX:
        return ca.vertcat(at[2:4], dynamics(at, torques, robot))

    k1 = rate(z)
    k2 = rate(z + h / 2 * k1)
    k3 = rate(z + h / 2 * k2)
    k4 = rate(z + h * k3)
    step = ca.Function("rk4", [z, torques, robot, h],
                       [z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    run = step.mapaccum("rk4_accumulated", steps)
    z0 = ca.MX.sym("z0", 4)
    torques_mx = ca.MX.sym("torques", 2)
    robot_mx = ca.MX.sym("robot", len(ROBOT_PARAMETERS))
    h_mx = ca.MX.sym("h")
    path = run(z0, torques_mx, robot_mx, h_mx)
    return ca.Function(f"constant_torque_path_{friction}_{steps}",
                       [z0, torques_mx, robot_mx, h_mx], [ca.horzcat(z0, path)])


def _unknowns(w: Any, step_length: Any) -> tuple[Any, Any]:
    """Initial state ``(x, y, ẋ, ẏ)`` and the torques ``(τ, F)`` of the decision vector."""
    return ca.vertcat(-step_length / 2, w[2], w[3], w[4]), w[0:2]


@dataclass(frozen=True)
class _Shape:
    friction: str
    steps: int
    periodic_vertical_velocity: bool
    ipopt_options: tuple[tuple[str, Any], ...] = ()


@lru_cache(maxsize=16)
def _nlp(shape: _Shape) -> tuple[ca.Function, int]:
    """The shooting NLP of one shape, built once: ``p = (robot, L, T, ε)``."""
    w = ca.MX.sym("w", len(UNKNOWNS))
    p = ca.MX.sym("p", len(ROBOT_PARAMETERS) + 3)
    robot, step_length, duration, smoothing = (p[:len(ROBOT_PARAMETERS)],
                                               p[-3], p[-2], p[-1])
    z0, torques = _unknowns(w, step_length)
    h = duration / shape.steps
    path = _integrator(shape.friction, shape.steps)(z0, torques, robot, h)
    count = shape.steps + 1
    accelerations = _mapped_dynamics(shape.friction, count)(path, torques, robot)
    states = ca.vertcat(path, accelerations)
    point = model(shape.friction).signed_point.map(f"signed_map{count}", "serial", count, [2, 3], [])
    plus = point(state=states, jerk=ca.MX.zeros(2, count), robot=robot, friction_sign=1)
    minus = point(state=states, jerk=ca.MX.zeros(2, count), robot=robot, friction_sign=-1)
    lower_row = CONSTRAINTS.index("prismatic_torque_lower")
    constraints = ca.vertcat(*[(minus if row == lower_row else plus)["constraints"][row, :]
                               for row in range(len(CONSTRAINTS))])
    # J_CE with tanh(v/ε) for Ipopt; Simpson's rule on the RK4 nodes (steps is even)
    velocity = plus["friction_velocity"]
    sign = ca.tanh(velocity / smoothing)
    radius = robot[ROBOT_PARAMETERS.index("pinion_radius")]
    coulomb = robot[ROBOT_PARAMETERS.index("friction_force")]
    motor = radius * (torques[1] + coulomb * sign) if shape.friction != "none" \
        else radius * torques[1] * ca.MX.ones(1, count)
    rate = 0.5 * (torques[0] ** 2 + motor ** 2)
    weights = np.ones(count)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    objective = h / 3 * ca.mtimes(rate, ca.DM(weights))
    end = path[:, -1]
    ends = [end[0] - step_length / 2, end[1] - w[2], end[2] - w[3]]
    if shape.periodic_vertical_velocity:
        ends.append(end[3] - w[4])
    g = ca.vertcat(*ends, ca.vec(constraints.T))
    solver = ipopt.build(f"constant_torque_{shape.friction}_{shape.steps}",
                         {"x": w, "p": p, "f": objective, "g": g},
                         {**_DEFAULT_IPOPT, **dict(shape.ipopt_options)},
                         shown=dict(shape.ipopt_options))
    return solver, len(ends)


@dataclass(frozen=True, eq=False)
class ConstantTorqueWalk:
    """The cheapest walk of zero torque change (the module docstring).

    Attributes
    ----------
    step, robot : Step, Robot
    ankle_torque : float
        The constant ``τ`` [N m].
    leg_force : float
        The constant net leg force ``F`` [N]; the motor torque is ``r (F + f_f)``.
    initial_state : ndarray, shape (4,)
        ``x(0) = −L/2, y(0), ẋ(0), ẏ(0)`` [m, m, m/s, m/s].
    energy : float
        ``J_CE`` [N² m² s] with the exact friction sign.
    energy_smoothed : float
        The NLP's objective (``tanh(v / ε)``, Simpson on the shooting nodes).
    torque_change : float
        ``J_TC`` [N² m² / s]: 0 by construction (constant torques; the friction jump of the motor
        torque is not a rate of the command, docs/model.md §10).
    switch_times : ndarray
        Times [s] where the friction velocity changes sign.
    end_residual : float
        Largest end-condition residual on the re-integration [m, m/s].
    violation : float
        Largest path-constraint value on the re-integration (``<= 0``: feasible).
    success : bool
        Ipopt converged, ``end_residual`` and ``violation`` within
        :data:`FEASIBILITY_TOLERANCE`.
    status : str
        Ipopt's return status, or the check that failed.
    steps : int
        RK4 steps of the shooting.
    smoothing : float
        ``ε`` [m/s] of the objective's ``tanh``.
    periodic_vertical_velocity : bool
        ``ẏ(0) = ẏ(T)`` imposed.
    local_optima : tuple of (str, float, bool)
        Each start: its label, exact ``J_CE`` and success (the starts are solved on the coarse
        shooting grid, whose end residual is often above the tolerance: they are starts only).
    converged : bool
        Ipopt returned ``Solve_Succeeded`` (an "acceptable" stop is not convergence).
    """

    step: Step
    robot: Robot
    ankle_torque: float
    leg_force: float
    initial_state: np.ndarray
    energy: float
    energy_smoothed: float
    switch_times: np.ndarray
    end_residual: float
    violation: float
    success: bool
    status: str
    steps: int
    smoothing: float
    periodic_vertical_velocity: bool
    local_optima: tuple[tuple[str, float, bool], ...] = field(default=())
    torque_change: float = 0.0
    converged: bool = False

    @property
    def unknowns(self) -> np.ndarray:
        """The decision vector :data:`UNKNOWNS`."""
        return np.array([self.ankle_torque, self.leg_force, *self.initial_state[1:]])

    @property
    def torques(self) -> np.ndarray:
        """``(τ, F)`` [N m, N]."""
        return np.array([self.ankle_torque, self.leg_force])

    def states(self, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Times ``(steps + 1,)`` [s] and states ``(6, steps + 1)`` of an RK4 re-integration."""
        check_int("steps", steps, 2, 10**6)
        duration = self.step.duration
        path = np.asarray(_integrator(self.robot.friction, steps)(
            self.initial_state, self.torques, self.robot.vector(), duration / steps))
        accelerations = np.asarray(_mapped_dynamics(self.robot.friction, steps + 1)(
            path, self.torques, self.robot.vector()))
        return np.linspace(0.0, duration, steps + 1), np.vstack([path, accelerations])

    def sample(self, n: int = 2001) -> dict[str, np.ndarray]:
        """The :data:`ocp.SAMPLE_FIELDS` at ``n`` equally spaced times (an RK4 re-integration
        with ``max(n − 1, refine × steps)`` steps, read at the ``n`` times), exact friction sign."""
        check_int("n", n, 2, 10**6)
        per = max(1, -(-REFINE * self.steps // (n - 1)))
        t, state = self.states(per * (n - 1))
        t, state = t[::per], state[:, ::per]
        signs = np.sign(for_robot(self.robot, exact_sign=True).evaluate(
            state, None, self.robot)["friction_velocity"])
        return sample_trajectory(t, state, None, self.robot, signs)


def _exact_energy(t: np.ndarray, state: np.ndarray, torques: np.ndarray, robot: Robot
                  ) -> tuple[float, np.ndarray]:
    """``J_CE`` with the exact sign and the switch times, from a fine re-integration.

    Between switches the motor torque is constant, so ``J_CE = ½ Σ (τ² + r² (F + σ F_c)²) Δt``
    over the sign runs. A switch is a sign change between two grid times where
    ``|v| > RESTING_VELOCITY`` (round-off around ``v = 0`` is no switch); its time is the linear
    interpolation of the zero of ``v`` between them.
    """
    velocity = for_robot(robot, exact_sign=True).evaluate(state, None, robot)["friction_velocity"]
    moving = np.flatnonzero(np.abs(velocity) > RESTING_VELOCITY)
    signs = np.sign(velocity[moving])
    change = np.flatnonzero(signs[:-1] != signs[1:])
    before, after = moving[change], moving[change + 1]
    switches = t[before] - velocity[before] * (t[after] - t[before]) / (
        velocity[after] - velocity[before])
    edges = np.concatenate([[t[0]], switches, [t[-1]]])
    run_signs = (np.concatenate([signs[:1], signs[change + 1]]) if moving.size
                 else np.zeros(1))
    coulomb = 0.0 if robot.friction == "none" else robot.friction_force
    motor = robot.pinion_radius * (torques[1] + coulomb * run_signs)
    energy = 0.5 * np.sum((torques[0] ** 2 + motor ** 2) * np.diff(edges))
    return float(energy), switches


def _starts(step: Step, robot: Robot, count: int) -> list[tuple[str, np.ndarray]]:
    """Constant-height starts spread over ``[y_min, reach]``: ``τ = 0``, ``F = m g``."""
    reach = np.sqrt(robot.leg_length_max ** 2 - (step.length / 2) ** 2)
    heights = np.linspace(robot.height_min, reach, count + 2)[1:-1] if count > 1 else \
        [0.5 * (robot.height_min + reach)]
    return [(f"height {height:.3f} m",
             np.array([0.0, robot.mass * robot.gravity, height, step.length / step.duration, 0.0]))
            for height in heights]


def constant_torque_walk(step: Step, robot: Robot, *, steps: int = 200,
                         periodic_vertical_velocity: bool = True, smoothing: float | None = None,
                         starts: int = 3, ipopt_options: Mapping[str, Any] | None = None
                         ) -> ConstantTorqueWalk:
    """The cheapest walk with constant ankle torque and net leg force (zero ``J_TC``).

    Parameters
    ----------
    step : Step
        Step length ``L`` [m] and duration ``T`` [s].
    robot : Robot
        The robot (its friction argument, limits and margin; ``friction_smoothing`` is the
        default ``smoothing``).
    steps : int
        RK4 shooting steps (even, 10 to 20000).
    periodic_vertical_velocity : bool
        Impose ``ẏ(0) = ẏ(T)`` (the consistent problem's end condition).
    smoothing : float, optional
        ``ε`` [m/s] of ``tanh(v / ε)`` in the objective only, in (0, 1]; default
        ``robot.friction_smoothing``.
    starts : int
        Starts at constant heights spread over ``[y_min, reach]`` (1 to 20); the best is kept.
    ipopt_options : mapping, optional
        More Ipopt options (``{"ipopt.max_iter": 50}``).

    Returns
    -------
    ConstantTorqueWalk
        The best start; ``local_optima`` lists every start.

    Raises
    ------
    ValueError
        A parameter out of its range, or a step the leg cannot reach.
    """
    if not isinstance(step, Step):
        raise ValueError(f"step must be an ocp.Step, got {step!r}")
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be an ocp.Robot, got {robot!r}")
    check_reachable(step, robot)
    check_int("steps", steps, 10, 20000)
    if steps % 2:
        raise ValueError(f"steps = {steps} is not allowed: must be even (Simpson's rule)")
    check_flag("periodic_vertical_velocity", periodic_vertical_velocity)
    epsilon = robot.friction_smoothing if smoothing is None else check_real(
        "smoothing", smoothing, 0.0, 1.0, low_open=True, unit="m/s")
    check_int("starts", starts, 1, 20)
    options = ipopt.check_options(ipopt_options or {})
    coarse = max(COARSE_STEPS_MIN, 2 * (steps // (2 * COARSE_FACTOR)))
    parameters = np.concatenate([robot.vector(), [step.length, step.duration, epsilon]])
    labels, found = [], []
    for label, guess in _starts(step, robot, starts):
        labels.append(label)
        found.append(_solve(step, robot, parameters, guess, min(coarse, steps), epsilon,
                            periodic_vertical_velocity, options))
    best = min(found, key=lambda walk: (not walk.success, not walk.converged, walk.energy))
    if coarse < steps:
        labels.append(f"best start on {steps} steps")
        best = _solve(step, robot, parameters, best.unknowns, steps, epsilon,
                      periodic_vertical_velocity, options)
        found.append(best)
    optima = tuple((label, walk.energy, walk.success) for label, walk in zip(labels, found))
    return dataclasses.replace(best, local_optima=optima)


def _solve(step: Step, robot: Robot, parameters: np.ndarray, guess: np.ndarray, steps: int,
           epsilon: float, periodic: bool, options: Mapping[str, Any]) -> ConstantTorqueWalk:
    """One Ipopt solve of the shooting NLP from ``guess``, re-integrated and checked."""
    solver, end_count = _nlp(_Shape(robot.friction, steps, periodic,
                                    tuple(sorted(options.items()))))
    g_lower = np.concatenate([np.zeros(end_count),
                              np.full(len(CONSTRAINTS) * (steps + 1), -np.inf)])
    result, stats = ipopt.run(solver, options, x0=guess, p=parameters, lbg=g_lower,
                              ubg=np.zeros_like(g_lower))
    return _checked(step, robot, np.asarray(result["x"]).ravel(), float(result["f"]), stats,
                    steps, epsilon, periodic)


def _checked(step: Step, robot: Robot, w: np.ndarray, smoothed: float, stats: Mapping[str, Any],
             steps: int, epsilon: float, periodic: bool) -> ConstantTorqueWalk:
    """The walk of a solved decision vector, re-integrated and checked."""
    z0 = np.asarray(_unknowns(w, step.length)[0], dtype=float).ravel()
    walk = ConstantTorqueWalk(step, robot, float(w[0]), float(w[1]), z0, float("nan"), smoothed,
                              np.array([]), float("nan"), float("nan"), False,
                              str(stats["return_status"]), steps, epsilon, periodic)
    with stop_on_interrupt():
        t, state = walk.states(REFINE * steps)
    energy, switches = _exact_energy(t, state, walk.torques, robot)
    end = state[:4, -1]
    residuals = [end[0] - step.length / 2, end[1] - w[2], end[2] - w[3]]
    if periodic:
        residuals.append(end[3] - w[4])
    end_residual = float(np.max(np.abs(residuals)))
    signed = model(robot.friction)
    rows = signed.evaluate(state, None, robot, friction_sign=1.0)["constraints"]
    lower = CONSTRAINTS.index("prismatic_torque_lower")
    rows[lower] = signed.evaluate(state, None, robot, friction_sign=-1.0)["constraints"][lower]
    violation = float(np.max(rows))
    converged = stats["return_status"] == ipopt.SUCCESS     # not "Solved_To_Acceptable_Level"
    status = walk.status
    if converged and end_residual > FEASIBILITY_TOLERANCE:
        status = f"end conditions off by {end_residual:.1e} on the re-integration"
    elif converged and violation > FEASIBILITY_TOLERANCE:
        worst = CONSTRAINTS[int(np.argmax(np.max(rows, axis=1)))]
        status = f"{worst} violated by {violation:.1e} on the re-integration"
    success = converged and end_residual <= FEASIBILITY_TOLERANCE and \
        violation <= FEASIBILITY_TOLERANCE
    return dataclasses.replace(walk, converged=converged, energy=energy, switch_times=switches,
                    end_residual=end_residual,
                    violation=violation, success=success, status=status)


