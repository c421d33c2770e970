"""Exact Coulomb friction: phases of constant sign, their mesh, the exact solve and the rounds
that split the intervals where the accelerations jump (docs/model.md §10)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .phases import STICK, Phases
from .model import STATE, for_robot, friction_acts
from .checks import check_flag, check_real
from .parameters import Robot
from .solution import Solution
from .trajectory import Trajectory, duration_of

from .mesh_repair import split_and_resolve
from .one_mesh import SolveShape, after, is_warm_start, same_settings, solve_on_mesh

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


STICKING_SMOOTHING = 3.0
"""``|v|`` at or below this many friction smoothings ``ε`` counts as at rest for the detection of
stick phases: below it the smooth friction ``F_c tanh(v / ε)`` is off its bound (by more than
0.5 %), the smoothed model's stiction."""


SHORTEST_DETECTED_PHASE = 0.02
"""A run of one sign shorter than this fraction of the step (read from the smooth solution) is
merged into its neighbours: the smooth optimum's creep at ``|v| ≈ ε`` flickers in sign."""


def detect_phases(trajectory: Trajectory, robot: Robot | None = None,
                  shortest: float = SHORTEST_DETECTED_PHASE, stick: bool = False,
                  rest_speed: float | None = None) -> tuple[tuple[int, ...], np.ndarray]:
    """The phases of constant friction sign of a trajectory, and with ``stick`` its stick
    phases (docs/model.md §10).

    Parameters
    ----------
    trajectory : Solution or object with ``states_at(t)`` and ``.step``
        Usually the smooth-sign optimum that starts the exact-friction solve.
    robot : Robot, optional
        The friction argument; default ``trajectory.robot``.
    shortest : float
        Runs of one sign shorter than this fraction of the step are merged into their
        neighbours (0 to 0.5), except a sliding run next to a stick phase (the motion between
        two rests, say).
    stick : bool
        Also stick phases (sign 0): where the joint rests (``|v| <= rest_speed``) and the
        friction can hold the whole load along the leg, ``|f − f_f| < F_c``. Where the load is
        larger, a stuck joint's friction would sit at its bound against the load, which a
        sliding phase of that sign also gives at rest, and without forbidding motion; those
        samples take the sign of their neighbours as without ``stick``.
    rest_speed : float or None
        ``|v|`` [m/s] at or below which the joint rests, for ``stick``; default
        :data:`STICKING_SMOOTHING` ``ε`` (a smooth solution's stiction).

    Returns
    -------
    signs : tuple of int
        ``+1`` / ``−1`` per sliding phase and ``0`` per stick phase, first to last; empty when
        nothing sticks and ``|v|`` never exceeds :data:`RESTING_VELOCITY` (no friction acts:
        exact and smooth are the same).
    bounds : ndarray, shape (P + 1,)
        Phase boundaries as fractions of the step, from 0 to 1.
    """
    shortest = check_real("shortest", shortest, 0.0, 0.5)
    stick = check_flag("stick", stick)
    robot = trajectory.robot if robot is None else robot
    rest_speed = (STICKING_SMOOTHING * robot.friction_smoothing if rest_speed is None
                  else check_real("rest_speed", rest_speed, 0.0, unit="m/s"))
    duration = duration_of(trajectory, "trajectory")
    t = np.linspace(0.0, duration, DETECTION_SAMPLES)
    state, jerk = trajectory.states_at(t)
    values = for_robot(robot).evaluate(state, jerk, robot)
    velocity = values["friction_velocity"]
    load = values["prismatic_force"] - values["friction_force"]          # along the leg [N]
    stuck = stick and friction_acts(robot)
    stuck = stuck & (np.abs(velocity) <= rest_speed) & (np.abs(load) < robot.friction_force)
    moving = (np.abs(velocity) > RESTING_VELOCITY) & ~stuck
    if not moving.any() and not np.any(stuck):
        return (), np.array([0.0, 1.0])
    # a sample at rest takes the sign of the last moving one (the first moving one at the start)
    index = np.maximum.accumulate(np.where(moving, np.arange(velocity.size), -1))
    index[index < 0] = np.flatnonzero(moving)[0] if moving.any() else 0
    sign = np.where(stuck, STICK, np.where(velocity[index] >= 0, 1, -1))
    change = np.flatnonzero(np.diff(sign)) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [sign.size - 1]])
    runs = [[int(sign[a]), t[a] / duration, t[b] / duration] for a, b in zip(starts, stops)]
    runs[-1][2] = 1.0
    while len(runs) > 1:
        # a sliding run next to a stick phase is motion, not creep: it is kept (merged into the
        # stick phase it would force the joint to rest where it moves)
        lengths = [np.inf if sign != STICK and STICK in [other[0] for other in
                                                           runs[max(k - 1, 0):k + 2]]
                   else stop - begin for k, (sign, begin, stop) in enumerate(runs)]
        short = int(np.argmin(lengths))
        if lengths[short] >= shortest:
            break
        if short == 0:
            runs[1][1] = 0.0
        elif short == len(runs) - 1:
            runs[-2][2] = 1.0
        else:
            runs[short - 1][2] = runs[short + 1][1] = (runs[short][1] + runs[short][2]) / 2
        del runs[short]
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


