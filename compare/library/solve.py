"""One grid point of the gait library, as a picklable job: the warm re-solve from a solved
neighbour on the library's mesh, then the dense repair (:func:`solve_point`)."""

from __future__ import annotations

import time

import ocp
from ocp.solver import repair_dense

from .points import Settings


def solve_point(step: ocp.Step, robot: ocp.Robot, cost: str, settings: Settings,
                guess: ocp.Solution | None) -> tuple[ocp.Solution | None, ocp.Solution, float]:
    """One grid point (a picklable job): the warm re-solve from a neighbour, then the repair.

    Parameters
    ----------
    step, robot, cost
        The problem.
    settings : Settings
        The library's mesh and options.
    guess : ocp.Solution or None
        The neighbour's ``warm`` solution; ``None``: a cold solve (the seed).

    Returns
    -------
    warm : ocp.Solution or None
        What the neighbours start from; ``None`` when it is ``solution`` itself (so that a
        scheduler that serializes the two apart, as Dask does, cannot make two copies of
        one solution). With the smooth sign, the solve on the library's mesh
        before the dense repair (every point of the march then shares that mesh's NLP). With
        exact friction, the repaired solution itself: its phases and mesh are reused as they are
        by the neighbour's solve (:func:`ocp.solve`), so a refinement made here is not rebuilt
        there.
    solution : ocp.Solution
        After the dense repair (``settings.dense_repair`` rounds of ``settings.repair``; ``warm``
        itself when none was needed).
    wall_time : float
        [s]
    """
    started = time.perf_counter()
    exact = settings.friction_sign == "exact"
    problem = ocp.Problem(robot, step, cost, periodic_vertical_velocity=settings.periodic,
                          friction_sign=settings.friction_sign)
    method = ocp.DirectCollocation(intervals=settings.intervals, degree=settings.degree,
                                   ipopt_options=dict(settings.ipopt_options), dense_repair=0)
    warm = ocp.solve(problem, method, initial_guess=guess)
    solution = repair_dense(warm, settings.dense_repair, graded=settings.repair == "graded")
    warm = solution if exact else warm
    return (None if warm is solution else warm), solution, time.perf_counter() - started
