"""One solve on one mesh: the initial guess, Ipopt through the smoothing stages, the dense check.

The core that :func:`ocp.solve`, the dense repair (:mod:`ocp.mesh_repair`) and exact friction
(:mod:`ocp.exact`) call for every NLP they solve.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import ipopt
from .collocation import Phases, Transcription, transcription
from .integrals import GAP_NAMES, integral_failures, integral_gap
from .model import STATE, friction_acts, imposed_constraints
from .method import DirectCollocation
from .parameters import Robot, Step
from .problem import HoldsProblem, Problem
from .solution import (DENSE_CHECK_POINTS, START_DEFAULT, START_OWN, START_OWN_PRIMAL,
                       START_READ, Solution, Stage)
from .trajectory import Trajectory, duration_of, has_states, states_of


GUESS_SAMPLES = 4001
"""Samples taken of an initial guess that has ``sample(n)`` but no ``states_at``."""


def initial_from_samples(problem: Transcription, step: Step, samples: Mapping[str, Any]
                          ) -> np.ndarray:
    """A decision vector interpolated from sampled trajectories (``t`` and the states)."""
    missing = [name for name in ("t",) + STATE if name not in samples]
    if missing:
        raise ValueError(f"initial guess is missing {missing}: give t and {STATE}")
    for name in ("t",) + STATE:
        shape = np.shape(samples[name])
        if len(shape) != 1:
            raise ValueError(f"initial guess {name} has shape {shape}: expected one dimension, "
                             f"(K,) samples at the K times t")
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


def initial_from_states(problem: Transcription, step: Step, guess: Trajectory) -> np.ndarray:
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


def default_samples(step: Step, robot: Robot, height: float | None) -> dict[str, np.ndarray]:
    """Uniform walk at a constant height (``height`` or 1.25 ``height_min``)."""
    t = np.linspace(0.0, step.duration, 3)
    level = height if height is not None else 1.25 * robot.height_min
    zeros = np.zeros_like(t)
    return {"t": t, "x": step.length * (t / step.duration - 0.5), "y": zeros + level,
            "xd": zeros + step.length / step.duration, "yd": zeros, "xdd": zeros, "ydd": zeros}


def initial_guess_vector(problem: Transcription, step: Step, robot: Robot, height: float | None,
                   guess: Any, same_problem: tuple[str, bool]
                   ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Decision vector and, for a neighbour of the same problem, its multipliers."""
    if guess is None:
        return initial_from_samples(problem, step, default_samples(step, robot, height)), None, None
    if isinstance(guess, Solution) and guess.transcription is problem:
        w = guess.w.copy()
        if problem.layout.phases:      # the phase durations fill this step's time, Σ D_p = T
            w[problem.layout.size - problem.layout.phases:] *= step.duration / guess.step.duration
        if (guess.cost, guess.periodic_vertical_velocity) == same_problem and guess.height == height:
            return w, guess.lam_w.copy(), guess.lam_g.copy()
        return w, None, None
    if has_states(guess):
        return initial_from_states(problem, step, guess), None, None
    if callable(getattr(guess, "sample", None)):   # results that predate states_at
        return initial_from_samples(problem, step, guess.sample(GUESS_SAMPLES)), None, None
    if isinstance(guess, Mapping):
        return initial_from_samples(problem, step, guess), None, None
    raise ValueError(f"initial_guess = {type(guess).__name__}: pass a Solution, an object with "
                     f"states_at(t) and .step, a result with sample(n), or a mapping of arrays "
                     f"t, {', '.join(STATE)}")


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


@dataclasses.dataclass(frozen=True)
class SolveShape(HoldsProblem):
    """What one solve is about, besides its mesh and its start (checked by :func:`solve`)."""

    problem: Problem
    method: DirectCollocation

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


