"""The dense repair: refine the intervals that fail the dense check and solve again."""

from __future__ import annotations

from typing import Any

import numpy as np

from .collocation import MAX_INTERVALS, Phases, split_intervals
from .checks import check_flag, check_int
from .method import MAX_DENSE_REPAIRS, DirectCollocation
from .solution import (DENSE_CHECK_POINTS, Solution, dense_tolerance)

from .one_mesh import SolveShape, after, solve_on_mesh

def repair_dense(solution: Solution, rounds: int = 2, *, graded: bool = False) -> Solution:
    """The dense repair of :func:`solve` on a solution: refine the intervals that fail the dense
    check and re-solve from it at the final ``ε``, up to ``rounds`` times.

    Parameters
    ----------
    solution : Solution
        A solve's result (returned as it is when it did not converge or passes the check).
    rounds : int
        Most re-solves (0 to :data:`MAX_DENSE_REPAIRS`).
    graded : bool
        ``False`` (what :func:`solve` does): bisect each failing interval. ``True``: split each
        failing interval into as many parts as its violation needs (:func:`graded_parts`).
        Where the optimum touches a path constraint (the ZMP at the sole's edge in the paper's
        minimum-CE steps), the touch falls between two imposed points and rises above the
        bound by ``O(Δ²)``; a bisection divides that by 4 per round, and the re-solved optimum
        often moves its touch into another coarse interval, where the graded split reaches
        the tolerance in fewer rounds (docs/results.md, gait library).

    Returns
    -------
    Solution
        On a finer mesh where a repair was made, with the stages, iterations and times of the
        re-solves added to ``solution``'s.
    """
    rounds = check_int("rounds", rounds, 0, MAX_DENSE_REPAIRS)
    graded = check_flag("graded", graded)
    for _ in range(rounds):
        if not solution.converged or not solution.violations:
            break
        repaired = repaired_once(solution, graded)
        if repaired is solution:  # the re-solve failed or the mesh is full: the same again fails
            break
        solution = repaired
    return solution


GRADED_MARGIN = 1.5
"""Safety factor on the parts of :func:`graded_parts` (the re-solved optimum moves)."""


GRADED_MOST_PARTS = 8
"""Most parts one interval is split into by one round of the graded repair."""


def graded_parts(excess: np.ndarray, tolerance: float) -> np.ndarray:
    """Parts to split each mesh interval into, from its largest dense-check value ``g``.

    Between two points a time ``Δ`` apart where ``g ≤ 0`` is imposed, a smooth ``g`` of
    curvature ``c`` rises above 0 by at most ``c Δ² / 8``; splitting the interval into ``p``
    parts divides ``Δ`` by ``p`` and that excess by ``p²``. So an interval whose ``g`` reaches
    ``v > tolerance`` is split into ``⌈GRADED_MARGIN √(v / tolerance)⌉`` parts (2 to
    :data:`GRADED_MOST_PARTS`), every other interval into 1.

    Parameters
    ----------
    excess : ndarray, shape (N,)
        Largest ``g`` per interval (in each row's own SI unit; the largest over the rows).
    tolerance : float
        The dense check's tolerance (:func:`ocp.solution.dense_tolerance`).

    Returns
    -------
    ndarray of int, shape (N,)
    """
    excess = np.asarray(excess, dtype=float)
    failing = excess > tolerance
    ratio = np.where(failing, excess, tolerance) / tolerance
    return np.where(failing, np.clip(np.ceil(GRADED_MARGIN * np.sqrt(ratio)), 2,
                                     GRADED_MOST_PARTS), 1).astype(int)


