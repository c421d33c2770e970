"""The whole fitness of one individual as one CasADi function, mapped over a batch in one call.

:func:`kernel` builds, from one individual's polynomials, what :class:`ga.fitness.Fitness` integrates:

1. the waypoint polynomials' coefficients are its input (:func:`ga.genes.polynomials` solves
   them in numpy, with pivoting: CasADi's symbolic ``solve`` loses up to 1e-10 relative here);
2. the friction switches, exactly as :func:`ga.quadrature.switches` finds them: sign changes of
   ``q`` (:func:`ga.quadrature.friction_argument`) on the ``rule.detect`` cells, the first ``R``
   of them with those inside ``[0, T]`` first, three safeguarded Newton steps, ``|v̇|`` there;
3. the break points of :func:`ga.quadrature.break_points` (spare slots where there is no switch),
   sorted by a sorting network (``fmin``/``fmax``: the same numbers as ``np.sort``), and the
   Gauss-Legendre nodes and weights of :func:`ga.quadrature.grid`;
4. the model of :mod:`ocp.model` at every node (its ``point`` function called on symbols, so the
   equations are those of the one model) and the integrals.

Each step is a small SX function and the kernel an MX function that calls them, mapping the
per-cell slot selection, the per-slot Newton steps and the per-interval quadrature over their
cells, slots and intervals, so its C code holds each piece once, in a loop, and stays short to
compile. The operations are those of the numpy reference, so the numbers are the same bit for
bit (for finite values: CasADi's ``fmax`` skips a NaN that numpy's ``max`` would return).

The numbers (coefficients, robot, ``T``, ``κ``, window limit) are inputs, so one function serves
every problem of a friction argument, sign, degree of ``y`` and grid size;
:func:`ga.compiled.compiled` turns it into machine code once. The numpy functions of
:mod:`ga.quadrature` stay the reference the kernel is tested against (``tests/test_ga_speed.py``)
and serve the gene refinement.
"""

from __future__ import annotations

from functools import cache, lru_cache

import casadi as ca
import numpy as np

from ocp.model import model
from ocp.parameters import ROBOT_PARAMETERS
from ocp.terms import NO_TERMS, Terms

from .compiled import compiled
from .genes import X_DEGREE, y_degree
from .quadrature import friction_argument, gauss_legendre, switch_slots

SETTINGS = ("duration", "switch_width", "max_window")
"""Entries of the kernel's ``settings`` input: ``T`` [s], ``κ`` [-], window limit [-]."""

KERNEL_OUTPUTS = ("energy", "torque_change", "violated_time", "violation")
"""Rows of the output ``values`` of :func:`kernel`, one column per individual: ``J_CE``
[N² m² s], ``J_TC`` [N² m²/s], ``∫ (number of violated constraints) dt`` [s] and ``max g`` on
the grid (docs/model.md §3)."""


def derivative_coefficients(coefficients: np.ndarray) -> np.ndarray:
    """The coefficients of a polynomial and of its first three derivatives, side by side.

    Computed in numpy exactly as :meth:`ga.genes.Polynomials.states` does (``polyder``), so the
    kernel's states are the same numbers (CasADi would fold ``3 (4 (5 c))`` into ``60 c``).

    Parameters
    ----------
    coefficients : ndarray, shape (P, n)
        Ascending powers of normalized time (:class:`ga.genes.Polynomials`).

    Returns
    -------
    ndarray, shape (P, 4 n - 6)
        The coefficients of the polynomial and of its derivatives of order 1, 2, 3 concatenated
        (``n``, ``n - 1``, ``n - 2``, ``n - 3`` columns).
    """
    derived = [coefficients]
    for _ in range(3):                           # polyder's products j c_j, one order at a time
        derived.append(derived[-1][:, 1:] * np.arange(1, derived[-1].shape[1]))
    return np.concatenate(derived, axis=1)


def _split(derived: ca.SX, terms: int) -> list[list[ca.SX]]:
    """The four coefficient lists of :func:`derivative_coefficients` from one symbol vector."""
    lists, begin = [], 0
    for order in range(4):
        lists.append([derived[begin + k] for k in range(terms - order)])
        begin += terms - order
    return lists


def _horner(coefficients: list[ca.SX], s: ca.SX) -> ca.SX:
    """``Σ c_k s^k`` by Horner's scheme, as ``numpy.polynomial.polynomial.polyval``."""
    value = coefficients[-1] + 0 * s
    for c in reversed(coefficients[:-1]):
        value = c + s * value
    return value


