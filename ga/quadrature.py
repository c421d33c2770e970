"""Quadrature grids over one step, placed per individual around the friction switches.

The integrands of ``J_CE`` and ``J_TC`` are smooth except where the friction argument ``v``
changes sign: there ``F_c tanh(v / ε)`` switches within ``|t − t_s| ≲ ε / |v̇(t_s)|`` (about a
millisecond for ``ε = 1e-3`` m/s), and ``τ̇_f`` has a spike of height ``∝ 1/ε`` that carries most
of ``J_TC``. A uniform grid would need thousands of points; instead each individual gets a fixed
number of Gauss-Legendre intervals whose break points are ``0, T`` and, for each switch ``t_s``,
``t_s − Δ, t_s, t_s + Δ`` with ``Δ = min(κ ε / |v̇(t_s)|, max_window T)`` (:func:`break_points`,
also used by the gene refinement's NLP). The integrand is smooth inside every interval, so
Gauss-Legendre converges fast (the exact ``sgn`` of ``J_CE`` jumps at ``t_s`` itself, which is a
break point); the shape ``(P, K)`` is the same for every individual, so the model
is evaluated for the whole population in one mapped call.

The switches are the sign changes of the friction argument of docs/model.md §2, found from the
polynomials: ``"paper"`` ``v = ẏ cos θ`` (sign of ``ẏ``, as ``cos θ = y / l > 0``), ``"joint"``
``v = l̇ = (x ẋ + y ẏ) / l``.
"""

from __future__ import annotations

import math

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ocp.checks import check_choice, check_int, check_real

from .genes import Polynomials

TORQUE_CHANGE_CELLS_MAX = 2000
"""Most cells of the GA's finite-difference ``J_TC`` (one model evaluation each, unrolled in
the compiled kernel)."""


def check_torque_change_cells(name: str, value: Any) -> int:
    """``J_TC``'s way for the GA: 0 (its integral) or a cell count of its finite difference.

    Raises
    ------
    ValueError
        Not 0 and not an integer 2 to :data:`TORQUE_CHANGE_CELLS_MAX` (a bool or a float
        included), naming ``name``.
    """
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)) \
        and (value == 0 or 2 <= value <= TORQUE_CHANGE_CELLS_MAX)
    if not ok:
        raise ValueError(f"{name} = {value!r} is out of range: allowed 0 (the integral of "
                         f"J_TC) or integers 2 to {TORQUE_CHANGE_CELLS_MAX} (its finite "
                         f"difference on that many cells)")
    return int(value)



SWITCH_SLOTS = {"paper": 2, "joint": 4, "none": 0}
"""Switches resolved per individual with the cubic ``y`` (:func:`switch_slots` for either
degree): ``ẏ`` of a cubic has at most 2 roots; ``x ẋ + y ẏ`` (degree 9) has rarely more than 2
in a step, 4 are kept (more are integrated as smooth, less exactly)."""


def switch_slots(friction: str, y_degree: int = 3) -> int:
    """Switch slots ``R`` per individual for a friction argument and the degree of ``y(t)``.

    ``"paper"`` switches where ``ẏ`` changes sign: at most ``deg y − 1`` roots, 2 for the cubic,
    3 for the quartic of a periodic ``ẏ`` (two roots inside the step, the third may fall in the
    detection margins). ``"joint"`` switches where ``x ẋ + y ẏ`` does, degree 9 with either ``y``
    (``x ẋ`` has degree 9, ``y ẏ`` 5 or 7); 4 slots are kept either way (0.4 % of random cubic,
    0.2 % of random quartic gene vectors change its sign more often inside the step,
    docs/model.md §4). ``"none"`` has no switch.

    Parameters
    ----------
    friction : {"paper", "joint", "none"}
        Friction argument (docs/model.md §2).
    y_degree : int
        Degree of ``y(t)``: 3 (cubic) or 4 (quartic) (:attr:`ga.genes.Polynomials.y_degree`).

    Returns
    -------
    int
        ``R``; with the cubic, :data:`SWITCH_SLOTS` ``[friction]``.

    Raises
    ------
    ValueError
        An unknown friction argument or a degree other than 3 or 4.
    """
    check_choice("friction", friction, tuple(SWITCH_SLOTS))
    check_choice("y_degree", y_degree, (3, 4))
    if friction == "paper":
        return y_degree - 1
    return SWITCH_SLOTS[friction]


