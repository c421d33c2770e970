"""What friction at rest is worth to a walk: the same walk priced with no friction where the
joint rests (docs/model.md §10).

With exact friction a sliding phase keeps its friction at ``σ_p F_c`` also where the joint is at
rest (stiction at its bound against the load), a stick phase its solved friction within ``±F_c``;
on the consistent optimum the joint rests most of the step while the friction carries most of
the leg's load. :func:`resting_share` prices the same samples with
``f_f = 0`` wherever ``|v| <= rest_speed``: the ratio says how much of ``J_CE`` the friction at
rest saves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import check_real
from .model import for_robot
from .solution import Solution

REST_SPEED = 1e-6
"""``|v|`` [m/s] of the friction velocity at or below which the joint counts as at rest."""


@dataclass(frozen=True)
class RestingShare:
    """``J_CE`` of a walk with and without friction at rest.

    Attributes
    ----------
    energy : float
        ``J_CE`` [N² m² s] of the walk as solved, by its collocation quadrature.
    energy_without_rest_friction : float
        ``J_CE`` [N² m² s] of the same samples with ``f_f = 0`` where ``|v| <= rest_speed``.
    rest_fraction : float
        Share of the quadrature's weight (of the step time) at rest, in ``[0, 1]``.
    rest_speed : float
        The threshold [m/s].
    """

    energy: float
    energy_without_rest_friction: float
    rest_fraction: float
    rest_speed: float

    @property
    def share(self) -> float:
        """``1 − J_CE / J_CE(no friction at rest)``: the share of the walk's cost without
        friction at rest that the friction at rest saves (0 when the joint never rests; negative
        where the friction at rest works against the motor)."""
        if self.energy_without_rest_friction == 0:
            return 0.0
        return 1.0 - self.energy / self.energy_without_rest_friction


def resting_share(solution: Solution, rest_speed: float = REST_SPEED) -> RestingShare:
    """Price ``solution`` with and without friction at rest on its own quadrature.

    Parameters
    ----------
    solution : Solution
        A collocation solution (smooth or exact friction).
    rest_speed : float
        ``|v|`` [m/s] at or below which a quadrature point counts as at rest, ``>= 0``.

    Returns
    -------
    RestingShare
        With ``rest_speed = 0`` and no point exactly at rest, both energies are the solution's
        ``J_CE`` to round-off.

    Raises
    ------
    ValueError
        ``rest_speed`` negative or not a number.
    """
    rest_speed = check_real("rest_speed", rest_speed, 0.0, unit="m/s")
    coefficients = solution.transcription.collocation
    mesh = solution.mesh_times
    times = mesh[:-1, None] + np.diff(mesh)[:, None] * coefficients.tau[None, 1:]   # (N, d)
    state, jerk = solution.states_at(times.ravel())
    robot = solution.robot
    model = for_robot(robot)
    phase_signs = solution.friction_sign_at(times.ravel())       # None: the smooth sign
    as_solved = model.evaluate(state, jerk, robot, phase_signs)
    velocity = as_solved["friction_velocity"]
    signs = (np.tanh(velocity / robot.friction_smoothing) if phase_signs is None
             else phase_signs)
    resting = np.abs(velocity) <= rest_speed
    weights = (np.diff(mesh)[:, None] * coefficients.weights[None, :]).ravel()
    priced = as_solved["energy_rate"] @ weights
    without = model.evaluate(state, jerk, robot, np.where(resting, 0.0, signs))["energy_rate"]
    return RestingShare(float(priced), float(without @ weights),
                        float(weights[resting].sum() / weights.sum()), rest_speed)


__all__ = ["REST_SPEED", "RestingShare", "resting_share"]