class _Trajectory:
    """The quintic ``x`` and cubic/quartic ``y`` of one individual, evaluated like
    :meth:`ga.genes.Polynomials.states` (Horner on the coefficients of each derivative,
    :func:`derivative_coefficients`, then ``/ T^k``)."""

    def __init__(self, x: ca.SX, y: ca.SX, x_terms: int, y_terms: int, duration: ca.SX) -> None:
        self.duration = duration
        self.derived = [_split(x, x_terms), _split(y, y_terms)]

    def rows(self, t: ca.SX) -> list[ca.SX]:
        """``x, y, xd, yd, xdd, ydd, xddd, yddd`` at time ``t`` [SI]."""
        s = t / self.duration
        values = [ca.SX(0)] * 8
        for first in range(2):
            for k in range(4):
                values[first + 2 * k] = _horner(self.derived[first][k], s) / self.duration**k
        return values


def _pairwise_sum(values: list[ca.SX]) -> ca.SX:
    """``Σ values`` in numpy's order (``np.sum``'s pairwise summation, blocks of 8 up to 128):
    the kernel adds up its integrals with the same roundings as the numpy fitness did."""
    count = len(values)
    if count < 8:
        return sum(values, ca.SX(0))
    if count <= 128:
        partial = list(values[:8])
        end = count - count % 8
        for begin in range(8, end, 8):
            partial = [p + v for p, v in zip(partial, values[begin:begin + 8])]
        total = (((partial[0] + partial[1]) + (partial[2] + partial[3]))
                 + ((partial[4] + partial[5]) + (partial[6] + partial[7])))
        for value in values[end:]:
            total = total + value
        return total
    half = count // 2
    half -= half % 8
    return _pairwise_sum(values[:half]) + _pairwise_sum(values[half:])


def _sort(values: list[ca.SX]) -> list[ca.SX]:
    """Ascending order by odd-even transposition (``fmin``/``fmax``: exact, as ``np.sort``)."""
    values = list(values)
    for sweep in range(len(values)):
        for i in range(sweep % 2, len(values) - 1, 2):
            values[i], values[i + 1] = (ca.fmin(values[i], values[i + 1]),
                                        ca.fmax(values[i], values[i + 1]))
    return values


@cache
def kernel(friction: str, exact_sign: bool, periodic_vertical_velocity: bool, points: int,
           detect: int, terms: Terms = NO_TERMS, torque_change_cells: int = 0) -> ca.Function:
    """The fitness of one individual (built once per argument set; numbers are inputs).

    An MX function of small SX ones: the intervals of one individual (:func:`_breaks`), one
    interval's weighted rates and largest constraint (:func:`_interval`) mapped over the
    ``1 + 3 R`` intervals, and the sums (:func:`_totals`).

    Parameters
    ----------
    friction : {"paper", "joint", "none"}
        Friction argument of the model (docs/model.md §2).
    exact_sign : bool
        ``J_CE`` with ``sgn`` instead of ``tanh(v / ε)`` (``J_TC`` keeps ``tanh``).
    periodic_vertical_velocity : bool
        ``y(t)`` is the quartic with ``ẏ(0) = ẏ(T)`` instead of the cubic.
    points : int
        Gauss-Legendre points per interval (:attr:`ga.QuadratureRule.points`).
    detect : int
        Cells of the sign-change detection grid (:attr:`ga.QuadratureRule.detect`).
    terms : Terms
        The problem's own cost and path constraints (:mod:`ocp.terms`): their rows count in
        ``violated_time`` and ``violation``, and the cost's integral (its rate with the smooth
        sign) is a fifth row ``custom``. Without terms the kernel is the four-row one.
    torque_change_cells : int
        ``0``: the row ``torque_change`` is the integral of ``J_TC``'s rate on the grid;
        ``n >= 2``: the forward difference of the torques of ``J_CE`` on ``n`` equal cells
        (:attr:`ga.QuadratureRule.torque_change_cells`).

    Returns
    -------
    casadi.Function
        ``(x[18], y[10 or 14], robot[11], settings[3]) -> values[4]`` (:data:`KERNEL_OUTPUTS`):
        ``x`` and ``y`` the :func:`derivative_coefficients` of the quintic and of the cubic (or
        quartic) of :class:`ga.genes.Polynomials`, ``robot`` :meth:`ocp.Robot.vector`,
        ``settings`` as :data:`SETTINGS`.
    """
    degree = y_degree(periodic_vertical_velocity)
    name = (f"ga_fitness_{friction}_{'sgn' if exact_sign else 'tanh'}_"
            f"{'quartic' if periodic_vertical_velocity else 'cubic'}_{points}x{detect}")
    if torque_change_cells:
        name += f"_tc_difference{torque_change_cells}"
    if terms:
        name += f"_own_{terms.cost.name if terms.cost is not None else 'none'}_" \
                f"{len(terms.constraints)}"
    x, y = _coefficients(degree, ca.MX)
    robot = ca.MX.sym("robot", len(ROBOT_PARAMETERS))
    settings = ca.MX.sym("settings", len(SETTINGS))
    begins, widths = _breaks(friction, degree, detect, x, y, settings, robot)
    intervals = 1 + 3 * switch_slots(friction, degree)
    interval = _interval(friction, exact_sign, degree, terms, points)
    rates, violations = interval.map(f"{interval.name()}_map", "serial", intervals,
                                     [0, 1, 2, 3], [])(x, y, robot, settings[0], begins, widths)
    inputs = [rates, violations]
    if torque_change_cells:
        torque = _torques(friction, exact_sign, degree)
        fractions = ca.DM([i / torque_change_cells for i in range(torque_change_cells + 1)]).T
        inputs.append(torque.map(f"{torque.name()}_map", "serial", torque_change_cells + 1,
                                 [0, 1, 2, 3], [])(x, y, robot, settings[0], fractions))
    totals = _totals(intervals, points, torque_change_cells, bool(terms))
    return ca.Function(name, [x, y, robot, settings], [totals(*inputs, settings[0])],
                       ["x", "y", "robot", "settings"], ["values"])