def solve_on_mesh(shape: SolveShape, nodes: np.ndarray, phases: Phases | None,
                  initial_guess: Any, smoothings: Sequence[float]) -> Solution:
    """Ipopt on one mesh, through the smoothing stages (one stage with exact friction)."""
    step, robot, height = shape.step, shape.robot, shape.height
    built = time.perf_counter()
    problem = transcription(nodes, shape.scheme, shape.degree, robot.friction,
                            shape.constraint_points, shape.options, imposed_constraints(robot),
                            phases, shape.problem.terms)
    w, lam_w, lam_g = initial_guess_vector(problem, step, robot, height, initial_guess,
                                           (shape.cost, shape.periodic_vertical_velocity))
    start = (START_DEFAULT if initial_guess is None else START_OWN if lam_w is not None
             else START_OWN_PRIMAL if getattr(initial_guess, "transcription", None) is problem
             else START_READ)
    use = pick_solver(shape, phases, len(nodes) - 1)
    if use == "fatrop":
        solver = problem.fatrop_solver(dropped_rows(height))
    else:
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
        arguments: dict[str, Any] = {"x0": w, "p": problem.parameters(p), "lbx": lbx,
                                     "ubx": ubx, "lbg": lbg, "ubg": ubg}
        if lam_w is not None:
            arguments.update(lam_x0=lam_w, lam_g0=lam_g)
        while True:
            started = time.perf_counter()
            result, stats = ipopt.run(solver, shape.options, **arguments)
            stages.append(Stage(0.0 if phases is not None else float(epsilon),
                                str(stats["return_status"]), int(stats["iter_count"]),
                                time.perf_counter() - started, use))
            if use == "ipopt" or stats["return_status"] == ipopt.SUCCESS:
                break
            # fatrop did not converge: Ipopt from the same start (this stage's x0 and duals)
            built = time.perf_counter()
            use, solver = "ipopt", problem.solver(warm=lam_w is not None)
            build_time += time.perf_counter() - built
        w = np.asarray(result["x"]).ravel()
        lam_w = np.asarray(result["lam_x"]).ravel()
        lam_g = np.asarray(result["lam_g"]).ravel()
    if not stages or lam_w is None or lam_g is None:      # no stage ran
        raise ValueError(f"smoothings = {smoothings!r}: expected one or more friction smoothings "
                         f"[m/s]")

    p = np.concatenate([robot.vector(), step.vector(), weights])
    energy, torque_change, custom = (float(v) for v in problem.costs(w, p))
    return checked(Solution(
        success=False,
        status=stages[-1].status,
        converged=stages[-1].status == ipopt.SUCCESS,
        energy=energy,
        torque_change=torque_change,
        custom_cost=custom if shape.problem.terms.cost is not None else None,
        problem=shape.problem,
        iterations=sum(stage.iterations for stage in stages),
        solve_time=sum(stage.solve_time for stage in stages),
        build_time=build_time,
        stages=tuple(stages),
        transcription=problem,
        w=w,
        lam_w=lam_w,
        lam_g=lam_g,
        start=start,
    ))


def same_settings(shape: SolveShape, problem: Transcription) -> bool:
    """Whether ``problem`` (a guess's NLP) has this solve's collocation scheme and degree,
    constraint points, Ipopt options and imposed rows, so that the solve can take it as it is."""
    return (problem.collocation.scheme == shape.scheme
            and problem.collocation.degree == shape.degree
            and problem.constraint_points == shape.constraint_points
            and problem.ipopt_options == dict(shape.options)
            and problem.constraints == imposed_constraints(shape.robot))


def smoothing_matters(problem: Problem) -> bool:
    """Whether the friction smoothing ``ε`` changes the NLP of ``problem``, so that the default
    continuation over ``ε`` can lead its solve somewhere. Not at a constant height where the
    friction acts on ``ẏ cos θ`` (the paper's law) or there is no friction: ``ẏ ≡ 0`` there,
    the smooth sign ``tanh(0 / ε) = 0`` for every ``ε``, and each stage would solve the same NLP
    again."""
    robot = problem.robot
    return friction_acts(robot) and not (problem.height is not None and robot.friction == "paper")


