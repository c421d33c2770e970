"""The smooth-sign NLP of the gene refinement (``tanh(v / ε)``, docs/model.md §12).

Variables: the free genes, then the times of the friction switches found at the start. The
cost is the GA's quadrature with the switch windows' break points as functions of the
variables (``q(t_s) = 0`` imposed, the break points kept in order); the path constraints of
``ocp.CONSTRAINTS`` are imposed on ``[ga] refine_constraint_points`` equally spaced times
(:func:`graph`), or on a working set of them (:func:`screened_graph`, :mod:`ga.working_set`).
Parameters: ``(scale, robot vector, fixed genes)`` (:func:`ga.phase_refinement.phase_parameters`),
then, screened, the slots' times as fractions of the step.
"""

from __future__ import annotations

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
from .working_set import Series, slot_counts


def structure(poly: Polynomials, friction: str, rule: QuadratureRule, smoothing: float,
              ) -> tuple[tuple[bool, ...], tuple[int, ...], np.ndarray]:
    """Used switch slots, the order of the break points, and the switch times at a point."""
    times, rates, _ = switches(poly, friction, rule)
    used = ~np.isnan(times[0])
    interior = np.ravel(break_points(list(times.T), list(rates.T), smoothing, rule,
                                     poly.duration))
    order = np.argsort(interior, kind="stable")
    return tuple(bool(u) for u in used), tuple(int(i) for i in order), times[0][used]


def _common(step: Step, friction: str, cost: str, rule: QuadratureRule, free: tuple[bool, ...],
            used: tuple[bool, ...], order: tuple[int, ...], periodic: bool) -> dict[str, Any]:
    """What the full grid's and the screened NLP share: variables, parameter symbols, the
    polynomials, the cost, the break points' ordering and the switch equations."""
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
            q, _, rate = friction_argument(*[state[i] for i in range(6)], friction)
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


def grid_series(constraint_points: int, constraint_count: int) -> list[Series]:
    """The full grid's path rows (:func:`graph`, before the ordering) as series, one per
    imposed constraint."""
    fractions = np.linspace(0.0, 1.0, constraint_points)
    return [Series(row + constraint_count * np.arange(constraint_points), fractions)
            for row in range(constraint_count)]


def nlp(step: Step, friction: str, cost: str, rule: QuadratureRule, free: tuple[bool, ...],
        used: tuple[bool, ...], order: tuple[int, ...], constraint_points: int,
        options: tuple[tuple[str, Any], ...], constraints: tuple[str, ...] = CONSTRAINTS,
        periodic: bool = False) -> tuple[Any, int, int]:
    """The Ipopt solver of a structure with ``options``, its count of inequalities and of
    constraints; the NLP is built once per structure (:func:`graph`), whatever the fixed
    genes' values."""
    shared, inequalities, total = graph(step, friction, cost, rule, free, used, order,
                                        constraint_points, constraints, periodic)
    return shared.solver(dict(options)), inequalities, total


@lru_cache(maxsize=16)
def graph(step: Step, friction: str, cost: str, rule: QuadratureRule, free: tuple[bool, ...],
          used: tuple[bool, ...], order: tuple[int, ...], constraint_points: int,
          constraints: tuple[str, ...] = CONSTRAINTS, periodic: bool = False,
          ) -> tuple[ipopt.SharedNLP, int, int]:
    """Build (once per structure) the NLP, its count of inequalities and of constraints.

    ``constraints``: the rows of :data:`ocp.CONSTRAINTS` imposed (``ocp.model.imposed_constraints`` of
    the robot: an unlimited torque adds none, so the paper's NLP is what it always was).
    ``periodic``: the quartic ``y`` with ``ẏ(0) = ẏ(T)`` (the start's polynomial class)."""
    common = _common(step, friction, cost, rule, free, used, order, periodic)
    rows = [CONSTRAINTS.index(name) for name in constraints]
    t_check = np.linspace(0.0, step.duration, constraint_points)
    path = ca.vec(_path_rows(common, friction, ca.DM(t_check).T, rows))        # <= 0
    g = ca.vertcat(path, -common["ordering"], *common["equations"])
    shared = ipopt.SharedNLP("refine_genes", {"x": common["w"], "p": ca.vertcat(*common["p"]),
                                              "f": common["objective"], "g": g})
    inequalities = path.numel() + common["ordering"].numel()
    return shared, inequalities, g.numel()


@lru_cache(maxsize=16)
def grid_rows(step: Step, friction: str, cost: str, rule: QuadratureRule, free: tuple[bool, ...],
              used: tuple[bool, ...], order: tuple[int, ...], constraint_points: int,
              constraints: tuple[str, ...] = CONSTRAINTS, periodic: bool = False
              ) -> ca.Function:
    """``rows(w, p)``: the full grid's path rows of :func:`graph` (no derivatives), to choose
    and check a working set."""
    shared = graph(step, friction, cost, rule, free, used, order, constraint_points,
                   constraints, periodic)[0].nlp
    count = constraint_points * len(constraints)
    return ca.Function("grid_rows", [shared["x"], shared["p"]], [shared["g"][:count]])


@lru_cache(maxsize=16)
def screened_graph(step: Step, friction: str, cost: str, rule: QuadratureRule,
                   free: tuple[bool, ...], used: tuple[bool, ...], order: tuple[int, ...],
                   constraint_points: int, capacity: int,
                   constraints: tuple[str, ...] = CONSTRAINTS, periodic: bool = False
                   ) -> tuple[ipopt.SharedNLP, int, int]:
    """The NLP of :func:`graph` on a working set: each imposed constraint on ``capacity``
    slots (all its points if fewer), whose times as fractions of the step are parameters
    after :func:`graph`'s (:func:`ga.working_set.slot_fractions`); built once per structure
    and capacity, whatever the slots."""
    common = _common(step, friction, cost, rule, free, used, order, periodic)
    rows = [CONSTRAINTS.index(name) for name in constraints]
    counts = slot_counts(grid_series(constraint_points, len(rows)), capacity)
    path, slots = [], []
    for row, count in zip(rows, counts):
        fractions = ca.SX.sym(f"path_{row}", 1, count)
        slots.append(fractions)
        path.append(_path_rows(common, friction, step.duration * fractions, [row]).T)
    path = ca.vertcat(*path)
    g = ca.vertcat(path, -common["ordering"], *common["equations"])
    parameters = ca.vertcat(*common["p"], *[ca.vec(one) for one in slots])
    shared = ipopt.SharedNLP("refine_genes_screened", {"x": common["w"], "p": parameters,
                                                       "f": common["objective"], "g": g})
    inequalities = path.numel() + common["ordering"].numel()
    return shared, inequalities, g.numel()


__all__ = ["graph", "grid_rows", "grid_series", "nlp", "screened_graph", "structure"]
