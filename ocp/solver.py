"""``ocp.solve``: one step by direct collocation and Ipopt, with a friction-smoothing continuation.

The starts, the continuation and the best of the ends; one mesh's solve is :mod:`ocp.one_mesh`,
the dense repair :mod:`ocp.mesh_repair`, exact friction :mod:`ocp.exact` (their public names
are also reached here).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np

from .collocation import transcription
from .model import friction_acts, imposed_constraints
from .checks import check_flag
from .method import MAX_DENSE_REPAIRS, DirectCollocation
from .parameters import FRICTION_SIGNS, Robot, Step, leg_reach
from .problem import PROBLEM_KEYWORDS, Problem
from .solution import (LocalOptimum, SolveError, Solution)

from .exact import (acceleration_jumps, detect_phases, phase_mesh, solve_exact)
from .mesh_repair import graded_parts, repair_dense, resolve_on_mesh
from .one_mesh import (SolveShape, after, default_samples, initial_guess_vector, is_warm_start,
                       same_settings, smoothing_matters, solve_on_mesh)


def _check_continuation(continuation: Sequence[float] | None, robot: Robot) -> None:
    if continuation is not None and continuation[-1] != robot.friction_smoothing:
        raise ValueError(f"continuation[-1] = {float(continuation[-1])!r} must equal "
                         f"robot.friction_smoothing = {robot.friction_smoothing!r}: the "
                         f"solution is reported for the robot's smoothing")


def default_continuation(robot: Robot, method: DirectCollocation | None = None) -> list[float]:
    """Friction smoothings ``ε`` from ``method.continuation_start`` down to
    ``robot.friction_smoothing`` [m/s].

    Parameters
    ----------
    robot : Robot
        Its ``friction_smoothing`` [m/s] is the last stage.
    method : DirectCollocation, optional
        Its ``continuation_start`` [m/s] and ``continuation_factor`` (> 1); default
        ``DirectCollocation()`` (0.1 m/s and 10).

    Returns
    -------
    list of float
        Geometric from the start down to the robot's ``ε``; a single stage when friction is off
        or ``ε >= start``.
    """
    method = DirectCollocation() if method is None else method
    start, factor = method.continuation_start, method.continuation_factor
    target = robot.friction_smoothing
    if not friction_acts(robot) or target >= start:
        return [target]
    stages = []
    value = start
    while value > target * (1 + 1e-9):
        stages.append(value)
        value /= factor
    return stages + [target]


def own_mesh_fits(shape: SolveShape, guess: Any) -> bool:
    """Whether :func:`solve` re-solves on the mesh of ``guess`` when the method names none: a
    converged smooth-sign :class:`Solution` of the same robot (:func:`is_warm_start`) whose NLP
    has this method's collocation, constraint points, Ipopt options and rows, and this
    problem's terms, on a mesh that holds every node of the method's (``method.intervals``
    equal intervals, some split by the dense repair). Its variables and, for the
    same cost, height and periodicity, its multipliers then start the one NLP already built:
    the fast warm start, without the user naming the mesh. (An exact-friction guess gives its
    own mesh and phases through :func:`ocp.exact.reusable_phases`.)"""
    if shape.problem.exact or not is_warm_start(guess, shape.robot):
        return False
    if guess.friction_sign != "smooth" or guess.transcription.phases is not None:
        return False
    problem = guess.transcription
    return (same_settings(shape, problem) and problem.terms == shape.problem.terms
            and _holds_nodes(problem.mesh, shape.method.nodes))


def _holds_nodes(mesh: np.ndarray, nodes: np.ndarray) -> bool:
    """Whether every node of ``nodes`` is a node of ``mesh`` (``mesh`` is ``nodes`` with
    intervals split, as the dense repair splits them)."""
    position = np.clip(np.searchsorted(mesh, nodes), 0, mesh.size - 1)
    nearest = np.minimum(np.abs(mesh[position] - nodes),
                         np.abs(mesh[np.maximum(position - 1, 0)] - nodes))
    return bool(np.all(nearest <= 1e-12))


def solve(problem: Problem, method: DirectCollocation | None = None, *,
          initial_guess: Any = None, raise_on_failure: bool = False,
          executor: Executor | None = None) -> Solution:
    """Solve one step as an optimal-control problem by direct collocation and Ipopt.

    States ``x, y, ẋ, ẏ, ẍ, ÿ``, controls the jerks (constant per interval); boundary conditions
    ``x(0) = −L/2``, ``x(T) = L/2``, ``ẋ(0) = ẋ(T)``, ``y(0) = y(T)``; path constraints (ZMP in the
    sole, ``ÿ + g ≥ 0``, ``l ≤ l_max``, ``y ≥ y_min``) at every collocation point and mesh node
    (docs/model.md §3, §5).

    Parameters
    ----------
    problem : Problem
        The robot, step, cost, height, periodicity and friction sign. With
        ``friction_sign="smooth"`` the sign is ``tanh(v / ε)``, solved through the continuation
        of ``method``. With ``"exact"``, after the smooth solve the step is split into phases of
        constant friction sign (:func:`detect_phases` on the smooth optimum) and solved again
        with ``f_f = ±F_c`` exactly, ``σ_p v ≥ 0`` in each phase and the switch times as
        decision variables (docs/model.md §10): ``J`` then depends on neither ``ε`` nor where a
        switch falls in the mesh. The number of intervals is shared among the phases, graded
        per phase; a given mesh's nodes are not kept. Without friction both are the same.
    method : DirectCollocation, optional
        Mesh, collocation, constraint points, continuation, Ipopt options, dense repair and
        starts; default ``DirectCollocation()``. After the solve the path constraints are
        checked on a dense grid (51 times per interval) between the points where the NLP
        imposed them; where Ipopt converged but that check fails, the failing intervals are
        bisected and the step solved again from the solution at the final ``ε``, up to
        ``method.dense_repair`` times, so the returned mesh can be finer than asked
        (``sol.intervals``). With ``method.starts`` > 1 the step is solved from that many starts
        and the best is returned: the lowest objective among the successes (else among the
        converged, else the first start). Start 1 is ``initial_guess`` (or the default walk);
        when ``initial_guess`` is a list or tuple, its entries are the first starts (a GA run's
        best individuals, say); the rest are walks at constant heights spread between
        ``height_min`` and the leg's reach (:func:`spread_starts`). With exact friction, no
        ``initial_guess`` and more than :data:`COARSE_INTERVALS` equal intervals, one more start
        carries the phases of a :data:`COARSE_INTERVALS`-interval solve to the asked mesh
        (``method.coarse_phases``): a fine smooth solve can settle on another sign sequence,
        a local optimum the coarse one avoids. Every start's end is in
        :attr:`Solution.local_optima`, best first.
    initial_guess : Solution, object with ``states_at(t)``, mapping, or None
        A solution of the same NLP shape: its decision vector (and its multipliers for the same
        cost, height and periodicity). Any other object with ``states_at(t) -> (state (6, K),
        jerk (2, K))`` and ``.step`` (another Solution, the GA's result): evaluated exactly at
        this NLP's nodes and collocation points, the jerk each interval's mean. An object with
        only ``sample(n)``: :data:`GUESS_SAMPLES` samples, interpolated. A mapping of arrays
        ``t, x, y, xd, yd, xdd, ydd``: interpolated. A guess for another step time is read at the
        same fractions of its step. ``None``: a uniform walk at constant height. A converged
        :class:`Solution` of the same robot (:func:`is_warm_start`, a neighbouring step
        re-solved, say) skips the continuation unless ``method.continuation`` is given: only the
        robot's ``ε`` is solved, the fast warm re-solve; on the guess's own mesh its multipliers
        are used too and the built NLP is reused (the step ``L``, ``T`` are parameters of the
        NLP). An exact-friction Solution gives its phases, and no smooth solve is made; when it
        converged for the same robot and NLP options, it is re-solved on its own NLP first (its
        mesh and phases as they are: nothing is built), and the phase mesh is rebuilt only if
        that does not converge (with ``method.stick_phases`` off, a guess's stick phases are
        detected again as sliding ones). With ``method.stick_phases`` (the default) the
        detection also makes stick phases, and a converged exact solution that rests with a
        load the friction could hold is solved again with them
        (:func:`ocp.exact.stick_where_resting`, docs/model.md §10).
    raise_on_failure : bool
        Raise :class:`SolveError` (carrying the failed solution) instead of returning a solution
        with ``success=False``.
    executor : concurrent.futures.Executor, optional
        Where the starts after the first are solved (a process pool, say) while this process
        solves the first; a start the executor has not begun by then is solved here. Default:
        every start in this process, one after the other. Each start is solved on its own, so
        the ends, and the result, are the same either way. A process pool needs the problem and
        the guesses to pickle (a user's terms written as lambdas do not). On an error or Ctrl-C
        here the starts not yet begun are cancelled; those running go on until the executor's
        owner stops its workers (``compare.workers.open_executor`` does).

    Returns
    -------
    Solution
        ``success`` is ``True`` only when Ipopt returned ``Solve_Succeeded`` (``converged``),
        the dense check holds (``constraint_max`` within ``ocp.solution.DENSE_TOLERANCE``,
        one tolerance for every problem) and ``energy`` and ``torque_change`` are
        the integrals of the solved walk to 1e-4 (``integral_gap``, docs/model.md §5);
        otherwise ``status`` says what Ipopt said and ``failure`` why it is not a success, and
        the solution is never reported as optimal.

    Raises
    ------
    ValueError
        Bad input (before any solver runs), naming the parameter, its value and the allowed range.
    SolveError
        Only with ``raise_on_failure=True``, when the solve did not succeed.
    KeyboardInterrupt
        Ctrl-C during a solve stops the whole call (no half-solved stage is continued).
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem = {problem!r} is not allowed: pass an ocp.Problem (e.g. "
                         f"ocp.Problem.paper())")
    method = DirectCollocation() if method is None else method
    if not isinstance(method, DirectCollocation):
        raise ValueError(f"method = {method!r} is not allowed: pass an ocp.DirectCollocation "
                         f"or None")
    raise_on_failure = check_flag("raise_on_failure", raise_on_failure)
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor = {executor!r} is not allowed: pass a "
                         f"concurrent.futures.Executor or None")
    step, robot, height = problem.step, problem.robot, problem.height
    _check_continuation(method.continuation, robot)
    for k, path in enumerate(method.continuation_paths):
        try:
            _check_continuation(path, robot)
        except ValueError as error:
            raise ValueError(str(error).replace("continuation[-1]",
                                                f"continuation_paths[{k}][-1]", 1)) from None
    nodes = method.nodes
    shape = SolveShape(problem, method)
    guesses = (list(initial_guess) if isinstance(initial_guess, (list, tuple))
               else [initial_guess])
    starts = method.starts
    if not guesses:
        raise ValueError("initial_guess = [] is not allowed: give at least one start, or None")
    if len(guesses) > starts:
        raise ValueError(f"initial_guess has {len(guesses)} starts but method.starts = {starts}: "
                         f"pass starts >= {len(guesses)}")
    labels = ["guess" if guess is not None else "default" for guess in guesses]
    if len(guesses) > 1:
        labels = [f"guess {k + 1}" for k in range(len(guesses))]
    for level in spread_starts(step, robot, height, max(starts - len(guesses), 0)):
        guesses.append(default_samples(step, robot, level))
        labels.append(f"height {level:.3f} m")
    checked_guesses = [guess for guess in guesses[:starts]
                       if guess is not None and not isinstance(guess, Solution)]
    if checked_guesses:   # a bad start fails here, before any solver runs
        smooth = transcription(nodes, method.scheme, method.degree, robot.friction,
                               method.constraint_points, method.ipopt_options,
                               imposed_constraints(robot), terms=problem.terms)
        for guess in checked_guesses:
            initial_guess_vector(smooth, step, robot, height, guess,
                                 (problem.cost_name, problem.periodic_vertical_velocity))
    if method.mesh is None and own_mesh_fits(shape, guesses[0]):
        nodes = guesses[0].transcription.mesh       # the warm start on the guess's own NLP
    ends = _solve_starts(shape, nodes, list(zip(labels[:starts], guesses[:starts])), executor)
    if (problem.exact and method.coarse_phases and initial_guess is None
            and method.mesh is None and method.intervals > COARSE_INTERVALS):
        carried = _carried_start(shape, nodes)
        if carried is not None:
            ends.append((f"phases of {COARSE_INTERVALS} intervals", carried))
    for path in method.continuation_paths:      # further continuations from the default walk
        end = solve(problem, method.replace(continuation=path, starts=1, continuation_paths=()))
        ends.append((f"ε {'→'.join(f'{value:g}' for value in path)}", end))
    solution = _best(ends)
    if raise_on_failure and not solution.success:
        raise SolveError(solution)
    return solution


METHOD_KEYWORDS = tuple(f.name for f in dataclasses.fields(DirectCollocation))
"""Keywords of :func:`solve_with` that go to :class:`DirectCollocation`."""


def solve_with(step: Step, robot: Robot, **keywords: Any) -> Solution:
    """:func:`solve` from one set of keywords, each sent where it belongs: ``cost``, ``height``,
    ``periodic_vertical_velocity``, ``friction_sign`` to :class:`Problem`; ``intervals``,
    ``mesh``, ``degree`` ... to :class:`DirectCollocation`; ``initial_guess`` and
    ``raise_on_failure`` to :func:`solve`. For tables of cases written as keyword dicts (a
    benchmark's, a test's); :func:`solve` is the call.

    Raises
    ------
    ValueError
        As :class:`Problem`, :class:`DirectCollocation` and :func:`solve`, in that order.
    """
    problem = Problem(robot, step, **{k: v for k, v in keywords.items() if k in PROBLEM_KEYWORDS})
    method = DirectCollocation(**{k: v for k, v in keywords.items() if k in METHOD_KEYWORDS})
    rest = {k: v for k, v in keywords.items() if k not in PROBLEM_KEYWORDS + METHOD_KEYWORDS}
    return solve(problem, method, **rest)


def spread_starts(step: Step, robot: Robot, height: float | None, count: int) -> list[float | None]:
    """Heights [m] of ``count`` constant-height starting walks spread over ``[height_min,
    leg reach]`` (midpoints of equal slices). With a fixed ``height`` there is one such walk,
    the default start, so none is added (only given guesses add starts there)."""
    if count <= 0 or height is not None:
        return []
    top = leg_reach(step, robot)
    return [float(v) for v in robot.height_min + (top - robot.height_min)
            * (np.arange(count) + 0.5) / count]


def _best(ends: list[tuple[str, Solution]]) -> Solution:
    """The best of the starts' ends, with every end as a :class:`LocalOptimum` (best first)."""
    def rank(item: tuple[str, Solution]) -> tuple[int, float]:
        return item[1].rank

    ordered = sorted(ends, key=rank)
    if len(ends) == 1:
        return ends[0][1]
    optima = tuple(LocalOptimum(label, end.objective, end.energy, end.torque_change,
                                end.success, end.status if not end.failure else end.failure)
                   for label, end in ordered)
    best = ordered[0][1] if rank(ordered[0])[0] < 2 else ends[0][1]
    return dataclasses.replace(best, local_optima=optima)


COARSE_INTERVALS = 40
"""Intervals of the coarse exact-friction solve whose phases :func:`solve` carries to a finer
mesh (``DirectCollocation.coarse_phases``)."""


def _carried_start(shape: SolveShape, nodes: np.ndarray) -> Solution | None:
    """Exact friction from the phases of a coarse solve: the default walk solved on
    :data:`COARSE_INTERVALS` equal intervals, its phases (signs and switch times) carried to a
    phase mesh of the asked intervals and solved there, then the dense repair. The coarse mesh
    finds the optimum whose phases a finer smooth solve may miss (docs/model.md §10). ``None``
    when the coarse solve has no phases (the joint never slides, or it did not converge)."""
    coarse_method = shape.method.replace(intervals=COARSE_INTERVALS)
    coarse = _solve_start(SolveShape(shape.problem, coarse_method), coarse_method.nodes, None)
    if not (coarse.converged and coarse.friction_sign == "exact"):
        return None                  # no phases to carry: the default start is this one
    solution = solve_exact(shape, nodes.size - 1, coarse, None, reuse=False)
    return repair_dense(after(coarse, solution), shape.method.dense_repair)


def _solve_starts(shape: SolveShape, nodes: np.ndarray, starts: list[tuple[str, Any]],
                  executor: Executor | None) -> list[tuple[str, Solution]]:
    """Every start's end, labelled, in the order of ``starts``: the first solved here, the
    others on ``executor`` meanwhile; one the executor has not begun when the first is done is
    taken back and solved here (so it never waits in the executor's queue)."""
    if executor is None:
        return [(label, _solve_start(shape, nodes, guess)) for label, guess in starts]
    pending: list[tuple[str, Any, Any]] = []
    try:
        for label, guess in starts[1:]:
            pending.append((label, guess, executor.submit(_solve_start, shape, nodes, guess)))
        ends = [(starts[0][0], _solve_start(shape, nodes, starts[0][1]))]
        for label, guess, future in pending:
            ends.append((label, _solve_start(shape, nodes, guess) if future.cancel()
                         else future.result()))
        return ends
    except BaseException:
        for _, _, future in pending:
            future.cancel()
        raise


def _solve_start(shape: SolveShape, nodes: np.ndarray, initial_guess: Any) -> Solution:
    """One start of :func:`solve`: the smooth solve (with its continuation), then exact friction
    if asked, then the dense repair."""
    robot, method = shape.robot, shape.method
    exact = shape.problem.exact
    if exact and isinstance(initial_guess, Solution) and initial_guess.friction_sign == "exact":
        solution = solve_exact(shape, nodes.size - 1, initial_guess, None)
    else:
        if method.continuation is not None:
            smoothings = list(method.continuation)
        elif is_warm_start(initial_guess, robot) or not smoothing_matters(shape.problem):
            smoothings = [robot.friction_smoothing]
        else:
            smoothings = default_continuation(robot, method)
        solution = solve_on_mesh(shape, nodes, None, initial_guess, smoothings)
        if exact:
            solution = solve_exact(shape, nodes.size - 1, solution, solution)
    return repair_dense(solution, method.dense_repair)


__all__ = ["FRICTION_SIGNS", "MAX_DENSE_REPAIRS", "SolveError", "acceleration_jumps",
           "default_continuation", "detect_phases", "graded_parts", "is_warm_start", "phase_mesh",
           "own_mesh_fits", "smoothing_matters",
           "repair_dense", "resolve_on_mesh", "solve", "solve_with", "spread_starts"]