def _coefficients(degree: int, kind: type[ca.SX] | type[ca.MX] = ca.SX) -> tuple[ca.SX, ca.SX]:
    """Symbols (``kind``: ``casadi.SX`` or ``casadi.MX``) of the :func:`derivative_coefficients`
    of ``x`` and of a ``y`` of ``degree``."""
    return kind.sym("x", 4 * (X_DEGREE + 1) - 6), kind.sym("y", 4 * (degree + 1) - 6)


@cache
def _friction_at(friction: str, degree: int) -> ca.Function:
    """``(x, y, T, t) -> (q, q_rate, v_rate)`` of :func:`ga.quadrature.friction_argument`."""
    x, y = _coefficients(degree)
    duration, time = ca.SX.sym("duration"), ca.SX.sym("time")
    trajectory = _Trajectory(x, y, X_DEGREE + 1, degree + 1, duration)
    return ca.Function(f"ga_friction_{friction}_{degree}", [x, y, duration, time],
                       list(friction_argument(*trajectory.rows(time)[:6],
                                              friction=friction)))


@cache
def _grid(friction: str, degree: int, detect: int) -> ca.Function:
    """``(x, y, settings) -> (grid, q)``: the detection grid and ``q`` on it.

    ``grid`` holds the ``detect + 1`` times [s] of ``np.linspace(-max_window T,
    T + max_window T, detect + 1)``, ``q`` there a function with the sign of the friction
    argument (:func:`ga.quadrature.friction_argument`).
    """
    x, y = _coefficients(degree)
    settings = ca.SX.sym("settings", len(SETTINGS))
    duration, max_window = settings[0], settings[2]
    trajectory = _Trajectory(x, y, X_DEGREE + 1, degree + 1, duration)
    margin = max_window * duration
    start, stop = -margin, duration + margin
    spacing = (stop - start) / detect
    grid = [start + i * spacing for i in range(detect)] + [stop]
    q = [friction_argument(*trajectory.rows(t)[:6], friction=friction)[0] for t in grid]
    return ca.Function(f"ga_grid_{friction}_{degree}_{detect}", [x, y, settings],
                       [ca.horzcat(*grid), ca.horzcat(*q)])


