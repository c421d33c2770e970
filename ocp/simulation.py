"""Closed-loop simulation of the point mass under the paper's ZMP control law (docs/model.md §6).

The plant is the point mass pushed by the ground reaction, which points from the ZMP ``(ξ, 0)``
to the mass with a magnitude set by the input ``u`` [N/m] (paper eqs. 6-7)::

    m ẍ = (x − ξ) u,        m ÿ = y u − m g

and the controller (paper eqs. 8-9) chooses ``u`` and ``ξ`` from the tracking error::

    u = ( −k_py (y − y_ref) − k_vy ẏ + m g ) / y
    ξ = x + ( k_px (x − x_ref) + k_vx ẋ ) / u

Signs, derived: substituting the law into the plant gives ``y u = m g − k_py (y − y_ref) − k_vy ẏ``
and ``(x − ξ) u = −(k_px (x − x_ref) + k_vx ẋ)``, so the closed loop is the pair of linear PD loops

    m ẍ = −k_px (x − x_ref) − k_vx ẋ,        m ÿ = −k_py (y − y_ref) − k_vy ẏ,

stable for positive gains (natural frequency ``sqrt(k_p / m)``, damping ``k_v / (2 sqrt(k_p m))``).
The signs of docs/model.md §6 are right. The damping acts on the velocity itself, not on its error: a
moving reference is followed with a lag (``x − x_ref → −k_vx v / k_px`` on a ramp of speed ``v``),
and the reference acceleration is not fed forward, so the paper's law never tracks exactly.

With ``feed_forward=True`` the law becomes

    y u = m (g + ÿ_ref) − k_py (y − y_ref) − k_vy (ẏ − ẏ_ref)
    (x − ξ) u = m ẍ_ref − k_px (x − x_ref) − k_vx (ẋ − ẋ_ref)

and the errors ``e = x − x_ref`` (and likewise in ``y``) obey ``m ë = −k_p e − k_v ė``: from the
reference's own initial state the tracking is exact, and a perturbation decays as a damped
oscillator.

Integration: the ODE is written with the normal force ``N = y u`` and the horizontal force
``F = (x − ξ) u`` the law commands, never with ``1/u``, so it stays defined where the ground would
have to pull (``u ≤ 0``). There the foot has lost contact and the ZMP does not exist; the
simulation continues as if the ground could pull and reports the first time it happened
(:attr:`Simulation.lost_contact_at`). The ZMP is not saturated to the sole either: leaving the sole
is reported (:attr:`Simulation.left_sole_at`), not prevented.

The reference is the trajectory itself, not a fit: a :class:`Solution`'s collocation polynomials
are written into the ODE (the interval chosen with ``casadi.pw_const``, the basis of
:meth:`Collocation.lagrange`), and any other object's ``states_at`` is called where the integrator
asks. The integrator runs in the time normalized to the step and takes the reference's data, the
gains and the robot as parameters, so it is built once per shape and reused.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache, lru_cache
from typing import Any

import casadi as ca
import numpy as np

from .checks import check_choice, check_flag, check_int, check_real
from .interrupts import stop_on_interrupt
from .reference import REFERENCE_FIELDS, Reference, collocation_polynomials, reference_of
from .parameters import Robot
from .trajectory import robot_of

INTEGRATORS = ("cvodes", "idas")
"""SUNDIALS integrators of CasADi that :func:`simulate` accepts."""


SIMULATED_STATE = ("x", "y", "xd", "yd")
"""The simulated state, in order; ``initial_offset`` uses the same order."""

MAX_OFFSET_SPEED = 10.0
"""Largest start-velocity offset [m/s] :func:`simulate` accepts (the paper's step moves at
0.09 m/s on average)."""

DEFAULT_FREQUENCY = 25.0
"""Default natural frequency of both closed loops [rad/s] (a controller choice, not the paper's)."""

DEFAULT_DAMPING = 1.0
"""Default damping ratio of both closed loops (critical damping)."""


@dataclass(frozen=True)
class Gains:
    """Feedback gains of the ZMP controller (paper eqs. 8-9), SI units.

    Parameters
    ----------
    k_px : float
        Horizontal position gain [N/m].
    k_vx : float
        Horizontal velocity gain [N s/m].
    k_py : float
        Vertical position gain [N/m].
    k_vy : float
        Vertical velocity gain [N s/m].

    Notes
    -----
    Each closed loop is ``m ë = −k_p e − k_v ė`` (see the module docstring), so
    ``k_p = m ω²`` and ``k_v = 2 ζ m ω`` give natural frequency ``ω`` and damping ratio ``ζ``:
    :meth:`tuned`. The default of :func:`simulate`, ``Gains.tuned(robot)`` (``ω = 25 rad/s``,
    ``ζ = 1``), is ``k_p = 1093.75 N/m`` and ``k_v = 87.5 N s/m`` for the paper's 1.75 kg robot:
    a critically damped loop with time constant ``1/ω = 40 ms``, 20 times shorter than the step.
    """

    k_px: float
    k_vx: float
    k_py: float
    k_vy: float

    def __post_init__(self) -> None:
        for name, unit in (("k_px", "N/m"), ("k_vx", "N s/m"), ("k_py", "N/m"),
                           ("k_vy", "N s/m")):
            object.__setattr__(self, name, check_real(f"Gains.{name}", getattr(self, name), 0.0,
                                                      low_open=True, unit=unit))

    @classmethod
    def tuned(cls, robot: Robot, frequency: float = DEFAULT_FREQUENCY,
              damping: float = DEFAULT_DAMPING) -> "Gains":
        """Gains giving both loops natural frequency ``frequency`` and damping ratio ``damping``.

        Parameters
        ----------
        robot : Robot
            Its ``mass`` [kg] scales the gains.
        frequency : float
            Natural frequency ``ω`` [rad/s], > 0.
        damping : float
            Damping ratio ``ζ``, > 0 (1 = critical).

        Returns
        -------
        Gains
            ``k_p = m ω²`` [N/m], ``k_v = 2 ζ m ω`` [N s/m], the same in ``x`` and ``y``.
        """
        if not isinstance(robot, Robot):
            raise ValueError(f"robot = {robot!r} is not allowed: pass an ocp.Robot")
        omega = check_real("frequency", frequency, 0.0, low_open=True, unit="rad/s")
        zeta = check_real("damping", damping, 0.0, low_open=True)
        k_p = robot.mass * omega**2
        k_v = 2.0 * zeta * robot.mass * omega
        return cls(k_px=k_p, k_vx=k_v, k_py=k_p, k_vy=k_v)

    def vector(self) -> np.ndarray:
        """``[k_px, k_vx, k_py, k_vy]`` [N/m, N s/m, N/m, N s/m]."""
        return np.array([self.k_px, self.k_vx, self.k_py, self.k_vy])


@dataclass(frozen=True, eq=False)
class Simulation:
    """A closed-loop simulation of one trajectory. Arrays have shape ``(samples,)``.

    Attributes
    ----------
    t : ndarray
        Output times [s].
    x, y : ndarray
        Simulated position of the mass [m].
    xd, yd : ndarray
        Simulated velocity [m/s].
    xdd, ydd : ndarray
        Simulated acceleration [m/s²] (the closed-loop right-hand side at the output times).
    u : ndarray
        Control input ``u`` [N/m] (paper eq. 8); the ground reaction is ``u (x − ξ, y)``.
    zmp : ndarray
        ZMP ``ξ = x − y F / N`` [m] (paper eq. 9), the actuating signal; ``nan`` where there is
        no contact (``contact`` false): there the ZMP does not exist, and ``F / N`` is 0/0
        round-off (a ballistic phase of the plan).
    normal_force : ndarray
        Vertical ground reaction ``N = y u`` [N]; negative means the ground would have to pull.
    contact : ndarray of bool
        ``N > force_tolerance``: the ground pushes and the ZMP is defined.
    horizontal_force : ndarray
        Horizontal ground reaction ``(x − ξ) u`` [N].
    x_ref, y_ref : ndarray
        Reference position [m].
    xd_ref, yd_ref : ndarray
        Reference velocity [m/s].
    tracking_error : ndarray
        Euclidean position error ``|(x, y) − (x_ref, y_ref)|`` [m].
    max_tracking_error : float
        Largest ``tracking_error`` over the output times [m].
    zmp_margin : float
        ``zmp_limit − max |ξ|`` over the times with ``contact`` [m]; negative when the ZMP left
        the sole; ``nan`` if there was never contact.
    left_sole_at : float or None
        First time [s] ``|ξ|`` exceeded ``zmp_limit + zmp_tolerance`` while in contact (linear
        interpolation between output times), ``None`` if never.
    lost_contact_at : float or None
        First time [s] the normal force fell below ``−force_tolerance`` (interpolated likewise),
        ``None`` if never.
    success : bool
        The integrator reached the end of the step.
    status : str
        ``"success"``, or the integrator's error message (the arrays are then ``nan``).
    gains : Gains
        The feedback gains used.
    feed_forward : bool
        Whether the reference velocity and acceleration were fed forward.
    initial_offset : ndarray, shape (4,)
        Start minus the reference's initial state: ``dx, dy`` [m], ``dxd, dyd`` [m/s].
    robot : Robot
        The simulated robot (``mass``, ``gravity``, ``zmp_limit`` used).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    xd: np.ndarray
    yd: np.ndarray
    xdd: np.ndarray
    ydd: np.ndarray
    u: np.ndarray
    zmp: np.ndarray
    normal_force: np.ndarray
    contact: np.ndarray
    horizontal_force: np.ndarray
    x_ref: np.ndarray
    y_ref: np.ndarray
    xd_ref: np.ndarray
    yd_ref: np.ndarray
    tracking_error: np.ndarray
    max_tracking_error: float
    zmp_margin: float
    left_sole_at: float | None
    lost_contact_at: float | None
    success: bool
    status: str
    gains: Gains
    feed_forward: bool
    initial_offset: np.ndarray
    robot: Robot


# -- the reference: exact, as a CasADi function of time -----------------------------------------

LAW_PARAMETERS = ("k_px", "k_vx", "k_py", "k_vy", "mass", "gravity")
"""Numeric inputs of the control law, in order (gains [N/m, N s/m], ``m`` [kg], ``g`` [m/s²])."""


class _Call(ca.Callback):
    """``t -> reference[6]``: a Python function of time inside a CasADi graph.

    One instance lives in each cached integrator of kind ``("call",)``; :func:`simulate` sets
    :attr:`function` for one run (under :attr:`lock`) and clears it afterwards. An exception of
    the function is kept in :attr:`error` so that :func:`simulate` raises it as it was.
    """

    def __init__(self) -> None:
        ca.Callback.__init__(self)
        self.function: Callable[[float], np.ndarray] | None = None
        self.error: BaseException | None = None
        self.lock = threading.Lock()
        self.construct("reference", {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(len(REFERENCE_FIELDS), 1)

    def eval(self, arguments: list[ca.DM]) -> list[ca.DM]:
        function = self.function
        if function is None:
            raise RuntimeError("the reference function is read outside simulate()")
        try:
            return [ca.DM(function(float(arguments[0])))]
        except Exception as error:
            self.error = error
            raise


# -- the closed loop -------------------------------------------------------------------------


@cache
def _law(feed_forward: bool) -> ca.Function:
    """``(state[4], reference[6], law[6]) -> (rate[4], normal_force, horizontal_force)``."""
    state = ca.SX.sym("state", len(SIMULATED_STATE))
    reference = ca.SX.sym("reference", len(REFERENCE_FIELDS))
    law = ca.SX.sym("law", len(LAW_PARAMETERS))
    x, y, xd, yd = ca.vertsplit(state)
    x_ref, y_ref, xd_ref, yd_ref, xdd_ref, ydd_ref = ca.vertsplit(reference)
    k_px, k_vx, k_py, k_vy, m, g = ca.vertsplit(law)
    if feed_forward:
        normal = m * (g + ydd_ref) - k_py * (y - y_ref) - k_vy * (yd - yd_ref)
        horizontal = m * xdd_ref - k_px * (x - x_ref) - k_vx * (xd - xd_ref)
    else:   # the paper's law: y u and (x − ξ) u of eqs. 8-9
        normal = m * g - k_py * (y - y_ref) - k_vy * yd
        horizontal = -(k_px * (x - x_ref) + k_vx * xd)
    rate = ca.vertcat(xd, yd, horizontal / m, (normal - m * g) / m)
    return ca.Function("closed_loop", [state, reference, law], [rate, normal, horizontal],
                       ["state", "reference", "law"], ["rate", "normal_force", "horizontal_force"])


@lru_cache(maxsize=32)
def _law_map(feed_forward: bool, samples: int) -> ca.Function:
    """:func:`_law` over ``samples`` output times, the law's parameters shared."""
    return _law(feed_forward).map(f"closed_loop_map{samples}", "serial", samples, [2], [])


@lru_cache(maxsize=32)
def _integrator(kind: tuple[Any, ...], feed_forward: bool, integrator: str, samples: int,
                options: tuple[tuple[str, Any], ...]) -> tuple[ca.Function, _Call | None]:
    """The closed loop's integrator for one shape, built once.

    It runs in the normalized time ``σ = (t − start) / duration`` from 0 to 1 on ``samples``
    equally spaced outputs, with parameters ``[start, duration, law, data]``, so that one
    integrator serves every step, gain and trajectory of the shape.
    """
    call = _Call() if kind[0] == "call" else None
    symbol = ca.MX if call else ca.SX
    sigma = symbol.sym("sigma")
    state = symbol.sym("state", len(SIMULATED_STATE))
    data_size = 0 if call else (kind[1] + 1) + len(REFERENCE_FIELDS) * (kind[3] + 1) * kind[1]
    parameters = symbol.sym("p", 2 + len(LAW_PARAMETERS) + data_size)
    start, duration = parameters[0], parameters[1]
    law = parameters[2:2 + len(LAW_PARAMETERS)]
    t = start + sigma * duration
    if call:
        reference = call(t)
    else:
        intervals, scheme, degree = kind[1:]
        data = parameters[2 + len(LAW_PARAMETERS):]
        mesh = data[:intervals + 1]
        nodes = ca.reshape(data[intervals + 1:], len(REFERENCE_FIELDS) * (degree + 1), intervals)
        reference = collocation_polynomials(intervals, scheme, degree)(t, mesh, nodes)
    rate = _law(feed_forward)(state, reference, law)[0]
    dae = {"x": state, "t": sigma, "p": parameters, "ode": duration * rate}
    function = ca.integrator(f"closed_loop_{integrator}", integrator, dae, 0.0,
                             np.linspace(0.0, 1.0, samples), dict(options))
    return function, call


def _integrate(reference: Reference, law: np.ndarray, initial: np.ndarray, feed_forward: bool,
               integrator: str, samples: int, options: dict[str, Any]) -> np.ndarray:
    """States ``(4, samples)`` at the output times; raises ``RuntimeError`` if SUNDIALS fails."""
    key = tuple(sorted(options.items()))
    try:
        hash(key)
    except TypeError:   # an option value that is a list, say: build this one uncached
        function, call = _integrator.__wrapped__(reference.kind, feed_forward, integrator,
                                                 samples, key)
    else:
        function, call = _integrator(reference.kind, feed_forward, integrator, samples, key)
    parameters = np.concatenate([[reference.start, reference.end - reference.start], law,
                                 reference.data])
    if call is None:
        return np.asarray(function(x0=initial, p=parameters)["xf"])
    with call.lock:
        call.function, call.error = reference.point, None
        try:
            return np.asarray(function(x0=initial, p=parameters)["xf"])
        except RuntimeError:
            if call.error is not None:
                raise call.error from None
            raise
        finally:
            call.function = None


def _first_crossing(t: np.ndarray, excess: np.ndarray) -> float | None:
    """First time ``excess`` turns positive, linearly interpolated; ``None`` if it never does."""
    above = np.flatnonzero(excess > 0)
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0 or not np.isfinite(excess[k - 1]) or not np.isfinite(excess[k]):
        return float(t[k])
    fraction = -excess[k - 1] / (excess[k] - excess[k - 1])
    return float(t[k - 1] + fraction * (t[k] - t[k - 1]))


def simulate(
    trajectory: Any,
    robot: Robot | None = None,
    *,
    gains: Gains | None = None,
    feed_forward: bool = False,
    initial_offset: Any = None,
    samples: int = 2001,
    integrator: str = "cvodes",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    reference_samples: int = 4001,
    zmp_tolerance: float = 1e-6,
    force_tolerance: float = 1e-5,
    integrator_options: Mapping[str, Any] | None = None,
) -> Simulation:
    """Track a trajectory in closed loop with the paper's ZMP controller (docs/model.md §6).

    Parameters
    ----------
    trajectory : Solution, or object with ``states_at(t)`` and ``.step``
        The reference over ``[0, step.duration]``, read exactly. An :class:`ocp.Solution` is
        tracked through its collocation polynomials, built into the ODE (the integrator is
        cached per mesh size, scheme and degree). Any other object with ``states_at(t) ->
        (state (6, K), jerk (2, K))`` (a GA result, say) is called by the integrator at the
        times it needs, through a ``casadi.Callback``: exact, but a Python call per right-hand
        side. An object with only ``sample(n)`` returning arrays ``t, x, y, xd, yd, xdd, ydd``
        (SI) is followed through a cubic B-spline of ``reference_samples`` of them, the one
        reference that is not exact.
    robot : Robot, optional
        The simulated robot: ``mass`` [kg] and ``gravity`` [m/s²] in the plant and the law,
        ``zmp_limit`` [m] for the sole check. Default: ``trajectory.robot``.
    gains : Gains, optional
        Feedback gains. Default ``Gains.tuned(robot)``: natural frequency 25 rad/s and damping 1
        in both loops, i.e. ``k_p = m ω²``, ``k_v = 2 m ω`` (1093.75 N/m and 87.5 N s/m for the
        paper's 1.75 kg robot).
    feed_forward : bool
        ``False`` (default): the paper's law, eqs. 8-9, velocity gains on ``ẋ, ẏ`` and no
        reference acceleration. ``True``: add ``m ẍ_ref`` to the horizontal force ``(x − ξ) u``
        and ``m ÿ_ref`` to the normal force ``y u``, and damp the velocity error
        ``ẋ − ẋ_ref``, ``ẏ − ẏ_ref`` instead of the velocity; then the error obeys
        ``m ë = −k_p e − k_v ė`` and the tracking from the reference's initial state is exact.
    initial_offset : array_like, shape (4,), optional
        Start minus the reference's initial state: ``dx, dy`` [m], ``dxd, dyd`` [m/s]. Default
        zero (start on the reference).
    samples : int
        Output times, equally spaced over the trajectory's time span (at least 2).
    integrator : {"cvodes", "idas"}
        CasADi's SUNDIALS integrator.
    rtol, atol : float
        Relative and absolute integrator tolerances, in (0, 1).
    reference_samples : int
        Samples of a trajectory that has only ``sample(n)``, for its spline (at least 4).
    zmp_tolerance : float
        ``|ξ|`` may exceed ``zmp_limit`` by this much [m] before :attr:`Simulation.left_sole_at`
        is set (a plan that rides on the sole's edge is not a violation), >= 0.
    force_tolerance : float
        Normal forces within this much of zero [N] count as no contact (ZMP undefined, ``nan``);
        the normal force must fall this far below zero before :attr:`Simulation.lost_contact_at`
        is set, >= 0. The default, 1e-5 N (6e-7 of the paper robot's weight), sits above the
        round-off of a plan's ballistic phase (~2e-7 N for the free minimum-CE step).
    integrator_options : mapping, optional
        Further options for ``casadi.integrator`` (they override ``rtol``, ``atol``).

    Returns
    -------
    Simulation
        Simulated states, ``u``, ``ξ``, forces, reference, tracking error and the sole and
        contact checks. An integrator failure gives ``success=False``, its message in
        ``status`` and ``nan`` arrays.

    Raises
    ------
    ValueError
        Bad input, before integrating, naming the parameter, its value and the allowed range.

    Notes
    -----
    The closed loop is integrated as ``m ẍ = F``, ``m ÿ = N − m g`` with the commanded forces
    ``F = (x − ξ) u`` and ``N = y u`` (module docstring); ``u = N / y`` and ``ξ = x − y F / N``
    are evaluated at the output times. The simulation continues through a loss of contact as
    if the ground could pull; the ZMP is not saturated to the sole.
    """
    robot = robot_of(trajectory, robot)
    if gains is None:
        gains = Gains.tuned(robot)
    if not isinstance(gains, Gains):
        raise ValueError(f"gains = {gains!r} is not allowed: pass an ocp.Gains or None")
    feed_forward = check_flag("feed_forward", feed_forward)
    if initial_offset is None:
        offset = np.zeros(len(SIMULATED_STATE))
    else:
        try:
            offset = np.asarray(initial_offset, dtype=float)
        except (TypeError, ValueError):
            offset = np.full(1, np.nan)
        if offset.shape != (len(SIMULATED_STATE),) or not np.all(np.isfinite(offset)):
            raise ValueError(f"initial_offset = {initial_offset!r} is not allowed: expected 4 "
                             f"finite numbers dx, dy [m], dxd, dyd [m/s]")
        reach = robot.leg_length_max
        if np.any(np.abs(offset[:2]) > reach) or np.any(np.abs(offset[2:]) > MAX_OFFSET_SPEED):
            raise ValueError(f"initial_offset = {initial_offset!r} is out of range: allowed "
                             f"|dx|, |dy| <= leg_length_max = {reach:g} m and |dxd|, |dyd| <= "
                             f"{MAX_OFFSET_SPEED:g} m/s")
    samples = check_int("samples", samples, 2)
    reference_samples = check_int("reference_samples", reference_samples, 4)
    check_choice("integrator", integrator, INTEGRATORS)
    rtol = check_real("rtol", rtol, 0.0, 1.0, low_open=True, high_open=True)
    atol = check_real("atol", atol, 0.0, 1.0, low_open=True, high_open=True)
    zmp_tolerance = check_real("zmp_tolerance", zmp_tolerance, 0.0, unit="m")
    force_tolerance = check_real("force_tolerance", force_tolerance, 0.0, unit="N")
    if integrator_options is not None and not isinstance(integrator_options, Mapping):
        raise ValueError(f"integrator_options = {integrator_options!r}: pass a mapping of "
                         f"casadi.integrator options")

    source = reference_of(trajectory, reference_samples)
    grid = np.linspace(source.start, source.end, samples)
    reference_values = source.values(grid)                                  # (6, samples)
    initial = reference_values[:len(SIMULATED_STATE), 0] + offset
    if initial[1] <= 0:
        raise ValueError(f"initial_offset = {initial_offset!r} is out of range: the start height "
                         f"y = {initial[1]:g} m must be > 0 (u = N / y)")

    law = np.concatenate([gains.vector(), [robot.mass, robot.gravity]])
    options = {"abstol": atol, "reltol": rtol, **dict(integrator_options or {})}
    with stop_on_interrupt():  # SUNDIALS turns Ctrl-C into a RuntimeError: raise it as such
        try:
            trajectory_states = _integrate(source, law, initial, feed_forward, integrator,
                                           samples, options)
            success, status = True, "success"
        except RuntimeError as failure:
            trajectory_states = np.full((len(SIMULATED_STATE), samples), np.nan)
            success, status = False, str(failure).strip().splitlines()[-1]
    trajectory_states[:, 0] = initial

    rate, normal, horizontal = (np.asarray(value) for value in _law_map(feed_forward, samples)(
        trajectory_states, reference_values, law))
    normal, horizontal = normal.ravel(), horizontal.ravel()
    x, y, xd, yd = trajectory_states
    with np.errstate(divide="ignore", invalid="ignore"):
        u = normal / y
        contact = normal > force_tolerance
        zmp = np.where(contact, x - y * horizontal / normal, np.nan)
    error = np.hypot(x - reference_values[0], y - reference_values[1])
    zmp_margin = (float(robot.zmp_limit - np.max(np.abs(zmp[contact]))) if contact.any()
                  else math.nan)
    sole_excess = np.where(contact, np.abs(zmp) - robot.zmp_limit - zmp_tolerance, -np.inf)
    return Simulation(
        t=grid, x=x, y=y, xd=xd, yd=yd, xdd=rate[2], ydd=rate[3], u=u, zmp=zmp,
        normal_force=normal, contact=contact, horizontal_force=horizontal,
        x_ref=reference_values[0], y_ref=reference_values[1],
        xd_ref=reference_values[2], yd_ref=reference_values[3],
        tracking_error=error,
        max_tracking_error=float(np.max(error)) if success else math.nan,
        zmp_margin=zmp_margin if success else math.nan,
        left_sole_at=_first_crossing(grid, sole_excess) if success else None,
        lost_contact_at=_first_crossing(grid, -normal - force_tolerance) if success else None,
        success=success, status=status, gains=gains, feed_forward=feed_forward,
        initial_offset=offset, robot=robot,
    )


__all__ = ["DEFAULT_DAMPING", "DEFAULT_FREQUENCY", "INTEGRATORS", "REFERENCE_FIELDS",
           "SIMULATED_STATE", "Gains", "Simulation", "simulate"]
