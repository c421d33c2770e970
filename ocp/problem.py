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
from .parameters import (COSTS, FRICTION_SIGNS, Robot, Step, check_problem, cost_weights,
                         problem_settings)

FrictionSign = Literal["smooth", "exact"]
"""How the Coulomb friction's sign is treated (:data:`ocp.parameters.FRICTION_SIGNS`)."""

PROBLEM_KEYWORDS = ("cost", "height", "periodic_vertical_velocity", "friction_sign")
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
    cost : {"energy", "torque_change"}
        Minimize ``J_CE`` or ``J_TC`` (both are reported either way).
    height : float or None
        ``y ≡ height`` [m], in ``[height_min, leg reach]`` (the paper's constant-height walks);
        ``None``: free.
    periodic_vertical_velocity : bool
        Impose ``ẏ(0) = ẏ(T)`` (docs/model.md §8; ``False`` in the paper's problem).
    friction_sign : {"smooth", "exact"}
        ``"smooth"``: ``tanh(v / ε)``; ``"exact"``: phases of constant sign, ``f_f = ±F_c``
        (docs/model.md §10; in the GA, ``sgn`` in ``J_CE``).

    Raises
    ------
    ValueError
        On construction, naming the field, its value and what is allowed.
    """

    robot: Robot
    step: Step
    cost: str = "energy"
    height: float | None = None
    periodic_vertical_velocity: bool = False
    friction_sign: FrictionSign = "smooth"

    def __post_init__(self) -> None:
        check_problem(self.step, self.robot, self.cost, self.height)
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
        return (self.friction_sign == "exact" and self.robot.friction != "none"
                and self.robot.friction_force != 0)

    @property
    def weights(self) -> tuple[float, float]:
        """``(w_CE, w_TC)`` of the objective ``w_CE J_CE + w_TC J_TC``."""
        return cost_weights(self.cost)


__all__ = ["COSTS", "PROBLEM_KEYWORDS", "FrictionSign", "Problem"]