@cache
def _cells(detect: int) -> ca.Function:
    """Which detection cells fill the switch slots, in the order of :func:`ga.quadrature.switches`.

    ``(T, grid, q, slots) -> (change, selected, position)``: whether ``q`` changes sign on each
    of the ``detect`` cells of ``grid`` (:func:`_grid`), whether the cell is among the first
    ``slots`` of a stable sort by priority (a change inside ``[0, T]``, a change in the margins,
    no change) and how many selected cells precede it.
    """
    duration = ca.SX.sym("duration")
    grid = ca.SX.sym("grid", 1, detect + 1)
    q = ca.SX.sym("q", 1, detect + 1)
    slots = ca.SX.sym("slots")
    positive = [q[i] > 0 for i in range(detect + 1)]
    change = [ca.ne(positive[i], positive[i + 1]) for i in range(detect)]
    centre = [(grid[i] + grid[i + 1]) / 2 for i in range(detect)]
    outside = [ca.logic_or(c < 0, c > duration) for c in centre]
    inside_change = [ca.logic_and(change[i], ca.logic_not(outside[i])) for i in range(detect)]
    outside_change = [ca.logic_and(change[i], outside[i]) for i in range(detect)]
    # Rank of each cell in a stable sort by priority (inside change, outside change, no change).
    inside_total = ca.sum1(ca.vertcat(*inside_change))
    outside_total = ca.sum1(ca.vertcat(*outside_change))
    before = [ca.SX(0)] * 3
    selected, positions, position = [], [], ca.SX(0)
    for i in range(detect):
        rank = ca.if_else(inside_change[i], before[0],
                          ca.if_else(outside_change[i], inside_total + before[1],
                                     inside_total + outside_total + before[2]))
        selected.append(rank < slots)
        positions.append(position)
        position = position + selected[i]
        before = [before[0] + inside_change[i], before[1] + outside_change[i],
                  before[2] + ca.logic_not(change[i])]
    return ca.Function(f"ga_cells_{detect}", [duration, grid, q, slots],
                       [ca.horzcat(*change), ca.horzcat(*selected), ca.horzcat(*positions)])


@cache
def _pick(slots: int) -> ca.Function:
    """One detection cell's share of the slots: its values in the column of its slot, else 0.

    ``(selected, position, values[5]) -> shares[5, slots]``; summed over the cells (each slot
    gets one cell), the columns are the slots' change flag, cell ends and ``q`` there.
    """
    selected, position = ca.SX.sym("selected"), ca.SX.sym("position")
    values = ca.SX.sym("values", 5)
    shares = [[ca.if_else(ca.logic_and(selected, position == k), values[row], 0)
               for k in range(slots)] for row in range(5)]
    return ca.Function(f"ga_pick_{slots}", [selected, position, values],
                       [ca.vertcat(*[ca.horzcat(*row) for row in shares])])


@cache
def _slot(friction: str, degree: int) -> ca.Function:
    """One slot's switch: ``(x, y, T, cell[5]) -> (time, |v̇|)`` by safeguarded Newton steps.

    ``cell`` is the slot's change flag, cell ends and ``q`` there (:func:`_pick`).
    """
    x, y = _coefficients(degree)
    duration, cell = ca.SX.sym("duration"), ca.SX.sym("cell", 5)
    at = _friction_at(friction, degree)
    is_used, low, high, q_low, q_high = (cell[i] for i in range(5))
    denominator = ca.if_else(is_used, q_low - q_high, 1.0)
    fraction = ca.fmin(ca.fmax(ca.if_else(is_used, q_low / denominator, 0.5), 0.0), 1.0)
    time = low + (high - low) * fraction
    for _ in range(3):                                                    # safeguarded Newton
        value, slope, _ = at(x, y, duration, time)
        time = ca.fmin(ca.fmax(time - ca.if_else(slope != 0, value / slope, 0), low), high)
    rate = at(x, y, duration, time)[2]
    return ca.Function(f"ga_slot_{friction}_{degree}", [x, y, duration, cell],
                       [time, ca.fabs(rate)])


