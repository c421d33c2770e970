"""One grid point of the gait library, as a picklable job: the warm re-solve from a solved
neighbour on the library's mesh, then on the neighbour's repaired mesh where that fails the
dense check, then the dense repair (:func:`solve_point`)."""

from __future__ import annotations

import time

import ocp
from ocp.one_mesh import after
from ocp.solver import repair_dense, resolve_on_mesh

from .points import Settings


def solve_point(step: ocp.Step, robot: ocp.Robot, cost: str, settings: Settings,
                guess: ocp.Solution | None, repaired: ocp.Solution | None = None
                ) -> tuple[ocp.Solution | None, ocp.Solution, float]:
    """One grid point (a picklable job): the warm re-solve from a neighbour, then the repair.

    Parameters
    ----------
    step, robot, cost
        The problem.
    settings : Settings
        The library's mesh and options.
    guess : ocp.Solution or None
        The neighbour's ``warm`` solution; ``None``: a cold solve (the seed).
    repaired : ocp.Solution or None
        With the smooth sign, the neighbour's repaired solution. Where the solve on the
        library's mesh fails the dense check and the neighbour's repair refined that mesh, the
        point is solved next on the neighbour's mesh, warm from the neighbour's solution there
        (its multipliers too), and the dense repair goes on from that solve (from the solve on
        the library's mesh if it does not converge): neighbouring optima touch a path
        constraint at nearby times, so the neighbour's refinement mostly holds here too, and
        the NLP of its mesh's structure is built once per process.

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
    solution = warm
    if (not exact and repaired is not None and warm.converged and warm.violations
            and repaired.intervals > warm.intervals and settings.dense_repair > 0):
        on_theirs = resolve_on_mesh(warm, repaired.transcription.mesh, guess=repaired)
        if on_theirs.converged:
            solution = after(warm, on_theirs)
    solution = repair_dense(solution, settings.dense_repair, graded=settings.repair == "graded")
    warm = solution if exact else warm
    return (None if warm is solution else warm), solution, time.perf_counter() - started
