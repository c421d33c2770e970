"""A walk's costs as the integrals of its own trajectory (docs/model.md §5).

``J_CE`` and ``J_TC`` of a collocation solution come from the collocation's quadrature, those
of a GA result from the GA's; :func:`walk_integrals` integrates the walk itself, finely and with
its own friction law, so that a reported ``J`` can be checked against the walk it reports.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .checks import check_int
from .model import for_robot
from .trajectory import has_states, outputs_at, robot_of

WALK_POINTS = 64
"""Gauss-Legendre points per piece of :func:`walk_integrals`."""

WALK_PIECES = 400
"""Equal pieces of the step for a trajectory without a mesh (a GA result)."""

INTEGRAL_TOLERANCE = 1e-4
"""A reported ``J`` agrees with its walk's integral to this relative difference."""


def walk_integrals(trajectory: Any, points: int = WALK_POINTS) -> tuple[float, float]:
    """``J_CE`` and ``J_TC`` of a walk as the integrals of its own trajectory, by Gauss-Legendre
    quadrature of ``points`` points on each mesh interval (a trajectory with ``mesh_times``, an
    :class:`ocp.Solution`, whose exact friction switches fall on mesh nodes) or on
    :data:`WALK_PIECES` equal pieces (any other trajectory with ``states_at``, such as a GA
    result).

    Each walk is integrated with its own friction law: a Solution's exact-friction phases
    (``friction_sign_at``), a GA result's ``sgn`` in ``J_CE`` when it has ``exact_sign``, the
    model's ``tanh(v / ε)`` otherwise.

    Returns
    -------
    energy : float
        ``½ ∫ (τ² + τ_f²) dt`` [N² m² s].
    torque_change : float
        ``½ ∫ (τ̇² + τ̇_f²) dt`` [N² m² / s].
    """
    points = check_int("points", points, 2, 1000)
    robot = robot_of(trajectory, None)
    if not has_states(trajectory):
        raise ValueError(f"trajectory = {type(trajectory).__name__}: pass an object with "
                         f"states_at(t) and .step")
    mesh = getattr(trajectory, "mesh_times", None)
    nodes = (np.asarray(mesh, dtype=float) if mesh is not None
             else np.linspace(0.0, trajectory.step.duration, WALK_PIECES + 1))
    roots, weights = np.polynomial.legendre.leggauss(points)
    half = np.diff(nodes)[:, None] / 2
    t = ((nodes[:-1, None] + nodes[1:, None]) / 2 + half * roots).ravel()
    w = (half * weights).ravel()
    state, jerk, rates = outputs_at(trajectory, t)
    torque_change_rate = rates["torque_change_rate"]
    if getattr(trajectory, "exact_sign", False) is True:   # the GA's J_TC keeps the smooth sign
        torque_change_rate = for_robot(robot).evaluate(state, jerk, robot,
                                                       None)["torque_change_rate"]
    return float(w @ rates["energy_rate"]), float(w @ torque_change_rate)


def integral_gap(trajectory: Any, points: int = WALK_POINTS) -> dict[str, float]:
    """The relative difference of a walk's reported ``energy`` and ``torque_change`` from the
    integrals of its own trajectory (:func:`walk_integrals`): ``reported / integral − 1`` by
    name (0 where both are 0, ``inf`` where only the integral is)."""
    energy, torque_change = walk_integrals(trajectory, points)
    return {name: relative_gap(float(getattr(trajectory, name)), integral)
            for name, integral in (("energy", energy), ("torque_change", torque_change))}


def relative_gap(reported: float, integral: float) -> float:
    """``reported / integral − 1``, 0 where both are 0, ``inf`` where only the integral is."""
    if integral == 0:
        return 0.0 if reported == 0 else math.inf
    return reported / integral - 1.0


GAP_NAMES = ("energy", "torque_change")
"""The order of a gap array (:attr:`ocp.Solution.integral_gap`)."""


def integral_failures(gaps: Any) -> dict[str, float]:
    """The gaps above :data:`INTEGRAL_TOLERANCE`, by name, of a mapping of
    :func:`integral_gap` or an array in the order of :data:`GAP_NAMES` (``None``: none)."""
    if gaps is None:
        return {}
    pairs = gaps.items() if isinstance(gaps, dict) else zip(GAP_NAMES, np.asarray(gaps))
    return {name: float(gap) for name, gap in pairs if not abs(gap) <= INTEGRAL_TOLERANCE}


__all__ = ["GAP_NAMES", "INTEGRAL_TOLERANCE", "WALK_PIECES", "WALK_POINTS", "integral_failures", "integral_gap",
           "relative_gap", "walk_integrals"]
