"""The symbolic model of the prismatic biped, written once in CasADi (docs/model.md §2-3).

Everything that needs the physics (the collocation NLP, the GA's fitness, the simulator, the
reports) evaluates the functions built here; none of them writes an equation again.

Inputs of every function, per time point:

- ``state`` (6): ``x, y, xd, yd, xdd, ydd`` [m, m, m/s, m/s, m/s², m/s²];
- ``jerk`` (2): ``xddd, yddd`` [m/s³] (only the torque-change rate depends on it);
- ``robot`` (11): the numeric robot fields in the order of :data:`ocp.parameters.ROBOT_PARAMETERS`.

The friction argument (``"paper"``, ``"joint"``, ``"none"``) and the sign (smooth ``tanh(v/ε)`` or
exact ``sgn``) change the expression graph, so they select one of a few cached :class:`Model`
instances; all numbers are inputs, so one built function serves every robot.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any
from dataclasses import dataclass
from functools import cache, lru_cache

import casadi as ca
import numpy as np

from .checks import check_choice
from .interrupts import stop_on_interrupt
from .parameters import FRICTION_MODELS, ROBOT_PARAMETERS, Robot
from .terms import NO_TERMS, Terms

STATE = ("x", "y", "xd", "yd", "xdd", "ydd")
"""Names of the state entries, in order."""

JERK = ("xddd", "yddd")
"""Names of the jerk entries, in order."""

CONSTRAINTS = ("zmp_front", "zmp_back", "contact", "leg_length", "height", "ankle_torque_upper",
               "ankle_torque_lower", "prismatic_torque_upper", "prismatic_torque_lower")
"""Path constraints ``g(t) <= 0``, in order (docs/model.md §3, §9):

