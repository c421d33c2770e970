"""``ocp.solve``: one step by direct collocation and Ipopt, with a friction-smoothing continuation."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import ipopt
from .collocation import MAX_INTERVALS, Phases, Transcription, split_intervals, transcription
from .model import STATE, for_robot, imposed_constraints
from .checks import check_flag, check_int, check_real
from .method import MAX_DENSE_REPAIRS, DirectCollocation
from .parameters import FRICTION_SIGNS, Robot, Step, leg_reach
from .problem import PROBLEM_KEYWORDS, Problem
from .solution import (DENSE_CHECK_POINTS, LocalOptimum, SolveError, Solution, Stage,
                       dense_tolerance)
from .trajectory import Trajectory, duration_of, has_states, states_of


GUESS_SAMPLES = 4001
"""Samples taken of an initial guess that has ``sample(n)`` but no ``states_at``."""

DETECTION_SAMPLES = 4001
"""Samples of the friction velocity from which the phases of exact friction are read."""

PHASE_INTERVALS = 4
"""Fewest mesh intervals of one phase of exact friction."""

JUMP_ROUNDS = 4
"""Most rounds of splitting the intervals where the accelerations jump (exact friction)."""

JUMP_SPLIT = 8
"""Parts an interval holding an acceleration jump is split into, per round."""

JUMP_WIDTH = 1e-4
"""Intervals holding a jump are split while longer than this fraction of the step."""

JUMP_FRACTION = 0.01
"""An acceleration change across one interval above this fraction of the largest acceleration
(and :data:`JUMP_RATIO` times the median change) is a jump that the mesh does not resolve."""

JUMP_RATIO = 5.0
"""See :data:`JUMP_FRACTION`."""

RESTING_VELOCITY = 1e-9
"""``|v|`` [m/s] at or below which a sample of the friction velocity counts as at rest (its sign
is round-off, e.g. ``ẏ cos θ`` of a constant-height walk)."""

SHORTEST_DETECTED_PHASE = 0.02
"""A run of one sign shorter than this fraction of the step (read from the smooth solution) is
merged into its neighbours: the smooth optimum's creep at ``|v| ≈ ε`` flickers in sign."""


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
    if robot.friction == "none" or robot.friction_force == 0 or target >= start:
        return [target]
    stages = []
    value = start
    while value > target * (1 + 1e-9):
        stages.append(value)
        value /= factor
    return stages + [target]


def _initial_from_samples(problem: Transcription, step: Step, samples: Mapping[str, Any]
                          ) -> np.ndarray:
    """A decision vector interpolated from sampled trajectories (``t`` and the states)."""
    missing = [name for name in ("t",) + STATE if name not in samples]
    if missing:
        raise ValueError(f"initial guess is missing {missing}: give t and {STATE}")
    try:
        source_t = np.asarray(samples["t"], dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"initial guess t = {samples['t']!r}: expected numbers") from None
    lengths = {name: np.asarray(samples[name]).size for name in STATE}
    if source_t.size < 2 or np.any(np.diff(source_t) <= 0) or source_t[0] != 0:
        raise ValueError(f"initial guess t = {samples['t']!r}: expected times rising strictly "
                         f"from 0")
    if any(size != source_t.size for size in lengths.values()):
        raise ValueError(f"initial guess arrays have lengths {lengths}: each must match t "
                         f"({source_t.size})")
    for name in ("t",) + STATE:
        try:
            values = np.asarray(samples[name], dtype=float)
        except (TypeError, ValueError):
            values = np.array([np.nan])
        if not np.all(np.isfinite(values)):
            raise ValueError(f"initial guess {name} is not allowed: every value must be a finite "
                             f"number (found NaN, inf or non-numbers)")
    scale = step.duration / source_t[-1]
    times = problem.node_times(step.duration)
    states = np.stack([np.interp(times, source_t * scale, np.asarray(samples[name], dtype=float))
                       for name in STATE])
    end = np.array([float(np.asarray(samples[name])[-1]) for name in STATE])
    mid = (times[:, 0] + problem.mesh[1:] * step.duration) / 2
    jerks = np.stack([np.interp(mid, source_t * scale,
                                np.gradient(np.asarray(samples[acc], dtype=float), source_t * scale))
                      for acc in ("xdd", "ydd")])
    return problem.layout.pack(states, end, jerks, problem.initial_durations(step.duration))


