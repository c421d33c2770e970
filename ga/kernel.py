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


def _switch_slots(trajectory: _Trajectory, friction: str, slots: int, detect: int,
                  duration: ca.SX, max_window: ca.SX) -> tuple[list[ca.SX], list[ca.SX],
                                                             list[ca.SX]]:
    """Times, ``|v̇|`` and a used flag of each switch slot (:func:`ga.quadrature.switches`)."""
    margin = max_window * duration
    start, stop = -margin, duration + margin
    spacing = (stop - start) / detect
    grid = [start + i * spacing for i in range(detect)] + [stop]          # as np.linspace
    q = [friction_argument(*trajectory.rows(t)[:6], friction)[0] for t in grid]
    positive = [value > 0 for value in q]
    change = [ca.ne(positive[i], positive[i + 1]) for i in range(detect)]
    centre = [(grid[i] + grid[i + 1]) / 2 for i in range(detect)]
    outside = [ca.logic_or(c < 0, c > duration) for c in centre]
    inside_change = [ca.logic_and(change[i], ca.logic_not(outside[i])) for i in range(detect)]
    outside_change = [ca.logic_and(change[i], outside[i]) for i in range(detect)]
    # Rank of each cell in a stable sort by priority (inside change, outside change, no change).
    inside_total = ca.sum1(ca.vertcat(*inside_change))
    outside_total = ca.sum1(ca.vertcat(*outside_change))
    before = [ca.SX(0)] * 3
    selected = []
    for i in range(detect):
        rank = ca.if_else(inside_change[i], before[0],
                          ca.if_else(outside_change[i], inside_total + before[1],
                                     inside_total + outside_total + before[2]))
        selected.append(rank < slots)
        before = [before[0] + inside_change[i], before[1] + outside_change[i],
                  before[2] + ca.logic_not(change[i])]
    # The selected cells in cell order fill the slots.
    position = ca.SX(0)
    picks = [[] for _ in range(slots)]
    for i in range(detect):
        for k in range(slots):
            picks[k].append(ca.logic_and(selected[i], position == k))
        position = position + selected[i]

    def pick(k: int, values: list[ca.SX]) -> ca.SX:
        return sum((ca.if_else(flag, value, 0) for flag, value in zip(picks[k], values)),
                   ca.SX(0))

    times, rates, used = [], [], []
    for k in range(slots):
        is_used = pick(k, change)
        low, high = pick(k, grid[:-1]), pick(k, grid[1:])
        q_low, q_high = pick(k, q[:-1]), pick(k, q[1:])
        denominator = ca.if_else(is_used, q_low - q_high, 1.0)
        fraction = ca.fmin(ca.fmax(ca.if_else(is_used, q_low / denominator, 0.5), 0.0), 1.0)
        time = low + (high - low) * fraction
        for _ in range(3):                                                # safeguarded Newton
            value, slope, _ = friction_argument(*trajectory.rows(time)[:6], friction)
            time = ca.fmin(ca.fmax(time - ca.if_else(slope != 0, value / slope, 0), low), high)
        rate = friction_argument(*trajectory.rows(time)[:6], friction)[2]
        times.append(time)
        rates.append(ca.fabs(rate))
        used.append(is_used)
    return times, rates, used


@cache
def kernel(friction: str, exact_sign: bool, periodic_vertical_velocity: bool, points: int,
           detect: int, terms: Terms = NO_TERMS, torque_change_cells: int = 0) -> ca.Function:
    """The fitness of one individual (built once per argument set; numbers are inputs).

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
    x = ca.SX.sym("x", 4 * (X_DEGREE + 1) - 6)
    y = ca.SX.sym("y", 4 * (degree + 1) - 6)
    robot = ca.SX.sym("robot", len(ROBOT_PARAMETERS))
    settings = ca.SX.sym("settings", len(SETTINGS))
    duration, switch_width, max_window = (settings[i] for i in range(len(SETTINGS)))
    trajectory = _Trajectory(x, y, X_DEGREE + 1, degree + 1, duration)

    slots = switch_slots(friction, degree)
    interior: list[ca.SX] = []
    if slots:
        times, rates, used = _switch_slots(trajectory, friction, slots, detect, duration,
                                           max_window)
        spare = [duration * (k + 1) / (slots + 1) for k in range(slots)]    # spare_slots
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
    nodes, weights = gauss_legendre(points)
    smooth, exact = model(friction, False, terms).point, model(friction, True).point
    names = list(smooth.name_out())
    parts: dict[str, list[ca.SX]] = {output: [] for output in KERNEL_OUTPUTS[:3] + ("custom",)}
    constraints = []
    for begin, end in zip(breaks[:-1], breaks[1:]):
        width = end - begin
        for node, weight in zip(nodes, weights):
            rows = trajectory.rows(begin + width * float(node))
            w = width * float(weight)
            state, jerk = ca.vertcat(*rows[:6]), ca.vertcat(*rows[6:])
            values = dict(zip(names, smooth(state, jerk, robot)))
            energy_rate = (dict(zip(names, exact(state, jerk, robot)))["energy_rate"]
                           if exact_sign else values["energy_rate"])
            parts["energy"].append(energy_rate * w)
            parts["torque_change"].append(values["torque_change_rate"] * w)
            parts["violated_time"].append(ca.sum1(values["constraints"] > 0) * w)
            parts["custom"].append(values["custom_rate"] * w)
            constraints.append(values["constraints"])
    energy, torque_change, violated_time = (_pairwise_sum(parts[output])
                                            for output in KERNEL_OUTPUTS[:3])
    if torque_change_cells:
        torque_change = _torque_difference(trajectory, exact if exact_sign else smooth, robot,
                                           duration, torque_change_cells)
    violation = ca.mmax(ca.vertcat(*constraints))
    name = (f"ga_fitness_{friction}_{'sgn' if exact_sign else 'tanh'}_"
            f"{'quartic' if periodic_vertical_velocity else 'cubic'}_{points}x{detect}")
    if torque_change_cells:
        name += f"_tc_difference{torque_change_cells}"
    rows = [energy, torque_change, violated_time, violation]
    if terms:
        name += f"_own_{terms.cost.name if terms.cost is not None else 'none'}_" \
                f"{len(terms.constraints)}"
        rows.append(_pairwise_sum(parts["custom"]))
    return ca.Function(name, [x, y, robot, settings], [ca.vertcat(*rows)],
                       ["x", "y", "robot", "settings"], ["values"])


def _torque_difference(trajectory: "_Trajectory", point: ca.Function, robot: ca.SX,
                       duration: ca.SX, cells: int) -> ca.SX:
    """``½ Σ_i ((τ_{i+1} − τ_i)² + (τ_{f,i+1} − τ_{f,i})²) / h`` on ``cells`` equal cells."""
    names = list(point.name_out())
    ankle, prismatic = names.index("ankle_torque"), names.index("prismatic_torque")
    torques = []
    for i in range(cells + 1):
        rows = trajectory.rows(duration * (i / cells))
        values = point(ca.vertcat(*rows[:6]), ca.vertcat(*rows[6:]), robot)
        torques.append(ca.vertcat(values[ankle], values[prismatic]))
    step = duration / cells
    squares = [ca.sumsqr(after - before) for before, after in zip(torques[:-1], torques[1:])]
    return 0.5 * _pairwise_sum(squares) / step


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
