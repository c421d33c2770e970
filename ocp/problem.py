"""``ocp.Problem``: everything that defines one step's optimal-control problem, validated once.

A problem is the robot, the step, the cost, the height, the periodicity and how the friction's
sign is treated (docs/model.md §3, §8-§10); how it is solved (the mesh, Ipopt, a GA's settings)
is not part of it. Both methods take the same :class:`Problem`: ``ocp.solve(problem)`` and
``ga.optimize(problem)``.

>>> import ocp
>>> problem = ocp.Problem.paper(cost="torque_change")
>>> consistent = ocp.Problem.consistent()              # data/consistent.toml
>>> low = problem.replace(height=0.1)                  # validated again
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from .checks import check_choice, check_flag
from .model import CONSTRAINTS, friction_acts, model
from .parameters import (COSTS, FRICTION_SIGNS, Robot, Step, check_problem, cost_weights,
                         problem_settings)
from .terms import Integrand, PathConstraint, Terms

FrictionSign = Literal["smooth", "exact"]
"""How the Coulomb friction's sign is treated (:data:`ocp.parameters.FRICTION_SIGNS`)."""

FRICTION_ARGUMENTS = {"paper": "ydot cos(theta)", "joint": "ldot"}
"""The friction velocity ``v`` of each friction argument, as :func:`friction_law` names it."""


def friction_law(robot: Robot, friction_sign: str) -> str:
    """The friction law of a robot and a sign treatment, in words.

    Parameters
    ----------
    robot : Robot
        Its ``friction``, ``friction_force`` ``F_c`` [N] and ``friction_smoothing`` ``ε`` [m/s].
    friction_sign : {"smooth", "exact"}
        How the sign is treated.

    Returns
    -------
    str
        ``"no friction"``; ``"Coulomb, smoothed: F_c tanh(v / eps), F_c = 12 N, eps = 0.001 m/s,
        v = ydot cos(theta)"``; or ``"Coulomb with stiction: F_c sgn(v) while sliding, at rest
        any friction within +-F_c (stick phases where it holds the leg's load, else at its bound
        against the load), F_c = 12 N, v = ldot"``.
    """
    check_choice("friction_sign", friction_sign, FRICTION_SIGNS)
    if not friction_acts(robot):
        return "no friction"
    velocity = FRICTION_ARGUMENTS[robot.friction]
    if friction_sign == "smooth":
        return (f"Coulomb, smoothed: F_c tanh(v / eps), F_c = {robot.friction_force:g} N, "
                f"eps = {robot.friction_smoothing:g} m/s, v = {velocity}")
    return (f"Coulomb with stiction: F_c sgn(v) while sliding, at rest any friction within "
            f"+-F_c (stick phases where it holds the leg's load, else at its bound against the "
            f"load), F_c = {robot.friction_force:g} N, v = {velocity}")


PROBLEM_KEYWORDS = ("cost", "height", "periodic_vertical_velocity", "friction_sign",
                    "constraints")
"""The fields of :class:`Problem` besides the robot and the step (the keyword forms
:func:`ocp.solver.solve_with` and :func:`ga.api.optimize_with` send them here)."""