def _initial_from_states(problem: Transcription, step: Step, guess: Trajectory) -> np.ndarray:
    """A decision vector from ``guess.states_at``, evaluated at the NLP's own times.

    The state at every interval start and collocation point and at the end, with nothing
    sampled in between; the jerk of interval ``k`` is its mean, ``(ẍ(t_{k+1}) − ẍ(t_k)) / h_k``
    from the exact accelerations (the interval's constant jerk when the guess has one, and no
    pick of a side where a midpoint falls on a node of the guess's mesh). A guess for another
    step time ``T_g`` is read at the same fractions of its own step; its values are taken as they
    are, the jerk per second of this step, as the sampled path does.
    """
    guess_duration = duration_of(guess, "initial_guess")
    times = problem.node_times(guess_duration)                               # (N, d + 1)
    query = np.minimum(np.append(times.ravel(), guess_duration), guess_duration)
    state = states_of(guess, query, "initial_guess")
    states = state[:, :-1].reshape(len(STATE), *times.shape)
    accelerations = np.column_stack([states[[STATE.index("xdd"), STATE.index("ydd")], :, 0],
                                     state[[STATE.index("xdd"), STATE.index("ydd")], -1]])
    jerks = np.diff(accelerations, axis=1) / (np.diff(problem.mesh) * step.duration)
    return problem.layout.pack(states, state[:, -1], jerks,
                               problem.initial_durations(step.duration))


def _default_samples(step: Step, robot: Robot, height: float | None) -> dict[str, np.ndarray]:
    """Uniform walk at a constant height (``height`` or 1.25 ``height_min``)."""
    t = np.linspace(0.0, step.duration, 3)
    level = height if height is not None else 1.25 * robot.height_min
    zeros = np.zeros_like(t)
    return {"t": t, "x": step.length * (t / step.duration - 0.5), "y": zeros + level,
            "xd": zeros + step.length / step.duration, "yd": zeros, "xdd": zeros, "ydd": zeros}