def repaired_once(solution: Solution, graded: bool = False) -> Solution:
    """Re-solve with the intervals that fail the dense check bisected (or split as
    :func:`graded_parts` says), at the final ``ε``.

    Warm-started from ``solution``; the stages, iterations and times of both solves add up.
    A re-solve that does not converge returns ``solution`` unchanged.
    """
    constraints, against = solution._interval_check(DENSE_CHECK_POINTS)
    excess = np.maximum(constraints.max(axis=0), against)
    if graded:
        parts = graded_parts(excess, dense_tolerance())
        mesh = solution.transcription.mesh
        finer = np.unique(np.concatenate(
            [mesh] + [split_intervals(mesh, parts == p, p) for p in np.unique(parts[parts > 1])]))
    else:
        finer = split_intervals(solution.transcription.mesh, excess > dense_tolerance(), 2)
    again = resolve_finer(solution, finer)
    return solution if again is None else again


def split_and_resolve(solution: Solution, which: np.ndarray, parts: int) -> Solution | None:
    """Split the intervals ``which`` into ``parts`` and solve again from ``solution``
    (:func:`resolve_finer`)."""
    return resolve_finer(solution, split_intervals(solution.transcription.mesh, which, parts))


def resolve_finer(solution: Solution, finer: np.ndarray) -> Solution | None:
    """Solve again from ``solution`` on the normalized mesh ``finer``, with the stages,
    iterations and times of both solves added up; ``None`` if the mesh would exceed
    :data:`MAX_INTERVALS` or the re-solve does not converge."""
    if finer.size - 1 > MAX_INTERVALS:
        return None
    again = resolve_on_mesh(solution, finer)
    return after(solution, again) if again.converged else None


def resolve_on_mesh(solution: Solution, mesh: np.ndarray, guess: Any = None,
                    ipopt_tolerance: float | None = None) -> Solution:
    """Solve ``solution``'s problem again on another mesh, warm-started from ``guess``.

    Same robot, step, cost, height, periodicity, scheme, degree, constraint points and Ipopt
    options (``tol`` set to ``ipopt_tolerance`` unless ``None``); only the final friction
    smoothing is solved (no continuation), and the mesh is kept as given (no dense repair).

    Parameters
    ----------
    solution : Solution
        The problem to solve again.
    mesh : ndarray, shape (M + 1,)
        Normalized nodes from 0 to 1, as ``solution.transcription.mesh`` (with exact friction
        they are placed in each phase as that mesh is, at the solved phase durations; every
        phase boundary of the solution is kept as a node).
    guess : Solution or object with ``states_at``, optional
        The initial guess (:func:`ocp.solve`'s ``initial_guess``); default ``solution``.
    ipopt_tolerance : float or None
        Ipopt's ``tol`` of the re-solve; ``None`` keeps the solution's options.

    Returns
    -------
    Solution
    """
    problem = solution.transcription
    options = dict(problem.ipopt_options)
    if ipopt_tolerance is not None:
        options["tol"] = ipopt_tolerance
    method = DirectCollocation(
        mesh=tuple(mesh), degree=problem.collocation.degree, scheme=problem.collocation.scheme,
        constraint_points=problem.constraint_points, ipopt_options=options,
        continuation=(solution.robot.friction_smoothing,),
        dense_repair=0)  # exactly this mesh (the error estimate and the repair need it)
    if problem.phases is not None:
        reference = problem.mesh[list(problem.phases.nodes)]
        mesh = np.union1d(np.asarray(mesh, dtype=float), reference)
        solved = solution.mesh_times[list(problem.phases.nodes)] / solution.step.duration
        nodes = np.interp(mesh, reference, solved)
        nodes[0], nodes[-1] = 0.0, 1.0
        phase_nodes = tuple(int(np.searchsorted(mesh, value)) for value in reference)
        return solve_on_mesh(SolveShape(solution.problem, method), nodes,
                           Phases(problem.phases.signs, phase_nodes),
                           solution if guess is None else guess,
                           [solution.robot.friction_smoothing])
    return solve_on_mesh(SolveShape(solution.problem.replace(friction_sign="smooth"), method),
                         method.nodes, None, solution if guess is None else guess,
                         [solution.robot.friction_smoothing])


__all__ = ["GRADED_MARGIN", "GRADED_MOST_PARTS", "graded_parts", "repair_dense", "repaired_once",
           "resolve_finer", "resolve_on_mesh", "split_and_resolve"]
