"""The smooth-sign NLP of the gene refinement (``tanh(v / ε)``, docs/model.md §12).

Variables: the free genes, then the times of the friction switches found at the start. The
cost is the GA's quadrature with the switch windows' break points as functions of the
variables (``q(t_s) = 0`` imposed, the break points kept in order); the path constraints of
``ocp.CONSTRAINTS`` are imposed on ``[ga] refine_constraint_points`` equally spaced times, or
on a working set of them (:mod:`ga.working_set`): :class:`SmoothNLP`, one switch structure.
Parameters: ``(scale, robot vector, fixed genes)`` (:func:`ga.phase_refinement.phase_parameters`),
then, screened, the slots' times as fractions of the step.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from ocp import ipopt
from ocp.model import CONSTRAINTS, model
from ocp.parameters import ROBOT_PARAMETERS, Step, objective_of

from .genes import Polynomials
from .phase_refinement import symbolic_genes, symbolic_polynomials
from .quadrature import QuadratureRule, break_points, friction_argument, gauss_legendre, switches
from .working_set import RefinementNLP, Series, grid_rows_function, slot_counts


def structure(poly: Polynomials, friction: str, rule: QuadratureRule, smoothing: float,
              ) -> tuple[tuple[bool, ...], tuple[int, ...], np.ndarray]:
    """Used switch slots, the order of the break points, and the switch times at a point."""
    times, rates, _ = switches(poly, friction, rule)
    used = ~np.isnan(times[0])
    interior = np.ravel(break_points(list(times.T), list(rates.T), smoothing, rule,
                                     poly.duration))
    order = np.argsort(interior, kind="stable")
    return tuple(bool(u) for u in used), tuple(int(i) for i in order), times[0][used]


@dataclass(frozen=True)
class SmoothNLP(RefinementNLP):
    """The smooth-sign NLP of one switch structure (a :class:`ga.working_set.RefinementNLP`).

    Parameters
    ----------
    step : Step
        The step (its ``T`` fixes the grid) [m, s].
    friction : str
        ``robot.friction`` (the model).
    cost : str
        The cost minimized.
    rule : QuadratureRule
        The GA's fitness quadrature.
    free : tuple of bool
        Per gene (:data:`ga.genes.GENE_NAMES`), whether it is a variable (the others are
        parameters).
    used : tuple of bool
        The switch slots used at the start (:func:`structure`).
    order : tuple of int
        The order of the interior break points at the start (:func:`structure`).
    constraint_points : int
        Equally spaced times of the path constraints on the full grid.
    constraints : tuple of str
        The rows of :data:`ocp.CONSTRAINTS` imposed (``ocp.model.imposed_constraints`` of the
        robot: an unlimited torque adds none).
    periodic : bool
        The quartic ``y`` with ``ẏ(0) = ẏ(T)`` (the start's polynomial class).
    """

    step: Step
    friction: str
    cost: str
    rule: QuadratureRule
    free: tuple[bool, ...]
    used: tuple[bool, ...]
    order: tuple[int, ...]
    constraint_points: int
    constraints: tuple[str, ...] = CONSTRAINTS
    periodic: bool = False

    def graph(self) -> tuple[ipopt.SharedNLP, int, int]:
        """The NLP on the full grid (:func:`_graph`)."""
        return _graph(self)

    def screened(self, capacity: int) -> tuple[ipopt.SharedNLP, int, int]:
        """The NLP on a working set (:func:`_screened_graph`)."""
        return _screened_graph(self, capacity)

    def series(self) -> list[Series]:
        """The full grid's path rows (:func:`_graph`, before the ordering) as series, one per
        imposed constraint."""
        fractions = np.linspace(0.0, 1.0, self.constraint_points)
        count = len(self.constraints)
        return [Series(row + count * np.arange(self.constraint_points), fractions)
                for row in range(count)]

    def grid_rows(self) -> ca.Function:
        """``rows(w, p)`` of the full grid (:func:`_grid_rows`)."""
        return _grid_rows(self)


def _common(nlp: SmoothNLP) -> dict[str, Any]:
    """What the full grid's and the screened NLP share: variables, parameter symbols, the
    polynomials, the cost, the break points' ordering and the switch equations."""
    step, friction, cost, rule = nlp.step, nlp.friction, nlp.cost, nlp.rule
    free, used, order, periodic = nlp.free, nlp.used, nlp.order, nlp.periodic
    duration = step.duration
    free_count, switch_count = sum(free), sum(used)
    w = ca.SX.sym("w", free_count + switch_count)
    scale = ca.SX.sym("scale")
    robot_vector = ca.SX.sym("robot", len(ROBOT_PARAMETERS))       # ε varies in the continuation
    smoothing = robot_vector[ROBOT_PARAMETERS.index("friction_smoothing")]
    genes, fixed = symbolic_genes(w, free)
    states = symbolic_polynomials(genes, step, periodic)

    # Break points as functions of the switch variables (ga.quadrature.break_points, as the grid).
    switch_times: list[Any] = []
    switch_rates: list[Any] = []
    switch_equations = []
    j = 0
    for slot_used in used:
        if slot_used:
            t_switch = w[free_count + j]
            j += 1
            state, _ = states(t_switch)
            q, _, rate = friction_argument(*[state[i] for i in range(6)], friction=friction)
            switch_equations.append(q)
            switch_times.append(t_switch)
            switch_rates.append(ca.fabs(rate))
        else:
            switch_times.append(None)
            switch_rates.append(None)
    # Interior break points in the start's order; clipping to [0, T] keeps them ordered.
    raw = break_points(switch_times, switch_rates, smoothing, rule, duration)
    raw = [raw[i] for i in order]
    ordering = ca.vertcat(*[b - a for a, b in zip(raw[:-1], raw[1:])])       # >= 0
    breaks = [ca.SX(0.0)] + [ca.fmin(ca.fmax(b, 0.0), duration) for b in raw] + [ca.SX(duration)]
    nodes, weights = gauss_legendre(rule.points)
    times, quadrature = [], []
    for left, right in zip(breaks[:-1], breaks[1:]):
        for node, weight in zip(nodes, weights):
            times.append(left + (right - left) * node)
            quadrature.append((right - left) * weight)
    t_quad = ca.horzcat(*times)
    state, jerk = states(t_quad)
    values = model(friction, False).mapped(t_quad.numel())(state, jerk, robot_vector)
    names = list(model(friction, False).point.name_out())
    rate = objective_of(cost, values[names.index("energy_rate")],
                        values[names.index("torque_change_rate")])
    objective = ca.dot(rate.T, ca.vertcat(*quadrature))
    return {"w": w, "p": [scale, robot_vector, fixed], "states": states, "names": names,
            "objective": objective * scale, "ordering": ordering,
            "equations": switch_equations}


def _path_rows(common: dict[str, Any], friction: str, times: Any, rows: list[int]) -> ca.SX:
    """The path constraints ``rows`` at ``times`` (a row) [s]: a matrix, one row per
    constraint."""
    state, jerk = common["states"](times)
    values = model(friction, False).mapped(times.shape[1])(state, jerk, common["p"][1])
    return values[common["names"].index("constraints")][rows, :]


@lru_cache(maxsize=16)
def _graph(nlp: SmoothNLP) -> tuple[ipopt.SharedNLP, int, int]:
    """Build (once per structure) the NLP, its count of inequalities and of rows: the path
    constraints on ``constraint_points`` equally spaced times, the break points' ordering
    (``<= 0``), then the switch equations."""
    common = _common(nlp)
    rows = [CONSTRAINTS.index(name) for name in nlp.constraints]
    t_check = np.linspace(0.0, nlp.step.duration, nlp.constraint_points)
    path = ca.vec(_path_rows(common, nlp.friction, ca.DM(t_check).T, rows))        # <= 0
    g = ca.vertcat(path, -common["ordering"], *common["equations"])
    shared = ipopt.SharedNLP("refine_genes", {"x": common["w"], "p": ca.vertcat(*common["p"]),
                                              "f": common["objective"], "g": g})
    inequalities = path.numel() + common["ordering"].numel()
    return shared, inequalities, g.numel()


@lru_cache(maxsize=16)
def _grid_rows(nlp: SmoothNLP) -> ca.Function:
    """``rows(w, p)``: the full grid's path rows of :func:`_graph` (built once per
    structure)."""
    return grid_rows_function(nlp.graph()[0], nlp.series())


@lru_cache(maxsize=16)
def _screened_graph(nlp: SmoothNLP, capacity: int) -> tuple[ipopt.SharedNLP, int, int]:
    """The NLP of :func:`_graph` on a working set: each imposed constraint on ``capacity``
    slots (all its points if fewer), whose times as fractions of the step are parameters
    after :func:`_graph`'s (:func:`ga.working_set.slot_fractions`); built once per structure
    and capacity, whatever the slots."""
    common = _common(nlp)
    rows = [CONSTRAINTS.index(name) for name in nlp.constraints]
    counts = slot_counts(nlp.series(), capacity)
    path, slots = [], []
    for row, count in zip(rows, counts):
        fractions = ca.SX.sym(f"path_{row}", 1, count)
        slots.append(fractions)
        path.append(_path_rows(common, nlp.friction, nlp.step.duration * fractions, [row]).T)
    inequality_rows = ca.vertcat(*path)
    g = ca.vertcat(inequality_rows, -common["ordering"], *common["equations"])
    parameters = ca.vertcat(*common["p"], *[ca.vec(one) for one in slots])
    shared = ipopt.SharedNLP("refine_genes_screened", {"x": common["w"], "p": parameters,
                                                       "f": common["objective"], "g": g})
    inequalities = inequality_rows.numel() + common["ordering"].numel()
    return shared, inequalities, g.numel()


__all__ = ["SmoothNLP", "structure"]
