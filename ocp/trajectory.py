"""The trajectory interface shared by :class:`ocp.Solution` and ``ga.Result``.

A trajectory of one step has ``states_at(t) -> (state, jerk)``, its ``.step`` and its ``.robot``.
:func:`ocp.solve` (as an initial guess), :func:`ocp.simulate` (as the reference) and
:func:`ocp.independent_quadrature` read any such object exactly, through the helpers here.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .checks import check_real
from .model import STATE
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

    step: Step
    robot: Robot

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


def robot_of(trajectory: Any, robot: Robot | None) -> Robot:
    """``robot``, or by default ``trajectory.robot``; a ``ValueError`` if neither is a Robot."""
    robot = getattr(trajectory, "robot", None) if robot is None else robot
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r} is not allowed: pass an ocp.Robot (or a trajectory "
                         f"with a .robot)")
    return robot
