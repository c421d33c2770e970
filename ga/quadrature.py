"""Quadrature grids over one step, placed per individual around the friction switches.

The integrands of ``J_CE`` and ``J_TC`` are smooth except where the friction argument ``v``
changes sign: there ``F_c tanh(v / ε)`` switches within ``|t − t_s| ≲ ε / |v̇(t_s)|`` (about a
millisecond for ``ε = 1e-3`` m/s), and ``τ̇_f`` has a spike of height ``∝ 1/ε`` that carries most
of ``J_TC``. A uniform grid would need thousands of points; instead each individual gets a fixed
number of Gauss-Legendre intervals whose break points are ``0, T`` and, for each switch ``t_s``,
``t_s − Δ, t_s, t_s + Δ`` with ``Δ = κ ε / |v̇(t_s)|`` (``Δ = 0`` for the exact ``sgn``: the
intervals then end exactly at the jumps). The integrand is smooth inside every interval, so
Gauss-Legendre converges fast; the shape ``(P, K)`` is the same for every individual, so the model
is evaluated for the whole population in one mapped call.

The switches are the sign changes of the friction argument of docs/model.md §2, found from the
polynomials: ``"paper"`` ``v = ẏ cos θ`` (sign of ``ẏ``, as ``cos θ = y / l > 0``), ``"joint"``
``v = l̇ = (x ẋ + y ẏ) / l``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any, Mapping

import numpy as np

from .genes import Polynomials

SWITCH_SLOTS = {"paper": 2, "joint": 4, "none": 0}
"""Switches resolved per individual: ``ẏ`` of a cubic has at most 2 roots; ``x ẋ + y ẏ`` (degree
9) has rarely more than 2 in a step, 4 are kept (more are integrated as smooth, less exactly)."""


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
    """

    points: int
    switch_width: float
    max_window: float
    detect: int

    def __post_init__(self) -> None:
        for name, low in (("points", 1), ("detect", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"QuadratureRule.{name} = {value!r} is out of range: allowed "
                                 f"integers >= {low}")
        if not (0 < self.switch_width < np.inf):
            raise ValueError(f"QuadratureRule.switch_width = {self.switch_width!r} is out of "
                             f"range: allowed (0, inf)")
        if not (0 < self.max_window <= 0.5):
            raise ValueError(f"QuadratureRule.max_window = {self.max_window!r} is out of range: "
                             f"allowed (0, 0.5]")

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> "QuadratureRule":
        """From the ``[ga]`` section (keys ``quadrature_points``, ``switch_width``,
        ``switch_max_window``, ``switch_detect``)."""
        return cls(points=int(config["quadrature_points"]),
                   switch_width=float(config["switch_width"]),
                   max_window=float(config["switch_max_window"]),
                   detect=int(config["switch_detect"]))


@cache
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]`` (``n`` points, exact to degree ``2n − 1``)."""
    nodes, weights = np.polynomial.legendre.leggauss(n)
    return (nodes + 1) / 2, weights / 2


def friction_argument(x: Any, y: Any, xd: Any, yd: Any, xdd: Any, ydd: Any, friction: str,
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
    """Sign changes of the friction argument near ``[0, T]``, up to :data:`SWITCH_SLOTS`.

    Parameters
    ----------
    poly : Polynomials
        ``P`` trajectories.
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
    slots = SWITCH_SLOTS[friction]
    count = poly.size
    if slots == 0:
        empty = np.empty((count, 0))
        return empty, empty, np.zeros(count, dtype=int)
    duration = poly.duration
    margin = rule.max_window * duration
    grid = np.linspace(-margin, duration + margin, rule.detect + 1)
    q = friction_argument(*poly.states(grid)[0].transpose(1, 0, 2), friction)[0]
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
        value, slope, _ = friction_argument(*poly.states(times)[0].transpose(1, 0, 2), friction)
        step = np.divide(value, slope, out=np.zeros_like(value), where=slope != 0)
        times = np.clip(times - step, low, high)
    rate = friction_argument(*poly.states(times)[0].transpose(1, 0, 2), friction)[2]
    times = np.where(used, times, np.nan)
    rates = np.where(used, np.abs(rate), np.nan)
    return times, rates, found


def spare_slots(duration: float, slots: int) -> tuple[np.ndarray, float]:
    """Where unused switch slots go: evenly spread centres and a half-width [s].

    An individual with fewer switches than slots gets these break points instead, so the points
    of its unused slots refine the step rather than go to waste.
    """
    return duration * (np.arange(slots) + 1) / (slots + 1), duration / (4 * (slots + 1))


def grid(poly: Polynomials, friction: str, smoothing: float | None, rule: QuadratureRule,
         ) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes and weights over ``[0, T]``, one row per individual.

    Parameters
    ----------
    poly : Polynomials
        ``P`` trajectories.
    friction : {"paper", "joint", "none"}
        Friction argument (where the switches are).
    smoothing : float or None
        ``ε`` of ``tanh(v / ε)`` [m/s]; ``None`` for the exact ``sgn`` (zero-width windows).
    rule : QuadratureRule
        Points per interval and the window size.

    Returns
    -------
    t : ndarray, shape (P, K)
        Nodes [s], ``K = (1 + 3 R) × rule.points``, ``R = SWITCH_SLOTS[friction]``.
    w : ndarray, shape (P, K)
        Weights [s]; ``Σ w = T`` for every individual.
    """
    duration = poly.duration
    slots = SWITCH_SLOTS[friction]
    times, rates, _ = switches(poly, friction, rule)
    limit = rule.max_window * duration
    if smoothing is None:
        half = np.zeros_like(times)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            half = np.minimum(rule.switch_width * smoothing / rates, limit)
    spare, spare_half = spare_slots(duration, slots)
    unused = np.isnan(times)
    times = np.where(unused, spare, times)
    half = np.where(unused, spare_half, half)
    count = poly.size
    breaks = np.concatenate([np.zeros((count, 1)), np.full((count, 1), duration),
                             times - half, times, times + half], axis=1)
    breaks = np.sort(np.clip(breaks, 0.0, duration), axis=1)              # (P, 2 + 3R)
    nodes, weights = gauss_legendre(rule.points)
    start, width = breaks[:, :-1, None], np.diff(breaks, axis=1)[:, :, None]
    t = (start + width * nodes).reshape(count, -1)
    w = (width * weights).reshape(count, -1)
    return t, w