@dataclass(frozen=True)
class QuadratureRule:
    """How the fitness grid is built.

    Parameters
    ----------
    points : int
        Gauss-Legendre points per interval (``1 + 3 × slots`` intervals per individual).
    switch_width : float
        ``κ``: half-width of the switch window in units of ``ε / |v̇|`` [-].
    max_window : float
        Upper limit of the window half-width, as a fraction of ``T`` [-].
    detect : int
        Cells of the uniform grid on which sign changes of ``v`` are detected.
    torque_change_cells : int
        How ``J_TC`` is computed. ``0``: the integral of its rate ``½ (τ̇² + τ̇_f²)`` (the torques
        with ``tanh(v / ε)``) on this grid, the definition both methods share. ``n >= 2``: a
        forward difference of the torques on ``n`` equal cells of the step,
        ``½ Σ_i ((τ_{i+1} − τ_i)² + (τ_{f,i+1} − τ_{f,i})²) / h``, ``h = T / n``, with the
        torques of ``J_CE`` (its sign): a reading of how the paper may have evaluated ``J_TC``
        (docs/model.md §3), for the GA alone.
    """

    points: int
    switch_width: float
    max_window: float
    detect: int
    torque_change_cells: int = 0

    def __post_init__(self) -> None:
        check_int("QuadratureRule.points", self.points, 1)
        check_int("QuadratureRule.detect", self.detect, 2)
        object.__setattr__(self, "torque_change_cells", check_torque_change_cells(
            "QuadratureRule.torque_change_cells", self.torque_change_cells))
        check_real("QuadratureRule.switch_width", self.switch_width, 0.0, np.inf, low_open=True)
        check_real("QuadratureRule.max_window", self.max_window, 0.0, 0.5, low_open=True)

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> "QuadratureRule":
        """From the ``[ga]`` section of a preset.

        Parameters
        ----------
        config : mapping
            Keys ``quadrature_points``, ``switch_width``, ``switch_max_window``,
            ``switch_detect``, ``torque_change_cells``.

        Returns
        -------
        QuadratureRule
        """
        return cls(points=int(config["quadrature_points"]),
                   switch_width=float(config["switch_width"]),
                   max_window=float(config["switch_max_window"]),
                   detect=int(config["switch_detect"]),
                   torque_change_cells=config["torque_change_cells"])


@cache
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]`` (exact to degree ``2n − 1``).

    Newton's method on the Legendre polynomial in Python floats (no eigenvalue solver, whose
    LAPACK kernel rounds differently per CPU), symmetric about ``1/2`` by construction.

    Parameters
    ----------
    n : int
        Number of points.

    Returns
    -------
    nodes, weights : ndarray, shape (n,)
        On ``[0, 1]``; the weights sum to 1.
    """
    if n < 1:
        raise ValueError(f"Gauss-Legendre points n = {n!r} is not allowed: need n >= 1")
    nodes, weights = np.empty(n), np.empty(n)
    for i in range((n + 1) // 2):               # the roots of P_n on [-1, 1], largest first
        root = math.cos(math.pi * (i + 0.75) / (n + 0.5))
        for _ in range(100):                     # Newton on P_n; stops at a fixed point
            value, slope = _legendre(n, root)
            updated = root - value / slope
            if updated == root:
                break
            root = updated
        value, slope = _legendre(n, root)
        weight = 2.0 / ((1.0 - root * root) * slope * slope)
        nodes[i], nodes[n - 1 - i] = -root, root
        weights[i] = weights[n - 1 - i] = weight
    if n % 2:
        nodes[n // 2] = 0.0
    return (nodes + 1) / 2, weights / 2


def _legendre(n: int, x: float) -> tuple[float, float]:
    """``P_n(x)`` and ``P_n'(x)`` by the three-term recurrence, in Python floats."""
    previous, value = 1.0, x
    for k in range(2, n + 1):
        previous, value = value, ((2 * k - 1) * x * value - (k - 1) * previous) / k
    if n == 0:
        return 1.0, 0.0
    return value, n * (x * value - previous) / (x * x - 1.0)