@cache
def _intervals(slots: int) -> ca.Function:
    """``(settings, robot, times, rates, used) -> (begins, widths)`` of the ``1 + 3 R`` intervals.

    The sorted break points of :func:`ga.quadrature.break_points` (spare slots where there is
    no switch).
    """
    settings = ca.SX.sym("settings", len(SETTINGS))
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    times, rates, used = (ca.SX.sym(name, 1, slots) for name in ("times", "rates", "used"))
    duration, switch_width, max_window = (settings[i] for i in range(len(SETTINGS)))
    spare = [duration * (k + 1) / (slots + 1) for k in range(slots)]        # spare_slots
    spare_half = duration / (4 * (slots + 1))
    limit = max_window * duration
    smoothing = robot[ROBOT_PARAMETERS.index("friction_smoothing")]
    centres = [ca.if_else(used[k], times[k], spare[k]) for k in range(slots)]
    halves = [ca.if_else(used[k], ca.fmin(switch_width * smoothing / rates[k], limit),
                         spare_half) for k in range(slots)]
    interior = ([c - h for c, h in zip(centres, halves)] + centres
                + [c + h for c, h in zip(centres, halves)])
    breaks = _sort([ca.SX(0), duration]
                   + [ca.fmin(ca.fmax(b, 0.0), duration) for b in interior])
    begins, ends = ca.horzcat(*breaks[:-1]), ca.horzcat(*breaks[1:])
    return ca.Function(f"ga_intervals_{slots}", [settings, robot, times, rates, used],
                       [begins, ends - begins])


def _breaks(friction: str, degree: int, detect: int, x: ca.MX, y: ca.MX, settings: ca.MX,
            robot: ca.MX) -> tuple[ca.MX, ca.MX]:
    """The start and width [s] of each quadrature interval (``1 × (1 + 3 R)``) of one individual.

    The switches exactly as :func:`ga.quadrature.switches` finds them: sign changes of ``q`` on
    the ``detect`` cells (:func:`_cells`), the first ``R`` of them with those inside ``[0, T]``
    first (:func:`_pick`), three safeguarded Newton steps and ``|v̇|`` there (:func:`_slot`);
    then :func:`_intervals`.
    """
    slots = switch_slots(friction, degree)
    duration = settings[0]
    if not slots:
        times = rates = used = ca.MX(1, 0)
    else:
        grid, q = _grid(friction, degree, detect)(x, y, settings)
        change, selected, position = _cells(detect)(duration, grid, q, slots)
        cell = ca.vertcat(change, grid[:, :-1], grid[:, 1:], q[:, :-1], q[:, 1:])
        pick = _pick(slots).map(f"ga_pick_{slots}_map{detect}", "serial", detect, [], [0])
        chosen = pick(selected, position, cell)
        slot = _slot(friction, degree).map(f"ga_slot_{friction}_{degree}_map", "serial",
                                           slots, [0, 1, 2], [])
        times, rates = slot(x, y, duration, chosen)
        used = chosen[0, :]
    return _intervals(slots)(settings, robot, times, rates, used)


@cache
def _interval(friction: str, exact_sign: bool, degree: int, terms: Terms, points: int
              ) -> ca.Function:
    """One quadrature interval: ``(x, y, robot, T, begin, width) -> (rates, max g)``.

    ``rates`` (4 × ``points``) are, at each Gauss-Legendre node ``t = begin + width node`` of
    the interval, the weighted ``J_CE`` rate (with ``sgn`` if ``exact_sign``), ``J_TC`` rate,
    count of violated constraints and the problem's own cost rate, each times
    ``width weight``; ``max g`` the largest constraint at the interval's nodes.
    """
    x, y = _coefficients(degree)
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    duration, begin, width = (ca.SX.sym(name) for name in ("duration", "begin", "width"))
    trajectory = _Trajectory(x, y, X_DEGREE + 1, degree + 1, duration)
    smooth, exact = model(friction, False, terms).point, model(friction, True).point
    names = list(smooth.name_out())
    nodes, weights = gauss_legendre(points)
    rates, constraints = [], []
    for node, weight in zip(nodes, weights):
        rows = trajectory.rows(begin + width * float(node))
        w = width * float(weight)
        state, jerk = ca.vertcat(*rows[:6]), ca.vertcat(*rows[6:])
        values = dict(zip(names, smooth(state, jerk, robot)))
        energy_rate = (dict(zip(names, exact(state, jerk, robot)))["energy_rate"]
                       if exact_sign else values["energy_rate"])
        rates.append(ca.vertcat(energy_rate * w, values["torque_change_rate"] * w,
                                ca.sum1(values["constraints"] > 0) * w,
                                values["custom_rate"] * w))
        constraints.append(values["constraints"])
    return ca.Function(f"ga_interval_{friction}_{'sgn' if exact_sign else 'tanh'}_{degree}_"
                       f"{points}", [x, y, robot, duration, begin, width],
                       [ca.horzcat(*rates), ca.mmax(ca.vertcat(*constraints))],
                       ["x", "y", "robot", "duration", "begin", "width"],
                       ["rates", "violation"])