def solve_exact(shape: SolveShape, intervals: int, source: Any, spent: Solution | None,
                reuse: bool = True) -> Solution:
    """Exact friction: phases read from ``source`` (an exact Solution's own, or detected on a
    smooth one), switch times free; then the intervals where the accelerations jump are split,
    :func:`resolve_jumps`. ``spent``: the smooth solve of this call, whose stages, iterations
    and times are added (``None`` for a start from an exact solution).

    A converged exact ``source`` of the same robot and NLP options (:func:`reusable_phases`, a
    neighbouring step in a sweep) is first re-solved on its own NLP: the same phases (signs
    and mesh nodes) on the same normalized mesh, with its multipliers; the phase durations are
    variables, so the step's new ``T`` and switch times need no new mesh, and nothing is built.
    Only when that does not converge (or with ``reuse=False``: the phases carried to a mesh of
    ``intervals``) is the phase mesh rebuilt from ``source``'s switch times (that solve's
    stages and times then count too)."""
    if reuse and reusable_phases(shape, source):
        problem = source.transcription
        solution = solve_on_mesh(shape, problem.mesh, problem.phases, source,
                                 [shape.robot.friction_smoothing])
        if solution.converged:
            return stick_where_resting(shape, intervals, resolve_jumps(solution))
        spent = solution            # its stages and times count, then the phase mesh is rebuilt
    if isinstance(source, Solution) and source.transcription.phases is not None and (
            shape.method.stick_phases or STICK not in source.phase_signs):  # exact friction
        signs = source.phase_signs
        bounds = (source.mesh_times[list(source.transcription.phases.nodes)]
                  / source.step.duration)
    else:
        signs, bounds = detect_phases(source, shape.robot, stick=shape.method.stick_phases)
        if not signs:       # the joint never moves: no friction acts, the smooth solve is exact
            return source
    mesh, nodes = phase_mesh(bounds, intervals)
    solution = solve_on_mesh(shape, mesh, Phases(signs, nodes), source,
                             [shape.robot.friction_smoothing])
    return stick_where_resting(shape, intervals,
                               resolve_jumps(solution if spent is None else after(spent, solution)))


EXACT_REST_SPEED = 1e-6
"""``|v|`` [m/s] at or below which the joint of an exact-friction solution rests, for
:func:`stick_where_resting` (the dense check's tolerance on the friction direction)."""


def stick_where_resting(shape: SolveShape, intervals: int, solution: Solution) -> Solution:
    """With ``method.stick_phases``: where a converged exact solution rests (``|v| <=``
    :data:`EXACT_REST_SPEED`) while the friction could hold the whole load along the leg (a
    stick phase would need less motor force there, :func:`detect_phases` with ``stick``), its
    phases are detected again with stick phases, solved from it, and the better of the two
    kept (:attr:`Solution.rank`: a feasible end before an infeasible one, then the lower
    objective; the stages and times of both count). The smooth start creeps where the exact optimum rests, so this finds stick phases
    that the first detection cannot. Otherwise ``solution`` as it is."""
    if not (shape.method.stick_phases and solution.converged
            and solution.friction_sign == "exact"):
        return solution
    signs, bounds = detect_phases(solution, shape.robot, stick=True, rest_speed=EXACT_REST_SPEED)
    if STICK not in signs or signs == solution.phase_signs:
        return solution
    mesh, nodes = phase_mesh(bounds, intervals)
    again = resolve_jumps(solve_on_mesh(shape, mesh, Phases(signs, nodes), solution,
                                        [shape.robot.friction_smoothing]))
    return after(solution, again) if again.rank < solution.rank else after(again, solution)


def reusable_phases(shape: SolveShape, source: Any) -> bool:
    """Whether ``source`` is a converged exact-friction :class:`Solution` of this robot whose NLP
    (collocation, constraint points, Ipopt options; no stick phase where ``method.stick_phases``
    is off) this solve can take as it is."""
    if not (is_warm_start(source, shape.robot) and source.friction_sign == "exact"):
        return False
    if not shape.method.stick_phases and STICK in source.phase_signs:
        return False
    return same_settings(shape, source.transcription)


def resolve_jumps(solution: Solution) -> Solution:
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
        again = split_and_resolve(solution, split, JUMP_SPLIT) if split.any() else None
        if again is None:
            break
        solution = again
    return solution


__all__ = ["DETECTION_SAMPLES", "EXACT_REST_SPEED", "JUMP_FRACTION", "JUMP_RATIO", "JUMP_ROUNDS",
           "JUMP_SPLIT", "JUMP_WIDTH", "PHASE_INTERVALS", "RESTING_VELOCITY",
           "SHORTEST_DETECTED_PHASE", "STICKING_SMOOTHING", "acceleration_jumps", "detect_phases",
           "phase_mesh", "resolve_jumps", "reusable_phases", "solve_exact", "stick_where_resting"]