- ``zmp_front``: ``x (ÿ+g) − y ẍ − zmp_limit (ÿ+g)`` [m²/s²], ZMP ahead of the toe when positive;
- ``zmp_back``: ``−x (ÿ+g) + y ẍ − zmp_limit (ÿ+g)`` [m²/s²], ZMP behind the heel when positive;
- ``contact``: ``δ g − (ÿ + g)`` [m/s²], the normal force is below ``δ m g`` when positive
  (``δ = contact_margin``; 0 in the paper's problem: only a negative force is forbidden);
- ``leg_length``: ``l − l_max`` [m];
- ``height``: ``y_min − y`` [m];
- ``ankle_torque_upper`` / ``_lower``: ``±τ / τ_max − 1`` [1], the ankle torque beyond its limit;
- ``prismatic_torque_upper`` / ``_lower``: ``±τ_f / τ_f,max − 1`` [1], the prismatic motor torque
  beyond its limit. With a limit of ``inf`` (the paper's problem) both are ``−1``: never active.
"""

OUTPUTS = (
    "ankle_torque",
    "prismatic_force",
    "prismatic_torque",
    "friction_force",
    "joint_velocity",
    "leg_length",
    "zmp",
    "normal_acceleration",
    "energy_rate",
    "torque_change_rate",
    "constraints",
    "friction_velocity",
    "custom_rate",
)
"""Outputs of :attr:`Model.point`, in order; ``custom_rate`` is the rate of the problem's own cost
(:class:`ocp.terms.Integrand`, 0 without one)."""


@dataclass(frozen=True)
class Model:
    """The model's CasADi functions for one friction argument and one kind of sign.

    Build with :func:`model` (cached), not directly.

    Attributes
    ----------
    friction : str
        ``"paper"``, ``"joint"`` or ``"none"``.
    exact_sign : bool
        ``True``: ``sgn(v)``; ``False``: ``tanh(v / ε)`` with ``ε = friction_smoothing``.
    point : casadi.Function
        ``(state[6], jerk[2], robot[11]) -> OUTPUTS``, named inputs ``state, jerk, robot`` and
        outputs as in :data:`OUTPUTS`; ``constraints`` has the rows :attr:`constraint_names`
        (:data:`CONSTRAINTS`, then the problem's own).
    terms : Terms
        The problem's own cost and path constraints (:mod:`ocp.terms`).
    signed_point : casadi.Function
        The same outputs with the friction sign given: ``(state, jerk, robot, friction_sign)``,
        ``f_f = F_c · friction_sign`` (a constant ±1 per phase of the exact-friction collocation,
        docs/model.md §10). The torque-change rate then has no switch spike: ``friction_sign``
        does not change inside a phase, and the jump of ``τ_f`` between phases is not a rate.
    """

    friction: str
    exact_sign: bool
    point: ca.Function
    signed_point: ca.Function
    terms: Terms = NO_TERMS

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """The rows of the ``constraints`` output: :data:`CONSTRAINTS`, then the problem's own
        (:attr:`Terms.constraint_names`)."""
        return CONSTRAINTS + self.terms.constraint_names

    def mapped(self, n: int) -> ca.Function:
        """:attr:`point` mapped over ``n`` columns of ``state`` and ``jerk`` (cached per ``n``).

        The ``robot`` input stays one column, shared by every point.
        """
        return _mapped(self, n)

    def signed_mapped(self, n: int) -> ca.Function:
        """:attr:`signed_point` mapped over ``n`` columns of ``state``, ``jerk`` and
        ``friction_sign`` (cached per ``n``); ``robot`` stays one column."""
        return _signed_mapped(self, n)

    def evaluate(self, state: np.ndarray, jerk: np.ndarray | None, robot: Robot | np.ndarray,
                 friction_sign: float | np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Evaluate every output at ``K`` time points.

        Parameters
        ----------
        state : ndarray, shape (6, K)
            ``x, y, xd, yd, xdd, ydd`` per column [SI].
        jerk : ndarray, shape (2, K), or None
            ``xddd, yddd`` per column [m/s³]; ``None`` means zero (only the torque-change rate
            depends on it).
        robot : Robot or ndarray, shape (11,)
            The robot, or its :meth:`Robot.vector`.
        friction_sign : float or ndarray, shape (K,), optional
            The sign of the friction per point (:attr:`signed_point`; a float: the same at every
            point); ``None``: the model's own sign of the friction velocity.

        Returns
        -------
        dict of str to ndarray
            Each output of :data:`OUTPUTS` as shape ``(K,)``; ``constraints`` as
            ``(9 + own constraints, K)``.
        """
        state = np.atleast_2d(np.asarray(state, dtype=float))
        if state.shape[0] != len(STATE):
            raise ValueError(f"state has shape {state.shape}: expected (6, K)")
        count = state.shape[1]
        jerk = np.zeros((len(JERK), count)) if jerk is None else np.atleast_2d(jerk)
        if jerk.shape != (len(JERK), count):
            raise ValueError(f"jerk has shape {jerk.shape}: expected (2, {count})")
        vector = robot.vector() if isinstance(robot, Robot) else np.asarray(robot, dtype=float)
        with stop_on_interrupt():  # CasADi can turn Ctrl-C into a SystemError
            if friction_sign is None:
                values = self.mapped(count)(state, jerk, vector)
            else:
                signs = np.broadcast_to(np.asarray(friction_sign, dtype=float), (count,))
                values = self.signed_mapped(count)(state, jerk, vector, signs[None, :])
            result = {name: np.asarray(value).ravel() for name, value in zip(OUTPUTS, values)}
            result["constraints"] = np.asarray(values[OUTPUTS.index("constraints")])
        return result


@lru_cache(maxsize=256)
def _mapped(model_: Model, n: int) -> ca.Function:
    return model_.point.map(f"{model_.point.name()}_map{n}", "serial", n, [2], [])


@lru_cache(maxsize=256)
def _signed_mapped(model_: Model, n: int) -> ca.Function:
    return model_.signed_point.map(f"{model_.signed_point.name()}_map{n}", "serial", n, [2], [])


def _symbols() -> tuple[ca.SX, ca.SX, ca.SX, dict[str, ca.SX]]:
    state = ca.SX.sym("state", len(STATE))
    jerk = ca.SX.sym("jerk", len(JERK))
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    named = {name: state[i] for i, name in enumerate(STATE)}
    named.update({name: jerk[i] for i, name in enumerate(JERK)})
    named.update({name: robot[i] for i, name in enumerate(ROBOT_PARAMETERS)})
    return state, jerk, robot, named


@cache
def model(friction: str = "paper", exact_sign: bool = False, terms: Terms = NO_TERMS) -> Model:
    """The model's functions for a friction argument (built once per argument and sign).

    Parameters
    ----------
    friction : str
        ``"paper"``: ``f_f = F_c sgn(ẏ cos θ)`` (the scan's argument); ``"joint"``:
        ``f_f = F_c sgn(l̇)``, ``l̇ = ẋ sin θ + ẏ cos θ``; ``"none"``: ``f_f = 0``.
    exact_sign : bool
        Use ``sgn`` instead of ``tanh(v / ε)``. The exact sign has no useful derivative, so the
        torque-change rate then omits the friction switches (docs/model.md §3); gradient-based solvers
        need the smooth one.
    terms : Terms
        The problem's own cost rate (the output ``custom_rate``) and path constraints (rows
        after :data:`CONSTRAINTS`), evaluated on the model's symbols.

    Returns
    -------
    Model
    """
    check_choice("friction", friction, FRICTION_MODELS)
    if not isinstance(terms, Terms):
        raise ValueError(f"terms = {terms!r} is not allowed: pass an ocp.terms.Terms")
    state, jerk, robot, s = _symbols()
    if friction == "none":
        def smooth_or_exact(velocity: ca.SX) -> ca.SX:
            return ca.SX(0)
    elif exact_sign:
        def smooth_or_exact(velocity: ca.SX) -> ca.SX:
            return ca.sign(velocity)
    else:
        def smooth_or_exact(velocity: ca.SX) -> ca.SX:
            return ca.tanh(velocity / s["friction_smoothing"])
    name = f"biped_{friction}_{'sgn' if exact_sign else 'tanh'}"
    point = ca.Function(name, [state, jerk, robot],
                        _with_terms(_outputs(state, s, friction, smooth_or_exact), s, terms),
                        ["state", "jerk", "robot"], list(OUTPUTS))
    given = ca.SX.sym("friction_sign")
    signed = ca.Function(f"biped_{friction}_signed", [state, jerk, robot, given],
                         _with_terms(_outputs(state, s, friction, lambda velocity: given), s,
                                     terms),
                         ["state", "jerk", "robot", "friction_sign"], list(OUTPUTS))
    return Model(friction=friction, exact_sign=exact_sign, point=point, signed_point=signed,
                 terms=terms)


def _term(kind: str, name: str, function: Callable[..., Any], q: dict[str, ca.SX]) -> ca.SX:
    """One user expression on the symbols ``q``, checked to be a scalar CasADi expression."""
    try:
        value = function(q)
    except KeyError as error:
        raise ValueError(f"{kind} {name!r} reads {error}, which is not a name of the model: use "
                         f"{sorted(q)}") from None
    except Exception as error:     # the user's code: say whose it is
        raise ValueError(f"{kind} {name!r} failed on the model's symbols: "
                         f"{type(error).__name__}: {error}") from error
    if isinstance(value, (int, float)):
        value = ca.SX(value)
    if not isinstance(value, (ca.SX, ca.MX, ca.DM)) or value.numel() != 1:
        raise ValueError(f"{kind} {name!r} returned {value!r:.60}: expected one CasADi "
                         f"expression (a scalar) of q")
    return ca.SX(value) if isinstance(value, ca.DM) else value


def _with_terms(outputs: list[ca.SX], s: dict[str, ca.SX], terms: Terms) -> list[ca.SX]:
    """:data:`OUTPUTS` with the problem's own cost rate and constraint rows (:mod:`ocp.terms`)."""
    q = {**s, **{name: value for name, value in zip(OUTPUTS, outputs) if name != "constraints"}}
    rate = (ca.SX(0) if terms.cost is None
            else _term("Integrand", terms.cost.name, terms.cost.rate, q))
    rows = [_term("PathConstraint", c.name, c.function, q) for c in terms.constraints]
    outputs = list(outputs)
    outputs[OUTPUTS.index("constraints")] = ca.vertcat(outputs[OUTPUTS.index("constraints")],
                                                       *rows)
    return outputs + [rate]


def _outputs(state: ca.SX, s: dict[str, ca.SX], friction: str,
             sign_of: Callable[[ca.SX], ca.SX]) -> list[ca.SX]:
    """The expressions of :data:`OUTPUTS`, the friction sign ``sign_of(v)`` of the friction
    velocity ``v`` (``tanh``, ``sgn`` or a given symbol): the one place the equations of
    docs/model.md §2-3 are written."""
    x, y, xd, yd, xdd, ydd = (s[name] for name in STATE)
    m, g = s["mass"], s["gravity"]
    normal_acceleration = ydd + g
    leg_length = ca.sqrt(x**2 + y**2)
    sin_theta, cos_theta = x / leg_length, y / leg_length
    joint_velocity = xd * sin_theta + yd * cos_theta          # l̇ [m/s]
    if friction == "paper":
        friction_velocity = yd * cos_theta
    elif friction == "joint":
        friction_velocity = joint_velocity
    else:
        friction_velocity = ca.SX(0)
    if friction == "none":
        friction_force = ca.SX(0)
    else:
        friction_force = s["friction_force"] * sign_of(friction_velocity)

    # Paper eq. (1), (2), (14); eq. (1) rewritten as m (y ẍ − x (ÿ + g)).
    ankle_torque = m * (y * xdd - x * normal_acceleration)
    prismatic_force = m * (sin_theta * xdd + cos_theta * ydd + g * cos_theta) + friction_force
    prismatic_torque = prismatic_force * s["pinion_radius"]
    zmp = -ankle_torque / (m * normal_acceleration)

    energy_rate = 0.5 * (ankle_torque**2 + prismatic_torque**2)
    state_rate = ca.vertcat(xd, yd, xdd, ydd, s["xddd"], s["yddd"])
    torques = ca.vertcat(ankle_torque, prismatic_torque)
    torque_rates = ca.jtimes(torques, state, state_rate)
    torque_change_rate = 0.5 * ca.sumsqr(torque_rates)

    moment = x * normal_acceleration - y * xdd                 # = x_zmp (ÿ + g)
    limit = s["zmp_limit"] * normal_acceleration
    ankle_fraction = ankle_torque / s["ankle_torque_max"]              # 0 for an unlimited ankle
    prismatic_fraction = prismatic_torque / s["prismatic_torque_max"]
    constraints = ca.vertcat(
        moment - limit,
        -moment - limit,
        s["contact_margin"] * g - normal_acceleration,
        leg_length - s["leg_length_max"],
        s["height_min"] - y,
        ankle_fraction - 1,
        -ankle_fraction - 1,
        prismatic_fraction - 1,
        -prismatic_fraction - 1,
    )
    return [ankle_torque, prismatic_force, prismatic_torque, friction_force, joint_velocity,
            leg_length, zmp, normal_acceleration, energy_rate, torque_change_rate, constraints,
            friction_velocity]


def friction_acts(robot: Robot) -> bool:
    """Whether ``robot``'s joint has friction: a friction law other than ``"none"`` and
    ``friction_force > 0``."""
    return robot.friction != "none" and robot.friction_force != 0


def imposed_constraints(robot: Robot) -> tuple[str, ...]:
    """The path constraints that can bind for ``robot``: all of :data:`CONSTRAINTS` but the
    torque limits that are ``inf`` (always ``−1``). The collocation imposes these rows only, so
    a robot without limits (the paper's) gives the NLP of the paper's constraints alone."""
    unlimited = {"ankle_torque": robot.ankle_torque_max, "prismatic_torque":
                 robot.prismatic_torque_max}
    return tuple(name for name in CONSTRAINTS
                 if not any(name.startswith(key) and np.isinf(limit)
                            for key, limit in unlimited.items()))


def for_robot(robot: Robot, exact_sign: bool = False, terms: Terms = NO_TERMS) -> Model:
    """The cached :class:`Model` for ``robot.friction`` (and the problem's own ``terms``)."""
    return model(robot.friction, exact_sign, terms)