@cache
def _torques(friction: str, exact_sign: bool, degree: int) -> ca.Function:
    """``(x, y, robot, T, fraction) -> (τ, τ_f)``: ankle and joint torques at ``t = fraction T``."""
    x, y = _coefficients(degree)
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    duration, fraction = ca.SX.sym("duration"), ca.SX.sym("fraction")
    trajectory = _Trajectory(x, y, X_DEGREE + 1, degree + 1, duration)
    point = model(friction, exact_sign).point
    names = list(point.name_out())
    rows = trajectory.rows(duration * fraction)
    values = point(ca.vertcat(*rows[:6]), ca.vertcat(*rows[6:]), robot)
    return ca.Function(f"ga_torques_{friction}_{'sgn' if exact_sign else 'tanh'}_{degree}",
                       [x, y, robot, duration, fraction],
                       [ca.vertcat(values[names.index("ankle_torque")],
                                   values[names.index("prismatic_torque")])])


@cache
def _totals(intervals: int, points: int, torque_change_cells: int, custom: bool
            ) -> ca.Function:
    """The integrals (pairwise sums in node order, as ``np.sum``) and ``max g``."""
    nodes = intervals * points
    rates = ca.SX.sym("rates", 4, nodes)
    violations = ca.SX.sym("violations", 1, intervals)
    duration = ca.SX.sym("duration")
    inputs = [rates, violations]
    energy, torque_change, violated_time, own = (
        _pairwise_sum([rates[row, k] for k in range(nodes)]) for row in range(4))
    if torque_change_cells:
        torques = ca.SX.sym("torques", 2, torque_change_cells + 1)
        inputs.append(torques)
        step = duration / torque_change_cells
        squares = [ca.sumsqr(torques[:, i + 1] - torques[:, i])
                   for i in range(torque_change_cells)]
        torque_change = 0.5 * _pairwise_sum(squares) / step
    violation = ca.mmax(violations)
    rows = [energy, torque_change, violated_time, violation] + ([own] if custom else [])
    return ca.Function(f"ga_totals_{intervals}x{points}_{torque_change_cells}"
                       f"{'_own' if custom else ''}", [*inputs, duration],
                       [ca.vertcat(*rows)])


def settings_vector(duration: float, switch_width: float, max_window: float) -> np.ndarray:
    """The kernel's ``settings`` input in the order of :data:`SETTINGS`."""
    return np.array([duration, switch_width, max_window], dtype=float)


@cache
def _single(friction: str, exact_sign: bool, periodic_vertical_velocity: bool, points: int,
            detect: int, compile_: bool, terms: Terms = NO_TERMS, torque_change_cells: int = 0
            ) -> ca.Function:
    function = kernel(friction, exact_sign, periodic_vertical_velocity, points, detect, terms,
                      torque_change_cells)
    return compiled(function) if compile_ else function


@lru_cache(maxsize=512)
def batch_kernel(friction: str, exact_sign: bool, periodic_vertical_velocity: bool, points: int,
                 detect: int, count: int, compile_: bool = True, terms: Terms = NO_TERMS,
                 torque_change_cells: int = 0) -> ca.Function:
    """:func:`kernel` mapped over ``count`` individuals, compiled when it can be (cached).

    Parameters
    ----------
    friction, exact_sign, periodic_vertical_velocity, points, detect
        As :func:`kernel`.
    count : int
        Individuals per call: ``x`` is ``(18, count)``, ``y`` ``(10 or 14, count)``; ``robot``
        and ``settings`` stay one column.
    compile_ : bool
        ``True``: the compiled kernel of :func:`ga.compiled.compiled` (the VM if there is no
        compiler); ``False``: always CasADi's VM.
    terms : Terms
        As :func:`kernel` (the compiled library's key is its C code, so it keys on the user's
        expressions too).
    torque_change_cells : int
        As :func:`kernel`.

    Returns
    -------
    casadi.Function
        Output ``values`` of shape ``(4, count)``, rows :data:`KERNEL_OUTPUTS` (5 with terms).
    """
    single = _single(friction, exact_sign, periodic_vertical_velocity, points, detect, compile_,
                     terms, torque_change_cells)
    return single.map(f"{single.name()}_map{count}", "serial", count, [2, 3], [])


__all__ = ["KERNEL_OUTPUTS", "SETTINGS", "batch_kernel", "derivative_coefficients", "kernel",
           "settings_vector"]