def _initial_guess(problem: Transcription, step: Step, robot: Robot, height: float | None,
                   guess: Any, same_problem: tuple[str, bool]
                   ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Decision vector and, for a neighbour of the same problem, its multipliers."""
    if guess is None:
        return _initial_from_samples(problem, step, _default_samples(step, robot, height)), None, None
    if isinstance(guess, Solution) and guess.transcription is problem:
        w = guess.w.copy()
        if problem.layout.phases:      # the phase durations fill this step's time, Σ D_p = T
            w[problem.layout.size - problem.layout.phases:] *= step.duration / guess.step.duration
        if (guess.cost, guess.periodic_vertical_velocity) == same_problem and guess.height == height:
            return w, guess.lam_w.copy(), guess.lam_g.copy()
        return w, None, None
    if has_states(guess):
        return _initial_from_states(problem, step, guess), None, None
    if callable(getattr(guess, "sample", None)):   # results that predate states_at
        return _initial_from_samples(problem, step, guess.sample(GUESS_SAMPLES)), None, None
    if isinstance(guess, Mapping):
        return _initial_from_samples(problem, step, guess), None, None
    raise ValueError(f"initial_guess = {type(guess).__name__}: pass a Solution, an object with "
                     f"states_at(t) and .step, a result with sample(n), or a mapping of arrays "
                     f"t, {', '.join(STATE)}")


def solve(problem: Problem, method: DirectCollocation | None = None, *,
          initial_guess: Any = None, raise_on_failure: bool = False) -> Solution:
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
        ``height_min`` and the leg's reach (:func:`spread_starts`). Every start's end is in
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
        that does not converge.
    raise_on_failure : bool
        Raise :class:`SolveError` (carrying the failed solution) instead of returning a solution
        with ``success=False``.

    Returns
    -------
    Solution
        ``success`` is ``True`` only when Ipopt returned ``Solve_Succeeded`` (``converged``) and
        the dense check holds (``constraint_max`` within ``[collocation] dense_tolerance`` of the
        paper preset, one tolerance for every problem);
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
    step, robot, height = problem.step, problem.robot, problem.height
    _check_continuation(method.continuation, robot)
    nodes = method.nodes
    shape = _Shape(problem, method)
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
        guesses.append(_default_samples(step, robot, level))
        labels.append(f"height {level:.3f} m")
    smooth = transcription(nodes, method.scheme, method.degree, robot.friction,
                           method.constraint_points, method.ipopt_options,
                           imposed_constraints(robot), terms=problem.terms)
    for guess in guesses[:starts]:  # a bad start fails here, before any solver runs
        _initial_guess(smooth, step, robot, height, guess,
                       (problem.cost, problem.periodic_vertical_velocity))
    ends = []
    for label, guess in zip(labels[:starts], guesses[:starts]):
        ends.append((label, _solve_start(shape, nodes, guess)))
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
    def objective(solution: Solution) -> float:
        return solution.objective

    def rank(item: tuple[str, Solution]) -> tuple[int, float]:
        solution = item[1]
        tier = 0 if solution.success else 1 if solution.converged else 2
        value = objective(solution)
        return tier, value if np.isfinite(value) else np.inf

    ordered = sorted(ends, key=rank)
    if len(ends) == 1:
        return ends[0][1]
    optima = tuple(LocalOptimum(label, objective(end), end.energy, end.torque_change,
                                end.success, end.status if not end.failure else end.failure)
                   for label, end in ordered)
    best = ordered[0][1] if rank(ordered[0])[0] < 2 else ends[0][1]
    return dataclasses.replace(best, local_optima=optima)


def _solve_start(shape: _Shape, nodes: np.ndarray, initial_guess: Any) -> Solution:
    """One start of :func:`solve`: the smooth solve (with its continuation), then exact friction
    if asked, then the dense repair."""
    robot, method = shape.robot, shape.method
    exact = shape.problem.exact
    if exact and isinstance(initial_guess, Solution) and initial_guess.friction_sign == "exact":
        solution = _solve_exact(shape, nodes.size - 1, initial_guess, None)
    else:
        if method.continuation is not None:
            smoothings = list(method.continuation)
        elif is_warm_start(initial_guess, robot):
            smoothings = [robot.friction_smoothing]
        else:
            smoothings = default_continuation(robot, method)
        solution = _solve_once(shape, nodes, None, initial_guess, smoothings)
        if exact:
            solution = _solve_exact(shape, nodes.size - 1, solution, solution)
    return repair_dense(solution, method.dense_repair)


def is_warm_start(guess: Any, robot: Robot) -> bool:
    """Whether ``guess`` lets :func:`solve` skip the friction-smoothing continuation.

    Parameters
    ----------
    guess : object
        An ``initial_guess`` of :func:`solve`.
    robot : Robot
        The robot of the new solve.

    Returns
    -------
    bool
        ``True`` for a :class:`Solution` that converged (Ipopt's ``Solve_Succeeded``) for the
        same robot (every parameter, hence the same friction argument, Coulomb force and
        ``friction_smoothing`` ``ε`` [m/s]): it already sits on the stiff problem's path, so the
        stages at larger ``ε`` would only lead it away and back. A guess of another robot (a
        frictionless one, say, which never went through the smoothing stages) is not. The fast
        path is a warm start, not a promise of the same local optimum as the continuation: on a
        marginal mesh the two can end at different optima.
    """
    return (isinstance(guess, Solution) and guess.converged and guess.robot == robot)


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
        repaired = _repaired(solution, graded)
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


@dataclasses.dataclass(frozen=True)
class _Shape:
    """What one solve is about, besides its mesh and its start (checked by :func:`solve`)."""

    problem: Problem
    method: DirectCollocation

    @property
    def step(self) -> Step:
        return self.problem.step

    @property
    def robot(self) -> Robot:
        return self.problem.robot

    @property
    def cost(self) -> str:
        return self.problem.cost_name

    @property
    def height(self) -> float | None:
        return self.problem.height

    @property
    def periodic_vertical_velocity(self) -> bool:
        return self.problem.periodic_vertical_velocity

    @property
    def scheme(self) -> str:
        return self.method.scheme

    @property
    def degree(self) -> int:
        return self.method.degree

    @property
    def constraint_points(self) -> int:
        return self.method.constraint_points

    @property
    def options(self) -> dict:
        return dict(self.method.ipopt_options)


def _solve_once(shape: _Shape, nodes: np.ndarray, phases: Phases | None, initial_guess: Any,
                smoothings: Sequence[float]) -> Solution:
    """Ipopt on one mesh, through the smoothing stages (one stage with exact friction)."""
    step, robot, height = shape.step, shape.robot, shape.height
    built = time.perf_counter()
    problem = transcription(nodes, shape.scheme, shape.degree, robot.friction,
                            shape.constraint_points, shape.options, imposed_constraints(robot),
                            phases, shape.problem.terms)
    w, lam_w, lam_g = _initial_guess(problem, step, robot, height, initial_guess,
                                     (shape.cost, shape.periodic_vertical_velocity))
    solver = problem.solver(warm=lam_w is not None)
    build_time = time.perf_counter() - built
    lbx, ubx = problem.variable_bounds(height)
    w = np.clip(w, lbx, ubx)
    lbg, ubg = problem.constraint_bounds(shape.periodic_vertical_velocity,
                                         height is not None and height >= robot.height_min)
    weights = shape.problem.weights

    stages: list[Stage] = []
    for epsilon in smoothings:
        stage_robot = robot.replace(friction_smoothing=float(epsilon))
        p = np.concatenate([stage_robot.vector(), step.vector(), weights])
        arguments = {"x0": w, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        if lam_w is not None:
            arguments.update(lam_x0=lam_w, lam_g0=lam_g)
        started = time.perf_counter()
        result, stats = ipopt.run(solver, shape.options, **arguments)
        elapsed = time.perf_counter() - started
        stages.append(Stage(0.0 if phases is not None else float(epsilon),
                            str(stats["return_status"]), int(stats["iter_count"]), elapsed))
        w = np.asarray(result["x"]).ravel()
        lam_w = np.asarray(result["lam_x"]).ravel()
        lam_g = np.asarray(result["lam_g"]).ravel()

    p = np.concatenate([robot.vector(), step.vector(), weights])
    energy, torque_change, custom = (float(v) for v in problem.costs(w, p))
    return checked(Solution(
        success=False,
        status=stages[-1].status,
        converged=stages[-1].status == ipopt.SUCCESS,
        energy=energy,
        torque_change=torque_change,
        custom_cost=custom if shape.problem.terms.cost is not None else None,
        cost=shape.cost,
        height=height,
        periodic_vertical_velocity=shape.periodic_vertical_velocity,
        iterations=sum(stage.iterations for stage in stages),
        solve_time=sum(stage.solve_time for stage in stages),
        build_time=build_time,
        stages=tuple(stages),
        robot=robot,
        step=step,
        transcription=problem,
        w=w,
        lam_w=lam_w,
        lam_g=lam_g,
    ))


def detect_phases(trajectory: Trajectory, robot: Robot | None = None,
                  shortest: float = SHORTEST_DETECTED_PHASE) -> tuple[tuple[int, ...], np.ndarray]:
    """The phases of constant friction sign of a trajectory (docs/model.md §10).

    Parameters
    ----------
    trajectory : Solution or object with ``states_at(t)`` and ``.step``
        Usually the smooth-sign optimum that starts the exact-friction solve.
    robot : Robot, optional
        The friction argument; default ``trajectory.robot``.
    shortest : float
        Runs of one sign shorter than this fraction of the step are merged into their
        neighbours (0 to 0.5).

    Returns
    -------
    signs : tuple of int
        ``+1`` / ``−1`` per phase, first to last; empty when ``|v|`` never exceeds
        :data:`RESTING_VELOCITY` (no friction acts: exact and smooth are the same).
    bounds : ndarray, shape (P + 1,)
        Phase boundaries as fractions of the step, from 0 to 1.
    """
    shortest = check_real("shortest", shortest, 0.0, 0.5)
    robot = trajectory.robot if robot is None else robot
    duration = duration_of(trajectory, "trajectory")
    t = np.linspace(0.0, duration, DETECTION_SAMPLES)
    state, jerk = trajectory.states_at(t)
    velocity = for_robot(robot).evaluate(state, jerk, robot)["friction_velocity"]
    moving = np.abs(velocity) > RESTING_VELOCITY
    if not moving.any():
        return (), np.array([0.0, 1.0])
    # a sample at rest takes the sign of the last moving one (the first moving one at the start)
    index = np.maximum.accumulate(np.where(moving, np.arange(velocity.size), -1))
    index[index < 0] = np.flatnonzero(moving)[0]
    sign = np.where(velocity[index] >= 0, 1, -1)
    change = np.flatnonzero(np.diff(sign)) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [sign.size - 1]])
    runs = [[int(sign[a]), t[a] / duration, t[b] / duration] for a, b in zip(starts, stops)]
    runs[-1][2] = 1.0
    while len(runs) > 1:
        lengths = [stop - begin for _, begin, stop in runs]
        index = int(np.argmin(lengths))
        if lengths[index] >= shortest:
            break
        if index == 0:
            runs[1][1] = 0.0
        elif index == len(runs) - 1:
            runs[-2][2] = 1.0
        else:
            runs[index - 1][2] = runs[index + 1][1] = (runs[index][1] + runs[index][2]) / 2
        del runs[index]
        merged = [runs[0]]
        for run in runs[1:]:
            if run[0] == merged[-1][0]:
                merged[-1][2] = run[2]
            else:
                merged.append(run)
        runs = merged
    return tuple(run[0] for run in runs), np.array([0.0] + [run[2] for run in runs])


def phase_mesh(bounds: np.ndarray, intervals: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """``intervals`` shared among the phases by duration (at least :data:`PHASE_INTERVALS` each),
    graded within each phase as Chebyshev nodes, ``(1 − cos(π u)) / 2``: the junctions and
    torque-limit arcs of exact friction sit at the phase ends (docs/model.md §10).

    ``bounds``: the phase boundaries as fractions of the step, from 0 to 1 (as
    :func:`detect_phases` gives them). Returns the normalized mesh (``intervals`` intervals, more
    when the phases' :data:`PHASE_INTERVALS` need them) and the node indices where the phases
    start and end (:attr:`ocp.collocation.Phases.nodes`)."""
    spans = np.diff(bounds)
    counts = np.maximum(PHASE_INTERVALS, np.floor(spans * intervals).astype(int))
    while counts.sum() < intervals:
        counts[np.argmax(spans * intervals - counts)] += 1
    nodes = [0.0]
    for begin, span, count in zip(bounds[:-1], spans, counts):
        nodes.extend(begin + span * (1 - np.cos(np.pi * np.arange(1, count + 1) / count)) / 2)
    nodes[-1] = 1.0
    return np.array(nodes), tuple(int(v) for v in np.concatenate([[0], np.cumsum(counts)]))


def acceleration_jumps(solution: Solution) -> np.ndarray:
    """The mesh intervals inside which the accelerations of a solution jump, shape ``(N,)`` bool.

    A jump of ``ẍ`` or ``ÿ`` (the end of a torque-limit arc, a junction onto ``v = 0``) that
    falls inside an interval is spread over it by the constant jerk: the change across the
    interval is then at least :data:`JUMP_FRACTION` of the largest acceleration and
    :data:`JUMP_RATIO` times the median change, however short the interval.
    """
    _, _, jerks = solution.transcription.layout.unpack(solution.w)
    mesh = solution.mesh_times
    change = (np.abs(jerks) * np.diff(mesh)).max(axis=0)                 # (N,) [m/s²]
    state, _ = solution.states_at(mesh)
    scale = np.abs(state[[STATE.index("xdd"), STATE.index("ydd")]]).max()
    return (change > JUMP_FRACTION * scale) & (change > JUMP_RATIO * np.median(change))


def _solve_exact(shape: _Shape, intervals: int, source: Any, spent: Solution | None
                 ) -> Solution:
    """Exact friction: phases read from ``source`` (an exact Solution's own, or detected on a
    smooth one), switch times free; then the intervals where the accelerations jump are split,
    :func:`_resolve_jumps`. ``spent``: the smooth solve of this call, whose stages, iterations
    and times are added (``None`` for a start from an exact solution).

    A converged exact ``source`` of the same robot and NLP options (:func:`_reusable_phases`, a
    neighbouring step in a sweep) is first re-solved on its own NLP: the same phases (signs
    and mesh nodes) on the same normalized mesh, with its multipliers; the phase durations are
    variables, so the step's new ``T`` and switch times need no new mesh, and nothing is built.
    Only when that does not converge is the phase mesh rebuilt from ``source``'s switch times
    (that solve's stages and times then count too)."""
    if _reusable_phases(shape, source):
        problem = source.transcription
        solution = _solve_once(shape, problem.mesh, problem.phases, source,
                               [shape.robot.friction_smoothing])
        if solution.converged:
            return _resolve_jumps(solution)
        spent = solution            # its stages and times count, then the phase mesh is rebuilt
    if isinstance(source, Solution) and source.friction_sign == "exact":
        signs = source.phase_signs
        bounds = (source.mesh_times[list(source.transcription.phases.nodes)]
                  / source.step.duration)
    else:
        signs, bounds = detect_phases(source, shape.robot)
        if not signs:       # the joint never moves: no friction acts, the smooth solve is exact
            return source
    mesh, nodes = phase_mesh(bounds, intervals)
    solution = _solve_once(shape, mesh, Phases(signs, nodes), source,
                           [shape.robot.friction_smoothing])
    return _resolve_jumps(solution if spent is None else _after(spent, solution))


def _reusable_phases(shape: _Shape, source: Any) -> bool:
    """Whether ``source`` is a converged exact-friction :class:`Solution` of this robot whose NLP
    (collocation, constraint points, Ipopt options) this solve can take as it is."""
    if not (is_warm_start(source, shape.robot) and source.friction_sign == "exact"):
        return False
    problem = source.transcription
    return (problem.collocation.scheme == shape.scheme
            and problem.collocation.degree == shape.degree
            and problem.constraint_points == shape.constraint_points
            and problem.ipopt_options == dict(shape.options)
            and problem.constraints == imposed_constraints(shape.robot))


def _resolve_jumps(solution: Solution) -> Solution:
    """Split every interval inside which the accelerations jump (:func:`acceleration_jumps`)
    into :data:`JUMP_SPLIT` equal parts and solve again from the last solution (its states, not
    its multipliers: the NLP is another), until none is left
    that is longer than :data:`JUMP_WIDTH` ``T``, or for :data:`JUMP_ROUNDS` rounds. Each round
    divides the width of the interval holding a jump, and with it the ``O(h)`` error the jump
    leaves in ``J``, by :data:`JUMP_SPLIT`. A re-solve that fails keeps the last solution."""
    for _ in range(JUMP_ROUNDS):
        if not solution.converged:
            break
        widths = np.diff(solution.mesh_times) / solution.step.duration
        split = acceleration_jumps(solution) & (widths > JUMP_WIDTH)
        again = _split_and_resolve(solution, split, JUMP_SPLIT) if split.any() else None
        if again is None:
            break
        solution = again
    return solution


def checked(solution: Solution) -> Solution:
    """``solution`` with its dense constraint check filled in and ``success`` set from it.

    Parameters
    ----------
    solution : Solution
        A solve's result; its :attr:`Solution.constraint_max` is (re)computed on
        :data:`DENSE_CHECK_POINTS` times per interval.

    Returns
    -------
    Solution
        A copy: ``success`` means Ipopt converged and no constraint is violated on the check.
    """
    constraints, against = solution._interval_check(DENSE_CHECK_POINTS)
    solution = dataclasses.replace(
        solution, constraint_max=constraints.max(axis=1),
        direction_max=None if solution.friction_sign == "smooth" else float(against.max()))
    return dataclasses.replace(solution, success=solution.converged and not solution.violations)


def _repaired(solution: Solution, graded: bool = False) -> Solution:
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
    again = _resolve_finer(solution, finer)
    return solution if again is None else again


def _split_and_resolve(solution: Solution, which: np.ndarray, parts: int) -> Solution | None:
    """Split the intervals ``which`` into ``parts`` and solve again from ``solution``
    (:func:`_resolve_finer`)."""
    return _resolve_finer(solution, split_intervals(solution.transcription.mesh, which, parts))


def _resolve_finer(solution: Solution, finer: np.ndarray) -> Solution | None:
    """Solve again from ``solution`` on the normalized mesh ``finer``, with the stages,
    iterations and times of both solves added up; ``None`` if the mesh would exceed
    :data:`MAX_INTERVALS` or the re-solve does not converge."""
    if finer.size - 1 > MAX_INTERVALS:
        return None
    again = resolve_on_mesh(solution, finer)
    return _after(solution, again) if again.converged else None


def _after(earlier: Solution, later: Solution) -> Solution:
    """``later`` with the stages, iterations and times of ``earlier`` (the same call) added."""
    return dataclasses.replace(
        later, stages=earlier.stages + later.stages,
        iterations=earlier.iterations + later.iterations,
        solve_time=earlier.solve_time + later.solve_time,
        build_time=earlier.build_time + later.build_time)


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
        return _solve_once(_Shape(solution.problem, method), nodes,
                           Phases(problem.phases.signs, phase_nodes),
                           solution if guess is None else guess,
                           [solution.robot.friction_smoothing])
    return solve(solution.problem.replace(friction_sign="smooth"), method,
                 initial_guess=solution if guess is None else guess)


__all__ = ["FRICTION_SIGNS", "SolveError", "acceleration_jumps", "default_continuation",
           "detect_phases", "graded_parts", "is_warm_start", "phase_mesh", "repair_dense",
           "resolve_on_mesh", "solve", "solve_with", "spread_starts"]