def friction_argument(x: Any, y: Any, xd: Any, yd: Any, xdd: Any, ydd: Any, *, friction: str,
                      ) -> tuple[Any, Any, Any]:
    """A function ``q`` with the sign of the friction argument ``v``, its rate, and ``v̇`` at a root.

    Written once for numpy arrays and CasADi symbols.

    Parameters
    ----------
    x, y, xd, yd, xdd, ydd : array or casadi.SX
        Position [m], velocity [m/s], acceleration [m/s²].
    friction : {"paper", "joint"}
        ``"paper"``: ``v = ẏ cos θ``, ``q = ẏ``; ``"joint"``: ``v = l̇``, ``q = x ẋ + y ẏ``.

    Returns
    -------
    q, q_rate, v_rate
        ``q``, ``dq/dt``, and ``dv/dt`` where ``q = 0`` [m/s²] (``v = q cos θ`` or ``q / l``).
    """
    leg = (x**2 + y**2) ** 0.5
    if friction == "paper":
        return yd, ydd, ydd * y / leg
    rate = xd**2 + x * xdd + yd**2 + y * ydd
    return x * xd + y * yd, rate, rate / leg


def switches(poly: Polynomials, friction: str, rule: QuadratureRule,
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sign changes of the friction argument near ``[0, T]``, up to :func:`switch_slots`.

    Parameters
    ----------
    poly : Polynomials
        ``P`` trajectories; the degree of their ``y`` sets ``R`` (:func:`switch_slots`): the
        cubic's 2 slots for ``"paper"``, the quartic's 3.
    friction : {"paper", "joint", "none"}
        Friction argument.
    rule : QuadratureRule
        Detection grid and window limit.

    Returns
    -------
    times : ndarray, shape (P, R)
        Switch times [s] in time order, at most ``R``: those inside ``[0, T]`` first, then those
        of the margins (within ``max_window T`` outside); unused slots are ``nan``.
    rates : ndarray, shape (P, R)
        ``|v̇|`` at the switch [m/s²] (``nan`` where unused).
    found : ndarray of int, shape (P,)
        Sign changes detected (may exceed ``R``).
    """
    slots = switch_slots(friction, poly.y_degree)
    count = poly.size
    if slots == 0:
        empty = np.empty((count, 0))
        return empty, empty, np.zeros(count, dtype=int)
    duration = poly.duration
    margin = rule.max_window * duration
    grid = np.linspace(-margin, duration + margin, rule.detect + 1)
    q = friction_argument(*poly.states(grid)[0].transpose(1, 0, 2), friction=friction)[0]
    positive = q > 0
    change = positive[:, :-1] != positive[:, 1:]                          # (P, D)
    found = change.sum(axis=1)
    # First R changes, those inside [0, T] before those in the margins.
    centre = (grid[:-1] + grid[1:]) / 2
    outside = (centre < 0) | (centre > duration)
    priority = np.where(change, np.where(outside, 1, 0), 2)
    cells = np.sort(np.argsort(priority, axis=1, kind="stable")[:, :slots], axis=1)
    rows = np.arange(count)[:, None]
    used = change[rows, cells]
    low, high = grid[cells], grid[cells + 1]
    q_low, q_high = q[rows, cells], q[rows, cells + 1]
    denominator = np.where(used, q_low - q_high, 1.0)
    times = low + (high - low) * np.clip(np.where(used, q_low / denominator, 0.5), 0.0, 1.0)
    for _ in range(3):                                                    # safeguarded Newton
        value, slope, _ = friction_argument(*poly.states(times)[0].transpose(1, 0, 2),
                                            friction=friction)
        step = np.divide(value, slope, out=np.zeros_like(value), where=slope != 0)
        times = np.clip(times - step, low, high)
    rate = friction_argument(*poly.states(times)[0].transpose(1, 0, 2), friction=friction)[2]
    times = np.where(used, times, np.nan)
    rates = np.where(used, np.abs(rate), np.nan)
    return times, rates, found


def spare_slots(duration: float, slots: int) -> tuple[np.ndarray, float]:
    """Where unused switch slots go: evenly spread centres and a half-width [s].

    An individual with fewer switches than slots gets these break points instead, so the points
    of its unused slots refine the step rather than go to waste.

    Parameters
    ----------
    duration : float
        Step time ``T`` [s].
    slots : int
        Switch slots ``R``.

    Returns
    -------
    centres : ndarray, shape (R,)
        ``T (i + 1) / (R + 1)`` [s].
    half : float
        ``T / (4 (R + 1))`` [s].
    """
    return duration * (np.arange(slots) + 1) / (slots + 1), duration / (4 * (slots + 1))


def break_points(times: Sequence[Any], rates: Sequence[Any], smoothing: Any, rule: QuadratureRule,
                 duration: float) -> list[Any]:
    """Interior break points ``t_s − Δ, t_s, t_s + Δ`` of every switch slot, unsorted.

    ``Δ = min(κ ε / |v̇(t_s)|, max_window T)`` (``κ = rule.switch_width``); a slot without a
    switch takes the centre and half-width of :func:`spare_slots`. Written once for the fitness
    grid (numpy: one array of individuals per slot) and the gene refinement's NLP (CasADi: the
    switch times are variables).

    Parameters
    ----------
    times : sequence of R
        Switch time of each slot [s]: an ndarray ``(P,)`` (``nan`` for individuals without a
        switch in the slot), a CasADi expression, or ``None`` (no switch in the slot).
    rates : sequence of R
        ``|v̇(t_s)|`` of each slot [m/s²], of the same kind (not read where there is no switch).
    smoothing : float or casadi.SX
        ``ε`` of ``tanh(v / ε)`` [m/s].
    rule : QuadratureRule
        ``switch_width`` and ``max_window``.
    duration : float
        Step time ``T`` [s].

    Returns
    -------
    list of 3R
        ``t_s − Δ`` of every slot, then ``t_s``, then ``t_s + Δ`` [s]: ndarrays ``(P,)`` or
        CasADi expressions (constants for the slots without a switch).
    """
    spare, spare_half = spare_slots(duration, len(times))
    limit = rule.max_window * duration
    centres, halves = [], []
    for slot, (time, rate) in enumerate(zip(times, rates)):
        if time is None:
            centre, half = ca.SX(spare[slot]), ca.SX(spare_half)
        elif isinstance(time, np.ndarray):
            with np.errstate(divide="ignore", invalid="ignore"):
                half = np.minimum(rule.switch_width * smoothing / rate, limit)
            unused = np.isnan(time)
            centre, half = np.where(unused, spare[slot], time), np.where(unused, spare_half, half)
        else:
            centre, half = time, ca.fmin(rule.switch_width * smoothing / rate, limit)
        centres.append(centre)
        halves.append(half)
    return ([c - h for c, h in zip(centres, halves)] + centres
            + [c + h for c, h in zip(centres, halves)])


def grid(poly: Polynomials, friction: str, smoothing: float, rule: QuadratureRule,
         ) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes and weights over ``[0, T]``, one row per individual.

    Parameters
    ----------
    poly : Polynomials
        ``P`` trajectories.
    friction : {"paper", "joint", "none"}
        Friction argument (where the switches are).
    smoothing : float
        ``ε`` of ``tanh(v / ε)`` [m/s], which sets the windows (also for the exact ``sgn``).
    rule : QuadratureRule
        Points per interval and the window size.

    Returns
    -------
    t : ndarray, shape (P, K)
        Nodes [s], ``K = (1 + 3 R) × rule.points``, ``R = switch_slots(friction, poly.y_degree)``.
    w : ndarray, shape (P, K)
        Weights [s]; ``Σ w = T`` for every individual.
    """
    duration, count = poly.duration, poly.size
    times, rates, _ = switches(poly, friction, rule)
    interior = np.array(break_points(list(times.T), list(rates.T), smoothing, rule, duration))
    breaks = np.concatenate([np.zeros((count, 1)), np.full((count, 1), duration),
                             interior.reshape(-1, count).T], axis=1)
    breaks = np.sort(np.clip(breaks, 0.0, duration), axis=1)              # (P, 2 + 3R)
    nodes, weights = gauss_legendre(rule.points)
    start, width = breaks[:, :-1, None], np.diff(breaks, axis=1)[:, :, None]
    t = (start + width * nodes).reshape(count, -1)
    w = (width * weights).reshape(count, -1)
    return t, w
