"""A user's own cost and path constraints, written as CasADi expressions of the model's outputs.

Both are functions of one mapping ``q`` of CasADi symbols by name: the state (``x, y, xd, yd,
xdd, ydd``), the jerk (``xddd, yddd``), the robot's parameters (``mass``, ``gravity``,
``friction_force`` ... of :data:`ocp.parameters.ROBOT_PARAMETERS`) and the model's outputs
(``ankle_torque``, ``prismatic_force``, ``prismatic_torque``, ``friction_force``, ``zmp``,
``normal_acceleration``, ``energy_rate``, ``torque_change_rate`` ... of
:data:`ocp.model.OUTPUTS`). The model evaluates them once into its CasADi functions
(docs/model.md §3), so the collocation and the GA's kernel integrate and impose the same
expression.

>>> import ocp
>>> from ocp.terms import Integrand, PathConstraint
>>> mixed = Integrand("ce_plus_tc", lambda q: q["energy_rate"] + 0.01 * q["torque_change_rate"])
>>> cap = PathConstraint("normal_force_rate", lambda q: (q["mass"] * q["yddd"]) ** 2 - 40.0**2)
>>> problem = ocp.Problem.paper(cost=mixed, constraints=(cap,))

A function is compared by identity: pass the same function object to reuse what was built for
it. To send a problem to worker processes, define the functions at module level (a lambda does
not pickle).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

Expression = Callable[[Mapping[str, Any]], Any]
"""``f(q) -> casadi.SX`` (a scalar) of the named symbols ``q``."""


def _check_name(owner: str, name: Any, reserved: tuple[str, ...]) -> None:
    if not isinstance(name, str) or not name.isidentifier() or name in reserved:
        raise ValueError(f"{owner}.name = {name!r} is not allowed: a Python identifier other "
                         f"than {reserved}")


@dataclass(frozen=True)
class Integrand:
    """A cost ``J = ∫_0^T L(q(t)) dt`` of the user's rate ``L``.

    Parameters
    ----------
    name : str
        The cost's name (an identifier other than ``"energy"`` and ``"torque_change"``): it is
        ``Solution.cost`` and ``Result.cost``, and what a results file stores.
    rate : callable
        ``rate(q) -> casadi.SX``, a scalar [cost units / s].
    """

    name: str
    rate: Expression

    def __post_init__(self) -> None:
        _check_name("Integrand", self.name, ("energy", "torque_change"))
        if not callable(self.rate):
            raise ValueError(f"Integrand.rate = {self.rate!r} is not allowed: a function "
                             f"q -> casadi.SX")


@dataclass(frozen=True)
class PathConstraint:
    """A path constraint ``g(q(t)) <= 0``, imposed wherever the model's own are.

    Parameters
    ----------
    name : str
        Its name, as it appears in ``Solution.violations``: an identifier other than the model's
        constraint names and ``friction_direction`` (:class:`ocp.Problem` refuses those).
    function : callable
        ``function(q) -> casadi.SX``, a scalar ``g`` in the user's unit (scale it to order 1:
        the dense check accepts ``g`` up to ``ocp.solution.DENSE_TOLERANCE``).
    """

    name: str
    function: Expression

    def __post_init__(self) -> None:
        _check_name("PathConstraint", self.name, ())
        if not callable(self.function):
            raise ValueError(f"PathConstraint.function = {self.function!r} is not allowed: a "
                             f"function q -> casadi.SX")


@dataclass(frozen=True)
class Terms:
    """A problem's own cost (or ``None``) and its extra path constraints: part of the key of
    every CasADi function built for the problem (:func:`ocp.model.model`)."""

    cost: Integrand | None = None
    constraints: tuple[PathConstraint, ...] = ()

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """The names of :attr:`constraints`, in order."""
        return tuple(constraint.name for constraint in self.constraints)

    def __bool__(self) -> bool:
        return self.cost is not None or bool(self.constraints)


NO_TERMS = Terms()
"""The paper's and the consistent problem's: no user cost, no extra constraint."""

__all__ = ["NO_TERMS", "Expression", "Integrand", "PathConstraint", "Terms"]