def pick_solver(shape: SolveShape, phases: Phases | None, intervals: int) -> str:
    """The NLP solver of one solve on one mesh of ``intervals`` intervals
    (:attr:`DirectCollocation.solver`).

    ``"auto"`` takes fatrop for a smooth-sign NLP at a constant height where the smoothing does
    not matter (:func:`smoothing_matters`: the paper's friction law) with Ipopt's options left
    at their defaults, on a mesh of at most :data:`FATROP_MAX_INTERVALS` intervals, where it
    reaches Ipopt's optimum in fewer, cheaper iterations (benchmarks/solvers.py), and Ipopt for
    the rest: a finer mesh (there fatrop stops at its iteration cap at 100 and 125 mm and hands
    over to Ipopt, or is slower than Ipopt where it converges), a free height (its continuation needs
    Ipopt's adaptive barrier, without which fatrop ends at other local optima), exact
    friction's phase NLPs (fatrop takes several times Ipopt's iterations there, even from the
    converged neighbour), the joint's friction at a constant height (fatrop ends within 1e-8 of
    Ipopt's J, but the exact-friction solve that starts from it can then end elsewhere), and any
    solve given Ipopt options (they are asked of Ipopt).
    """
    asked = shape.method.solver
    if asked != "auto":
        return asked
    if (phases is None and shape.height is not None and not shape.method.ipopt_options
            and not smoothing_matters(shape.problem) and intervals <= FATROP_MAX_INTERVALS):
        return "fatrop"
    return "ipopt"


FATROP_MAX_INTERVALS = 48
"""The finest mesh on which ``solver="auto"`` takes fatrop: on the paper's constant heights it
converges in 7 to 8 iterations up to 52 intervals and stops at its iteration cap from 56
intervals at 100 mm and 60 at 125 mm (benchmarks/RESULTS.md, "fatrop on finer meshes")."""


def dropped_rows(height: float | None) -> tuple[str, ...]:
    """Boundary rows a stage-wise NLP leaves out: at a constant height ``y ≡ h`` and ``ẏ ≡ 0``
    hold ``y(T) = y(0)`` and ``ẏ(T) = ẏ(0)`` already (:meth:`Transcription.fatrop_solver`)."""
    return ("y_periodic", "yd_periodic") if height is not None else ()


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
        A copy: ``success`` means Ipopt converged, no constraint is violated on the check, and
        the reported J are the walk's integrals (:attr:`Solution.integral_gap`).
    """
    constraints, against = solution._interval_check(DENSE_CHECK_POINTS)
    solution = dataclasses.replace(
        solution, constraint_max=constraints.max(axis=1),
        direction_max=None if solution.friction_sign == "smooth" else float(against.max()))
    gaps = None
    if solution.converged:
        found = integral_gap(solution)
        gaps = np.array([found[name] for name in GAP_NAMES])
    return dataclasses.replace(solution, integral_gap=gaps,
                               success=solution.feasible and not integral_failures(gaps))


def after(earlier: Solution, later: Solution) -> Solution:
    """``later`` with the stages, iterations and times of ``earlier`` (the same call) added."""
    return dataclasses.replace(
        later, stages=earlier.stages + later.stages,
        iterations=earlier.iterations + later.iterations,
        solve_time=earlier.solve_time + later.solve_time,
        build_time=earlier.build_time + later.build_time)


__all__ = ["FATROP_MAX_INTERVALS", "GUESS_SAMPLES", "SolveShape", "after", "checked", "default_samples", "dropped_rows",
           "pick_solver", "same_settings", "smoothing_matters",
           "initial_from_samples", "initial_from_states", "initial_guess_vector", "is_warm_start",
           "solve_on_mesh"]
