"""The trajectory interface shared by :class:`ocp.Solution` and ``ga.Result``.

A trajectory of one step has ``states_at(t) -> (state, jerk)``, its ``.step`` and its ``.robot``.
:func:`ocp.solve` (as an initial guess), :func:`ocp.simulate` (as the reference) and
:func:`ocp.accuracy.independent_quadrature` read any such object exactly, through the helpers here.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .checks import check_real
from .model import STATE, for_robot
from .parameters import Robot, Step


@runtime_checkable
class Trajectory(Protocol):
    """What ocp reads of a trajectory.

    Attributes
    ----------
    step : Step
        The step; the trajectory spans ``[0, step.duration]`` [s].
    robot : Robot
        The robot it was computed for.
    """

    @property
    def step(self) -> Step: ...

    @property
    def robot(self) -> Robot: ...

    def states_at(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """State and jerk at times ``t``.

        Parameters
        ----------
        t : array_like, shape (K,)
            Times in ``[0, step.duration]`` [s].

        Returns
        -------
        state : ndarray, shape (6, K)
            ``x, y`` [m], ``xd, yd`` [m/s], ``xdd, ydd`` [m/s²] (:data:`ocp.STATE`).
        jerk : ndarray, shape (2, K)
            ``xddd, yddd`` [m/s³].
        """
        ...


def has_states(value: Any) -> bool:
    """Whether ``value`` offers ``states_at`` (the interface, as far as ocp reads it)."""
    return callable(getattr(value, "states_at", None))


def duration_of(trajectory: Any, name: str) -> float:
    """``trajectory.step.duration`` [s], checked positive; ``name`` is the caller's parameter."""
    return check_real(f"{name}.step.duration",
                      getattr(getattr(trajectory, "step", None), "duration", None), 0.0,
                      low_open=True, unit="s")


def states_of(trajectory: Any, t: np.ndarray, name: str) -> np.ndarray:
    """The state ``(6, K)`` of ``trajectory.states_at(t)``, checked finite and of that shape."""
    state = np.asarray(trajectory.states_at(t)[0], dtype=float)
    if state.shape != (len(STATE), t.size) or not np.all(np.isfinite(state)):
        raise ValueError(f"{name}.states_at(t) returned a state of shape {state.shape}: expected "
                         f"finite values, ({len(STATE)}, {t.size}) for {t.size} times")
    return state


def outputs_at(trajectory: Any, t: npt.ArrayLike
               ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The state ``(6, K)``, the jerk ``(2, K)`` and the model's outputs
    (:data:`ocp.model.OUTPUTS`) of ``trajectory`` at times ``t`` [s], with the trajectory's own
    friction law: its ``friction_sign_at`` where it has one (an exact-friction
    :class:`ocp.Solution`), ``sgn`` of the friction velocity where it has ``exact_sign`` (a GA
    result of exact friction, whose ``J_CE`` uses it), else the model's smooth sign."""
    t = np.asarray(t, dtype=float)
    state, jerk = trajectory.states_at(t)
    sign_at = getattr(trajectory, "friction_sign_at", None)
    robot = trajectory.robot
    model = for_robot(robot)
    values = model.evaluate(state, jerk, robot, sign_at(t) if callable(sign_at) else None)
    if not callable(sign_at) and getattr(trajectory, "exact_sign", False) is True:
        values = model.evaluate(state, jerk, robot, np.sign(values["friction_velocity"]))
    return state, jerk, values


def robot_of(trajectory: Any, robot: Robot | None) -> Robot:
    """``robot``, or by default ``trajectory.robot``; a ``ValueError`` if neither is a Robot."""
    robot = getattr(trajectory, "robot", None) if robot is None else robot
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r} is not allowed: pass an ocp.Robot (or a trajectory "
                         f"with a .robot)")
    return robot


FLIGHT_FRACTION = 0.01
"""Below this fraction of the weight the normal force counts as flight (the foot unloaded)."""

JUMP_TOLERANCE = 1e-3
"""A vertical-velocity jump ``|ẏ(0) − ẏ(T)|`` above this [m/s] is an impact at the step change."""


WALKING_FROUDE = 1.0
"""Largest Froude number ``v² / (g l_max)`` of a walk, ``v = L / T`` the step's mean speed: above
it a leg's vault would need the ground to pull (docs/model.md §8, the speed loophole)."""


def loopholes(trajectory: Any, samples: int = 2001) -> tuple[str, ...]:
    """The loopholes of the paper's problem a trajectory uses, in words (docs/model.md §8).

    Parameters
    ----------
    trajectory : object with ``sample(n)`` and ``.robot``
        An :class:`ocp.Solution` or a ``ga.Result``.
    samples : int
        Equally spaced samples of the check.

    Returns
    -------
    tuple of str
        Empty for a walk that neither flies (normal force below :data:`FLIGHT_FRACTION` of the
        weight), nor jumps in vertical velocity at the step change (above
        :data:`JUMP_TOLERANCE`), nor steps faster than a leg can walk (Froude number above
        :data:`WALKING_FROUDE`); else one sentence per loophole, with its size.
    """
    values = trajectory.sample(samples)
    gravity = trajectory.robot.gravity
    speed = trajectory.step.length / trajectory.step.duration
    fastest = float(np.sqrt(WALKING_FROUDE * gravity * trajectory.robot.leg_length_max))
    flight = float(np.mean(values["ydd"] + gravity <= FLIGHT_FRACTION * gravity))
    jump = float(values["yd"][0] - values["yd"][-1])
    words = []
    if flight > 0:
        words.append(f"flies {100 * flight:.1f} % of the step (normal force below "
                     f"{100 * FLIGHT_FRACTION:g} % of the weight)")
    if abs(jump) > JUMP_TOLERANCE:
        words.append(f"jumps {jump:+.3g} m/s in vertical velocity at the step change, unpriced")
    if speed > fastest:
        words.append(f"steps at {speed:.3g} m/s, faster than a {trajectory.robot.leg_length_max:g} m "
                     f"leg walks ({fastest:.3g} m/s, Froude number 1), its impacts unpriced")
    return tuple(words)
