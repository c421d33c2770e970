"""The exact-sign NLP of the gene refinement: phases of constant friction sign (docs/model.md §12).

For a result whose ``J_CE`` uses ``sgn`` (:attr:`ga.Result.exact_sign`), :func:`ga.refine_genes`
minimizes that exact ``J_CE`` over the genes and the switch times, the collocation's finite
elements with switch detection (docs/model.md §10) carried over to the gene space:

- the step is cut into phases ``[0, t_1], [t_1, t_2], …, [t_S, T]`` at the sign changes of the
  friction argument ``q`` found at the start genes; the switch times ``t_i`` are decision
  variables with ``q(t_i) = 0`` and ``0 ≤ t_1 ≤ … ≤ t_S ≤ T``;
- phase ``k`` has the fixed friction sign ``σ_k`` (alternating), and ``σ_k q ≥ 0`` is imposed at
  :data:`SIGN_POINTS` points inside it (and at ``0`` and ``T``), so the fixed sign is the
  friction's own sign there (up to the creep, :data:`CREEP_VELOCITY`);
- the cost is a Gauss-Legendre quadrature of the signed integrand (``ocp.Model.signed_point``)
  on :data:`COST_INTERVALS` equal sub-intervals of every phase, whose ends move with the
  ``t_i``: the integrand is smooth inside each sub-interval, and ``J`` is smooth in the
  variables;
- the path constraints (with the phase's sign in the motor torque) hold on points spread over
  every phase, as many in all as ``[ga] refine_constraint_points``.

That grid's NLP is :class:`PhaseNLP`, also on a working set of its grid points (slots whose
phase fractions are parameters), which ``ga.refine_genes`` solves first (:mod:`ga.working_set`,
docs/model.md §12).

No ``ε`` enters: there is no smoothing to continue from, and no stiffness (docs/model.md §12
says why the smooth continuation is not used here). A switch that reaches ``0`` or ``T``, or
two that meet, leave the phase structure: the round is then solved again without them
(:func:`merged`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from ocp import ipopt
from ocp.model import CONSTRAINTS, model
from ocp.parameters import ROBOT_PARAMETERS, Step

from .fitness import evaluate_model
from .genes import Polynomials, interpolation_conditions, polynomials
from .quadrature import friction_argument, gauss_legendre
from .working_set import RefinementNLP, Series, grid_rows_function, slot_counts

DETECT_SAMPLES = 20000
"""Cells of the grid on which the phases of a gene vector are detected (:func:`phases`)."""

CREEP_VELOCITY = 1e-6
"""``|v|`` [m/s] up to which a sign excursion of the friction velocity is a phase's creep, not a
phase: the refined minimum CE rides at ``v ≈ 0`` for long stretches (friction carrying part of
the weight), and Ipopt holds ``σ q ≥ 0`` to about 1e-8 m²/s, so ``v`` dips across zero by
~3e-8 m/s there; ``sgn`` of such a dip is a matter of the solver's tolerance, not of the walk."""

SIGN_POINTS = 1000
"""Points per phase where ``σ_k q ≥ 0`` is imposed (equally spaced inside the phase)."""

COST_INTERVALS = 6
"""Equal Gauss-Legendre sub-intervals of every phase in the NLP's cost."""

MERGE_TOLERANCE = 1e-7
"""A switch within this fraction of ``T`` of ``0``, ``T`` or the next switch leaves the phase
structure (:func:`merged`)."""


def symbolic_states(coefficients_x: ca.SX, coefficients_y: ca.SX, t: Any, duration: float,
                    ) -> tuple[list[ca.SX], list[ca.SX]]:
    """``x, y, ẋ, ẏ, ẍ, ÿ`` and ``x⃛, y⃛`` at times ``t`` (row), from ascending coefficients."""
    s = t / duration
    rows: list[list[ca.SX]] = [[], []]
    for index, coefficients in enumerate((coefficients_x, coefficients_y)):
        current = [coefficients[k] for k in range(coefficients.numel())]
        for derivative in range(4):
            descending = ca.vertcat(*reversed(current))
            rows[index].append(ca.polyval(descending, s) / duration**derivative)
            current = [k * current[k] for k in range(1, len(current))]
    (x, xd, xdd, xddd), (y, yd, ydd, yddd) = rows
    return [x, y, xd, yd, xdd, ydd], [xddd, yddd]


