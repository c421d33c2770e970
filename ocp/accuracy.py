"""How accurate is a collocation solution: error per interval, dense constraint check, refinement.

The dynamics of this transcription are a chain of integrators driven by a jerk that is constant
per interval, so for ``degree >= 3`` the collocation polynomials solve them exactly: a residual
or a re-integration of the controls would report zero. What the mesh does limit is how well the
piecewise-constant jerk represents the optimal one. The error estimate is therefore a mesh
comparison (as in Richardson extrapolation and in dymos' higher-order grid check): the problem is
re-solved on the bisected mesh, warm-started, and per interval the largest difference of the
mechanical state ``x, y, ẋ, ẏ`` is taken, relative to each state's scale. Refinement splits the
intervals whose estimate exceeds the tolerance and solves again, until the tolerance holds.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .checks import check_int, check_real
from .collocation import split_intervals
from .model import STATE, for_robot
from .parameters import Robot
from .solution import Solution
from .trajectory import has_states, robot_of
from .mesh import MAX_INTERVALS
from .mesh_repair import resolve_on_mesh

MECHANICAL_STATE = ("x", "y", "xd", "yd")
"""The state whose error is estimated (the accelerations are the transcription's, not the robot's)."""


RICHARDSON_FACTOR = 4.0 / 3.0
"""``2^p / (2^p − 1)`` for the lowest order ``p = 2`` of a piecewise-constant control: the
difference to the bisected mesh times this factor bounds the error asymptotically."""

IPOPT_TOLERANCE = 1e-10
"""Ipopt ``tol`` of the re-solves: below the error being estimated."""


def independent_quadrature(trajectory: Any, n: int = 20001, robot: Robot | None = None
                           ) -> tuple[float, float]:
    """``J_CE`` and ``J_TC`` of any trajectory by the trapezoidal rule on ``n`` equally spaced times.

    Independent of the collocation quadrature (and of the GA's), it checks either: the rates
    ``½ (τ² + τ_f²)`` and ``½ (τ̇² + τ̇_f²)`` of the model on dense samples, with the smooth
    friction sign, or the trajectory's own (``friction_sign_at(t)``, exact friction).

    Parameters
    ----------
    trajectory : Solution, or object with ``states_at(t)`` and ``.step``, or with ``sample(n)``
        An object with ``states_at`` gives the state and the jerk exactly at the ``n`` times of
        ``[0, step.duration]``. One with only ``sample(n)`` gives the state at its sample times;
        the jerk is then the numerical derivative (``numpy.gradient``) of the accelerations.
    n : int
        Number of times, ends included (at least 2).
    robot : Robot, optional
        Default ``trajectory.robot``.

    Returns
    -------
    energy : float
        ``J_CE = ½ ∫ (τ² + τ_f²) dt`` [N² m² s].
    torque_change : float
        ``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt`` [N² m² / s].
    """
    n = check_int("n", n, 2)
    robot = robot_of(trajectory, robot)
    if has_states(trajectory):
        t = np.linspace(0.0, trajectory.step.duration, n)
        state, jerk = (np.asarray(value, dtype=float) for value in trajectory.states_at(t))
    elif callable(getattr(trajectory, "sample", None)):
        samples = trajectory.sample(n)
        t = np.asarray(samples["t"], dtype=float)
        state = np.stack([np.asarray(samples[name], dtype=float) for name in STATE])
        jerk = np.gradient(state[[STATE.index("xdd"), STATE.index("ydd")]], t, axis=1)
    else:
        raise ValueError(f"trajectory = {type(trajectory).__name__}: pass an object with "
                         f"states_at(t) and .step, or with sample(n)")
    sign_at = getattr(trajectory, "friction_sign_at", None)
    signs = sign_at(t) if callable(sign_at) else None
    rates = for_robot(robot).evaluate(state, jerk, robot, signs)
    return (float(np.trapezoid(rates["energy_rate"], t)),
            float(np.trapezoid(rates["torque_change_rate"], t)))


def state_scale(solution: Solution) -> np.ndarray:
    """Scale of each mechanical state: ``max(|s|)`` over the step, at least ``L`` or ``L / T``.

    Returns
    -------
    ndarray, shape (4,)
        Scales of ``x, y`` [m] and ``ẋ, ẏ`` [m/s] (:data:`MECHANICAL_STATE`).
    """
    samples = solution.sample(2001)
    length, duration = solution.step.length, solution.step.duration
    floors = {"x": length, "y": length, "xd": length / duration, "yd": length / duration}
    return np.array([max(np.max(np.abs(samples[name])), floors[name])
                     for name in MECHANICAL_STATE])


def _check_solution(solution: object) -> None:
    if not isinstance(solution, Solution):
        raise ValueError(f"solution = {type(solution).__name__}: pass an ocp.Solution")


@dataclass(frozen=True, eq=False)
class ErrorEstimate:
    """Estimated error of a solution, per mesh interval.

    Attributes
    ----------
    interval_error : ndarray, shape (N,)
        Largest relative difference of ``x, y, ẋ, ẏ`` on the interval between the solution and
        its re-solve on the bisected mesh.
    scale : ndarray, shape (4,)
        The state scales used [m, m, m/s, m/s].
    reference : Solution
        The re-solve on the bisected mesh.
    """

    interval_error: np.ndarray
    scale: np.ndarray
    reference: Solution = field(repr=False)

    @property
    def max_error(self) -> float:
        """Largest :attr:`interval_error` (relative, dimensionless)."""
        return float(np.max(self.interval_error))


def estimate_error(solution: Solution, points_per_interval: int = 21) -> ErrorEstimate:
    """Per-interval state error of a solution, by a re-solve on the bisected mesh.

    Parameters
    ----------
    solution : Solution
        A converged solution, solved with Ipopt's ``tol`` at most :data:`IPOPT_TOLERANCE`
        (``ipopt_options={"tol": 1e-10}``): a looser solve leaves an optimization error that the
        estimate would count as discretization error.
    points_per_interval : int
        Comparison points per interval (ends included), at least 2.

    Returns
    -------
    ErrorEstimate
        The relative error per interval, the scales and the bisected re-solve.
    """
    _check_solution(solution)
    check_int("points_per_interval", points_per_interval, 2)
    bisected = split_intervals(solution.transcription.mesh, np.ones(solution.intervals, bool))
    reference = resolve_on_mesh(solution, bisected, ipopt_tolerance=IPOPT_TOLERANCE)
    times = solution.interval_times(points_per_interval)
    rows = [STATE.index(name) for name in MECHANICAL_STATE]
    coarse, _ = solution.states_at(times.ravel())
    fine, _ = reference.states_at(times.ravel())
    scale = state_scale(reference)
    # Richardson: with an error of order p >= 2, |s_N - s*| <= |s_N - s_2N| 2^p / (2^p - 1) <= 4/3 ...
    difference = RICHARDSON_FACTOR * np.abs(coarse[rows] - fine[rows]) / scale[:, None]
    per_interval = difference.reshape(len(rows), *times.shape).max(axis=(0, 2))
    return ErrorEstimate(per_interval, scale, reference)


def constraint_violation(solution: Solution, points_per_interval: int = 51) -> np.ndarray:
    """Largest value of each path constraint ``g <= 0`` per interval on a dense grid.

    Parameters
    ----------
    solution : Solution
        The solution to check.
    points_per_interval : int
        Equally spaced check points per interval, ends included (at least 2).

    Returns
    -------
    ndarray, shape (9 + own constraints, N)
        Rows in the order of :data:`ocp.CONSTRAINTS`; a positive entry is a violation between the
        points where the NLP imposed the constraint (units of each constraint).
    """
    _check_solution(solution)
    check_int("points_per_interval", points_per_interval, 2)
    return solution.interval_constraints(points_per_interval)


@dataclass(frozen=True, eq=False)
class MeshRefinement:
    """Result of :func:`refine`, the mesh refinement of a collocation solution.

    (Not the GA's polish of its genes, ``ga.refine_genes``.)

    Attributes
    ----------
    solution : Solution
        The last solution, with ``interval_error`` set.
    converged : bool
        Whether every interval met the tolerance, with the solution and its bisected reference
        both converged in Ipopt (a failed re-solve ends the refinement unconverged); the
        solution's own ``success`` also needs its dense check.
    tolerance : float
        The relative state tolerance.
    history : tuple of (int, float, float)
        ``(intervals, max estimated relative error, J_CE [N² m² s])`` per round.
    """

    solution: Solution
    converged: bool
    tolerance: float
    history: tuple[tuple[int, float, float], ...]


def refine_mesh(solution: Solution, tolerance: float = 1e-6, max_rounds: int = 8,
           max_intervals: int = MAX_INTERVALS // 2) -> MeshRefinement:
    """Refine the mesh until the estimated relative state error is below ``tolerance``.

    Each round estimates the error per interval (:func:`estimate_error`), splits every interval
    whose estimate exceeds the tolerance in two, and re-solves warm-started from the bisected
    reference.

    Parameters
    ----------
    solution : Solution
        The starting solution.
    tolerance : float
        Relative tolerance on ``x, y, ẋ, ẏ``, in (0, 1).
    max_rounds : int
        Most refinement rounds.
    max_intervals : int
        Stop before a mesh would exceed this many intervals, from 1 to ``MAX_INTERVALS // 2``
        (1000): the error estimate of a mesh re-solves it on twice its intervals.

    Returns
    -------
    MeshRefinement
        The last solution (``interval_error`` set), whether the tolerance was met, the history.
    """
    _check_solution(solution)
    tolerance = check_real("tolerance", tolerance, 0.0, 1.0, low_open=True, high_open=True)
    check_int("max_rounds", max_rounds, 1)
    check_int("max_intervals", max_intervals, 1, MAX_INTERVALS // 2)
    if solution.intervals > MAX_INTERVALS // 2:
        raise ValueError(f"solution has {solution.intervals} intervals: refine_mesh estimates the "
                         f"error on twice the intervals, so at most {MAX_INTERVALS // 2}")
    history = []
    # the estimate compares two optima: solve this one as tightly as its reference will be
    current = resolve_on_mesh(solution, solution.transcription.mesh,
                              ipopt_tolerance=IPOPT_TOLERANCE)
    for _ in range(max_rounds):
        estimate = estimate_error(current)
        history.append((current.intervals, estimate.max_error, current.energy))
        current = dataclasses.replace(current, interval_error=estimate.interval_error)
        if not (current.converged and estimate.reference.converged):
            break  # an estimate from a failed solve proves nothing
        if estimate.max_error <= tolerance:
            return MeshRefinement(current, True, tolerance, tuple(history))
        new_mesh = split_intervals(current.transcription.mesh,
                                   estimate.interval_error > tolerance)
        if new_mesh.size - 1 > max_intervals:
            break
        current = resolve_on_mesh(current, new_mesh, guess=estimate.reference,
                                  ipopt_tolerance=IPOPT_TOLERANCE)
    return MeshRefinement(current, False, tolerance, tuple(history))