@dataclass(frozen=True)
class Problem:
    """One step's optimal-control problem (docs/model.md §3).

    Parameters
    ----------
    robot : Robot
        The robot; its fields include the friction argument and the actuator limits.
    step : Step
        Step length ``L`` [m] and time ``T`` [s].
    cost : {"energy", "torque_change"}, a weighted cost, or Integrand
        Minimize ``J_CE``, ``J_TC`` (both are reported either way), a
        :func:`ocp.parameters.weighted_cost` of the two, or the user's own
        :class:`ocp.terms.Integrand` (its value is ``Solution.custom_cost``).
    height : float or None
        ``y ≡ height`` [m], in ``[height_min, leg reach]`` (the paper's constant-height walks);
        ``None``: free.
    periodic_vertical_velocity : bool
        Impose ``ẏ(0) = ẏ(T)`` (docs/model.md §8; ``False`` in the paper's problem).
    friction_sign : {"smooth", "exact"}
        ``"smooth"``: ``tanh(v / ε)``; ``"exact"``: phases of constant sign, ``f_f = ±F_c``
        (docs/model.md §10; in the GA, ``sgn`` in ``J_CE``).
    constraints : tuple of PathConstraint
        The user's own path constraints ``g(q) <= 0`` (:mod:`ocp.terms`), imposed and checked
        with the model's.

    Raises
    ------
    ValueError
        On construction, naming the field, its value and what is allowed.
    """

    robot: Robot
    step: Step
    cost: str | Integrand = "energy"
    height: float | None = None
    periodic_vertical_velocity: bool = False
    friction_sign: FrictionSign = "smooth"
    constraints: tuple[PathConstraint, ...] = ()

    def __post_init__(self) -> None:
        custom = isinstance(self.cost, Integrand)
        check_problem(self.step, self.robot, "energy" if custom else self.cost, self.height)
        if (not isinstance(self.constraints, (tuple, list))
                or not all(isinstance(c, PathConstraint) for c in self.constraints)):
            raise ValueError(f"constraints = {self.constraints!r:.80} is not allowed: a tuple of "
                             f"ocp.terms.PathConstraint")
        object.__setattr__(self, "constraints", tuple(self.constraints))
        names = [c.name for c in self.constraints]
        if len(set(names)) != len(names):
            raise ValueError(f"constraints are named {names}: each name once")
        taken = sorted(set(names) & set(CONSTRAINTS + ("friction_direction",)))
        if taken:
            raise ValueError(f"constraints named {taken} are not allowed: the model's own "
                             f"constraints and friction_direction have those names")
        if self.terms:
            model(self.robot.friction, False, self.terms)   # the user's expressions, checked
        if self.height is not None:
            object.__setattr__(self, "height", float(self.height))
        object.__setattr__(self, "periodic_vertical_velocity",
                           check_flag("periodic_vertical_velocity",
                                      self.periodic_vertical_velocity))
        check_choice("friction_sign", self.friction_sign, FRICTION_SIGNS)

    @classmethod
    def preset(cls, name: str = "paper", **changes: Any) -> "Problem":
        """The problem of ``data/<name>.toml``: its ``[robot]``, ``[step]`` and ``[problem]``.

        Parameters
        ----------
        name : str
            Preset file stem (``"paper"``, ``"consistent"``).
        **changes
            Fields to set instead (``cost="torque_change"``, ``height=0.1`` ...).

        Returns
        -------
        Problem
        """
        fields = {"robot": Robot.preset(name), "step": Step.preset(name),
                  **problem_settings(name)}
        return cls(**{**fields, **changes})

    @classmethod
    def paper(cls, **changes: Any) -> "Problem":
        """The paper's problem (``data/paper.toml``); keyword arguments override fields."""
        return cls.preset("paper", **changes)

    @classmethod
    def consistent(cls, **changes: Any) -> "Problem":
        """The physically consistent problem (``data/consistent.toml``, docs/model.md §9)."""
        return cls.preset("consistent", **changes)

    def replace(self, **changes: Any) -> "Problem":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def exact(self) -> bool:
        """Exact friction that acts: ``friction_sign == "exact"`` and a friction force."""
        return self.friction_sign == "exact" and friction_acts(self.robot)

    @property
    def friction_law(self) -> str:
        """The friction law of this problem in words (docs/model.md §2, §10): none; Coulomb with
        a smoothed sign; or Coulomb with its exact sign while sliding and stiction within
        ``±F_c`` at rest (docs/model.md §10)."""
        return friction_law(self.robot, self.friction_sign)

    @property
    def terms(self) -> Terms:
        """The user's own cost (if the cost is an :class:`Integrand`) and path constraints."""
        return Terms(self.cost if isinstance(self.cost, Integrand) else None, self.constraints)

    @property
    def cost_name(self) -> str:
        """The cost by name: ``"energy"``, ``"torque_change"``, a weighted cost, or the
        :class:`Integrand`'s name."""
        return self.cost.name if isinstance(self.cost, Integrand) else self.cost

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(w_CE, w_TC, w_custom)`` of the objective ``w_CE J_CE + w_TC J_TC + w_custom J_custom``."""
        if isinstance(self.cost, Integrand):
            return 0.0, 0.0, 1.0
        return (*cost_weights(self.cost), 0.0)


class HoldsProblem:
    """What holds the :class:`Problem` it is about in its ``problem`` (a solution, a GA result,
    one solve's shape): its robot, step, cost by name, height and periodicity read it."""

    problem: Problem

    @property
    def robot(self) -> Robot:
        """The robot (:attr:`problem`'s)."""
        return self.problem.robot

    @property
    def step(self) -> Step:
        """The step (:attr:`problem`'s)."""
        return self.problem.step

    @property
    def cost(self) -> str:
        """The minimized cost by name: ``"energy"``, ``"torque_change"``, a
        :func:`ocp.parameters.weighted_cost`, or the name of the problem's own
        :class:`ocp.terms.Integrand` (:attr:`Problem.cost_name`)."""
        return self.problem.cost_name

    @property
    def height(self) -> float | None:
        """The fixed height [m] of a constant-height run, else ``None``."""
        return self.problem.height

    @property
    def periodic_vertical_velocity(self) -> bool:
        """Whether ``ẏ(0) = ẏ(T)`` is imposed (``y(t)`` the GA's quartic instead of the
        paper's cubic, docs/model.md §4)."""
        return self.problem.periodic_vertical_velocity


__all__ = ["COSTS", "FRICTION_ARGUMENTS", "PROBLEM_KEYWORDS", "FrictionSign", "HoldsProblem",
           "Problem", "friction_law"]