def symbolic_polynomials(genes: list[Any], step: Step, periodic: bool) -> Any:
    """``states(t) -> (state (6, n), jerk (2, n))`` of the gene polynomials, ``genes`` symbols."""
    x_rows, x_values, y_rows, y_values = interpolation_conditions(genes, step, periodic)
    coefficients_x = ca.solve(ca.vertcat(*[ca.horzcat(*r) for r in x_rows]), ca.vertcat(*x_values))
    coefficients_y = ca.solve(ca.vertcat(*[ca.horzcat(*r) for r in y_rows]), ca.vertcat(*y_values))

    def states(t: Any) -> tuple[ca.SX, ca.SX]:
        rows, jerks = symbolic_states(coefficients_x, coefficients_y, t, step.duration)
        return ca.vertcat(*rows), ca.vertcat(*jerks)

    return states


def phases(poly: Polynomials, robot: Any, samples: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """Sign changes of the friction velocity ``v`` inside ``(0, T)`` and the sign of every phase.

    A sample with ``|v| <=`` :data:`CREEP_VELOCITY` takes the sign of the last sample before it
    that moved (the first that moves, at the start), as the collocation's phase detection does
    (``ocp.solver.detect_phases``): an excursion that never leaves that band is the creep of a
    phase (``σ q ≥ 0`` held to the solver's tolerance), not a phase of its own.

    Parameters
    ----------
    poly : Polynomials
        One trajectory.
    robot : Robot
        Its friction argument (``"paper"`` or ``"joint"``) gives ``v``, the model's
        ``friction_velocity``.
    samples : int
        Cells of the uniform detection grid over ``[0, T]``.

    Returns
    -------
    switch_times : ndarray, shape (S,)
        Roots of ``q`` [s] (bisection between the two moving samples around each change), in
        time order; none within :data:`MERGE_TOLERANCE` of ``0`` or ``T`` (:func:`merged`).
    signs : tuple of S + 1 ints
        ``±1``: the sign of ``v`` in each phase, alternating; ``(0,)`` when ``v`` never leaves
        the band (no friction acts, as ``sgn(0) = 0`` and ``ocp.solver.detect_phases``).
    """
    duration, friction = poly.duration, robot.friction
    grid = np.linspace(0.0, duration, samples + 1)

    def q_at(t: np.ndarray) -> np.ndarray:
        return friction_argument(*poly.states(np.atleast_1d(t))[0][0], friction=friction)[0]

    state, jerk = poly.states(grid)
    velocity = evaluate_model(model(friction, False), state, jerk, robot,
                              ("friction_velocity",))["friction_velocity"][0]
    moving = np.abs(velocity) > CREEP_VELOCITY
    if not moving.any():    # at rest throughout: no friction acts (sgn 0, detect_phases' "()")
        return np.empty(0), (0,)
    index = np.maximum.accumulate(np.where(moving, np.arange(grid.size), -1))
    index[index < 0] = np.flatnonzero(moving)[0]
    positive = velocity[index] > 0
    cells = np.flatnonzero(positive[:-1] != positive[1:])
    times = []
    for cell in cells:
        low, high = grid[index[cell]], grid[cell + 1]      # the last moving sample before
        for _ in range(60):
            middle = 0.5 * (low + high)
            if (q_at(middle)[0] > 0) == positive[cell]:
                low = middle
            else:
                high = middle
        times.append(0.5 * (low + high))
    sign = 1 if positive[0] else -1
    signs = tuple(sign * (-1) ** k for k in range(len(times) + 1))
    return merged(np.asarray(times, dtype=float), signs, duration)


def merged(switch_times: np.ndarray, signs: tuple[int, ...], duration: float,
           ) -> tuple[np.ndarray, tuple[int, ...]]:
    """The phase structure without switches at ``0`` or ``T`` or that met another.

    A switch at ``0`` (``T``) removes the first (last) phase; two switches that meet remove the
    phase between them, and its neighbours (of the same sign) become one.

    Parameters
    ----------
    switch_times : ndarray, shape (S,)
        Switch times of a solution [s], ordered.
    signs : tuple of S + 1 ints
        The phases' signs.
    duration : float
        ``T`` [s].

    Returns
    -------
    switch_times, signs
        The same when nothing merged.
    """
    tolerance = MERGE_TOLERANCE * duration
    times, signs_ = list(switch_times), list(signs)
    changed = True
    while changed and times:
        changed = False
        if times[0] <= tolerance:
            times.pop(0), signs_.pop(0)
            changed = True
        elif times[-1] >= duration - tolerance:
            times.pop(), signs_.pop()
            changed = True
        else:
            for i in range(len(times) - 1):
                if times[i + 1] - times[i] <= tolerance:
                    del times[i:i + 2]
                    del signs_[i + 1:i + 3]
                    changed = True
                    break
    return np.asarray(times, dtype=float), tuple(signs_)


def phase_energy(genes: np.ndarray, step: Step, robot: Any, periodic: bool,
                 intervals: int = 40, points: int = 10) -> tuple[float, tuple[int, ...]]:
    """``J_CE`` [N² m² s] of a gene vector with the friction's sign fixed per detected phase.

    The exact-friction problem's own cost (docs/model.md §10, §12): ``F_c`` with the phase's
    sign, also where the walk creeps inside the band of :data:`CREEP_VELOCITY`. Gauss-Legendre
    with ``points`` nodes on ``intervals`` equal sub-intervals of each phase of
    :func:`phases` (:data:`DETECT_SAMPLES` cells), independent of the NLP's quadrature.

    Returns
    -------
    energy : float
    signs : tuple of int
        The phases' signs.
    """
    poly = polynomials(genes, step, periodic)
    switch_times, signs = phases(poly, robot, DETECT_SAMPLES)
    ends = np.concatenate([[0.0], switch_times, [step.duration]])
    nodes, weights = gauss_legendre(points)
    signed = model(robot.friction, False)
    index = list(signed.signed_point.name_out()).index("energy_rate")
    total = 0.0
    for left, right, sign in zip(ends[:-1], ends[1:], signs):
        edges = np.linspace(left, right, intervals + 1)
        width = np.diff(edges)[:, None]
        t = (edges[:-1, None] + width * nodes).ravel()
        state, jerk = poly.states(t)
        values = signed.signed_mapped(t.size)(state[0], jerk[0], robot.vector(),
                                             np.full((1, t.size), float(sign)))
        total += float(np.asarray(values[index]).ravel() @ (width * weights).ravel())
    return total, signs


def constraint_points_per_phase(total: int, phases_: int) -> int:
    """Points of the path constraints in each phase (ends included), ``total`` in all."""
    return max(int(np.ceil(total / phases_)) + 1, 3)


@dataclass(frozen=True)
class PhaseNLP(RefinementNLP):
    """The exact-sign NLP of one phase structure (a :class:`ga.working_set.RefinementNLP`).

    Variables: the free genes, then the ``len(signs) − 1`` switch times. Rows: the path
    constraints and the sign conditions (``<= 0``), the ordering (``<= 0``), then the switch
    equations ``q(t_i) = 0``. Parameters: ``(scale, robot vector, fixed genes)``, the values
    of the genes that are not free in gene order (:func:`phase_parameters`), then, screened,
    the slots' phase fractions.

    Parameters
    ----------
    step : Step
        The step [m, s].
    friction : str
        ``robot.friction`` (the model).
    cost : str
        The cost minimized.
    points : int
        Gauss-Legendre points per sub-interval of the cost (the GA rule's ``points``).
    free : tuple of bool
        Per gene (:data:`ga.genes.GENE_NAMES`), whether it is a variable.
    signs : tuple of int
        The phases' friction signs (:func:`phases`).
    constraint_points : int
        Points of the path constraints over all phases
        (:func:`constraint_points_per_phase`).
    constraints : tuple of str
        The rows of :data:`ocp.CONSTRAINTS` imposed.
    periodic : bool
        The quartic ``y`` with ``ẏ(0) = ẏ(T)``.
    """

    step: Step
    friction: str
    cost: str
    points: int
    free: tuple[bool, ...]
    signs: tuple[int, ...]
    constraint_points: int
    constraints: tuple[str, ...] = CONSTRAINTS
    periodic: bool = False

    def graph(self) -> tuple[ipopt.SharedNLP, int, int]:
        """The NLP on the full grid (:func:`_phase_graph`)."""
        return _phase_graph(self)

    def screened(self, capacity: int) -> tuple[ipopt.SharedNLP, int, int]:
        """The NLP on a working set (:func:`_screened_graph`)."""
        return _screened_graph(self, capacity)

    def series(self) -> list[Series]:
        """The full grid's inequality rows (before the ordering) as series: every phase's path
        constraints one by one, then every moving phase's sign condition."""
        count = len(self.constraints)
        per_phase = constraint_points_per_phase(self.constraint_points, len(self.signs))
        fractions = np.linspace(0.0, 1.0, per_phase)
        series, offset = [], 0
        for _ in self.signs:
            for row in range(count):
                series.append(Series(offset + row + count * np.arange(per_phase), fractions))
            offset += count * per_phase
        for k, sign in enumerate(self.signs):
            if sign != 0:
                inside = sign_fractions(k, len(self.signs))
                series.append(Series(offset + np.arange(inside.size), inside))
                offset += inside.size
        return series

    def grid_rows(self) -> ca.Function:
        """``rows(w, p)`` of the full grid (:func:`_grid_rows`)."""
        return _grid_rows(self)


def symbolic_genes(w: ca.SX, free: tuple[bool, ...]) -> tuple[list[ca.SX], ca.SX]:
    """The genes of a refinement NLP, in gene order: the free ones the first entries of the
    variables ``w``, the others entries of the new parameter symbol ``fixed`` (returned too),
    whose values :func:`phase_parameters` appends."""
    fixed = ca.SX.sym("fixed", len(free) - sum(free))
    genes: list[ca.SX] = []
    k = 0
    for is_free in free:
        genes.append(w[k] if is_free else fixed[len(genes) - k])
        k += is_free
    return genes, fixed


def phase_parameters(scale: float, robot: Any, genes: np.ndarray, free: np.ndarray
                     ) -> np.ndarray:
    """The parameter vector of a refinement NLP (:class:`PhaseNLP`, and
    :class:`ga.smooth_refinement.SmoothNLP`): ``scale``, ``robot.vector()``, then the
    values of ``genes`` where ``free`` is ``False``."""
    return np.concatenate([[scale], robot.vector(),
                           np.asarray(genes, dtype=float)[~np.asarray(free, dtype=bool)]])


def _phase_common(nlp: PhaseNLP) -> dict[str, Any]:
    """What the full grid's and the screened phase NLP share: variables, parameter symbols,
    the polynomials, the phases' ends, the cost, the ordering and the switch equations."""
    step, friction, cost, points = nlp.step, nlp.friction, nlp.cost, nlp.points
    free, signs, periodic = nlp.free, nlp.signs, nlp.periodic
    duration = step.duration
    free_count, switch_count = sum(free), len(signs) - 1
    w = ca.SX.sym("w", free_count + switch_count)
    scale = ca.SX.sym("scale")
    robot_vector = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    genes, fixed = symbolic_genes(w, free)
    states = symbolic_polynomials(genes, step, periodic)
    switch_times = [w[free_count + j] for j in range(switch_count)]
    ends = [ca.SX(0.0)] + switch_times + [ca.SX(duration)]
    signed = model(friction, False)
    names = list(signed.signed_point.name_out())
    nodes, weights = gauss_legendre(points)
    pieces = np.linspace(0.0, 1.0, COST_INTERVALS + 1)
    fractions = np.concatenate([a + (b - a) * nodes for a, b in zip(pieces[:-1], pieces[1:])])
    quadrature = np.concatenate([(b - a) * weights for a, b in zip(pieces[:-1], pieces[1:])])
    objective = 0
    for left, right, sign in zip(ends[:-1], ends[1:], signs):
        width = right - left
        state, jerk = states(left + width * ca.DM(fractions).T)
        values = signed.signed_mapped(fractions.size)(state, jerk, robot_vector,
                                                     ca.DM.ones(1, fractions.size) * sign)
        objective += width * ca.dot(values[names.index(f"{cost}_rate")].T, ca.DM(quadrature))
    ordering = ca.vertcat(*[a - b for a, b in zip(switch_times[:-1], switch_times[1:])])
    equations = []
    for t_switch in switch_times:
        state, _ = states(t_switch)
        equations.append(friction_argument(*[state[i] for i in range(6)],
                                           friction=friction)[0])
    return {"w": w, "p": [scale, robot_vector, fixed], "states": states, "ends": ends,
            "signed": signed, "names": names, "objective": objective * scale,
            "ordering": ordering, "equations": equations}


def sign_fractions(phase: int, phases_: int) -> np.ndarray:
    """Where ``σ_k q ≥ 0`` is imposed in phase ``phase`` of ``phases_``, as fractions of it:
    :data:`SIGN_POINTS` inside, and the step's ends (a switch end has ``q = 0`` imposed)."""
    inner = (np.arange(SIGN_POINTS) + 0.5) / SIGN_POINTS
    return np.concatenate([[0.0] if phase == 0 else [], inner,
                           [1.0] if phase == phases_ - 1 else []])


def _path_rows(common: dict[str, Any], left: Any, width: Any, fractions: Any, sign: int,
               rows: list[int]) -> ca.SX:
    """The path constraints ``rows`` at ``left + width * fractions`` (a row of times), the
    phase's sign in the motor torque: a matrix, one row per constraint."""
    count = fractions.shape[1]
    state, jerk = common["states"](left + width * fractions)
    values = common["signed"].signed_mapped(count)(state, jerk, common["p"][1],
                                                  ca.DM.ones(1, count) * sign)
    return values[common["names"].index("constraints")][rows, :]


def _sign_rows(common: dict[str, Any], left: Any, width: Any, fractions: Any, sign: int,
               friction: str) -> ca.SX:
    """``−σ q`` at ``left + width * fractions`` (``<= 0``: the friction keeps the phase's sign)."""
    state, _ = common["states"](left + width * fractions)
    return -sign * friction_argument(*[state[i, :] for i in range(6)],
                                     friction=friction)[0]


@lru_cache(maxsize=16)
def _phase_graph(nlp: PhaseNLP) -> tuple[ipopt.SharedNLP, int, int]:
    """The NLP on the full grid (built once per phase structure), its count of inequalities
    and of rows: every row on the full grid (:meth:`PhaseNLP.series`), the ordering, then the
    switch equations."""
    common = _phase_common(nlp)
    signs = nlp.signs
    per_phase = constraint_points_per_phase(nlp.constraint_points, len(signs))
    rows = [CONSTRAINTS.index(name) for name in nlp.constraints]
    path, sign_rows = [], []
    for k, (left, right, sign) in enumerate(zip(common["ends"][:-1], common["ends"][1:], signs)):
        width = right - left
        path.append(ca.vec(_path_rows(common, left, width,
                                      ca.DM(np.linspace(0.0, 1.0, per_phase)).T, sign, rows)))
        if sign == 0:       # at rest: no friction, no sign to keep (its v left the band
            continue        # shows in the next round's detection)
        sign_rows.append(ca.vec(_sign_rows(common, left, width,
                                           ca.DM(sign_fractions(k, len(signs))).T, sign,
                                           nlp.friction)))
    inequalities = ca.vertcat(*path, *sign_rows, common["ordering"])
    g = ca.vertcat(inequalities, *common["equations"])
    shared = ipopt.SharedNLP("refine_phases", {"x": common["w"], "p": ca.vertcat(*common["p"]),
                                               "f": common["objective"], "g": g})
    return shared, inequalities.numel(), g.numel()


@lru_cache(maxsize=16)
def _grid_rows(nlp: PhaseNLP) -> ca.Function:
    """``rows(w, p)``: the full grid's path and sign rows of :func:`_phase_graph` (built once
    per phase structure)."""
    return grid_rows_function(nlp.graph()[0], nlp.series())


@lru_cache(maxsize=16)
def _screened_graph(nlp: PhaseNLP, capacity: int) -> tuple[ipopt.SharedNLP, int, int]:
    """The phase NLP on a working set: every series of :meth:`PhaseNLP.series` imposed on
    ``capacity`` slots (all its points if fewer), whose phase fractions are parameters after
    those of :func:`phase_parameters` (:func:`ga.working_set.slot_fractions`). The same cost,
    ordering and switch equations as :func:`_phase_graph`; built once per phase structure and
    capacity, whatever the slots."""
    common = _phase_common(nlp)
    signs = nlp.signs
    rows = [CONSTRAINTS.index(name) for name in nlp.constraints]
    counts = iter(slot_counts(nlp.series(), capacity))
    path, sign_rows, slots = [], [], []
    for k, (left, right, sign) in enumerate(zip(common["ends"][:-1], common["ends"][1:], signs)):
        width = right - left
        for row in rows:
            fractions = ca.SX.sym(f"path_{k}_{row}", 1, next(counts))
            slots.append(fractions)
            path.append(_path_rows(common, left, width, fractions, sign, [row]).T)
    for k, (left, right, sign) in enumerate(zip(common["ends"][:-1], common["ends"][1:], signs)):
        if sign == 0:
            continue
        fractions = ca.SX.sym(f"sign_{k}", 1, next(counts))
        slots.append(fractions)
        sign_rows.append(_sign_rows(common, left, right - left, fractions, sign,
                                    nlp.friction).T)
    inequalities = ca.vertcat(*path, *sign_rows, common["ordering"])
    g = ca.vertcat(inequalities, *common["equations"])
    parameters = ca.vertcat(*common["p"], *[ca.vec(one) for one in slots])
    shared = ipopt.SharedNLP("refine_phases_screened", {"x": common["w"], "p": parameters,
                                                        "f": common["objective"], "g": g})
    return shared, inequalities.numel(), g.numel()


__all__ = ["COST_INTERVALS", "CREEP_VELOCITY", "DETECT_SAMPLES", "MERGE_TOLERANCE", "SIGN_POINTS",
           "PhaseNLP", "merged", "phase_energy", "phase_parameters", "phases", "sign_fractions",
           "symbolic_genes", "symbolic_polynomials"]
