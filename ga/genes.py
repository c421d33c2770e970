"""The GA's 8 genes, their box bounds, and the waypoint polynomials they define (docs/model.md §4).

Genes, in order (:data:`GENE_NAMES`): ``y0`` start = end height [m], ``xd0`` start = end
horizontal speed [m/s], ``x1`` [m], ``k1`` [-], ``t1`` [s], ``x2`` [m], ``k2`` [-], ``t2`` [s],
the two waypoints being ``P1 = (x1, k1 y0)`` passed at ``t1`` and ``P2 = (x2, k2 y0)`` at ``t2``.

``x(t)`` is the quintic through ``x(0) = -L/2``, ``x(t1) = x1``, ``x(t2) = x2``, ``x(T) = L/2``,
``ẋ(0) = ẋ(T) = xd0``; ``y(t)`` the cubic through ``y(0) = y(T) = y0``, ``y(t1) = k1 y0``,
``y(t2) = k2 y0``, or, when the vertical velocity is periodic (``ẏ(0) = ẏ(T)``, the consistent
problem of docs/model.md §9), the quartic through the same four points with ``ẏ(0) = ẏ(T)`` as a
fifth condition: the same 8 genes. Both are solved for a whole population at once (stacked linear
systems, :func:`solve_stacked`). Polynomials are kept in the normalized time ``s = t / T`` for
conditioning.

No BLAS or LAPACK routine is on this path: the elimination is written with elementwise IEEE
operations, which round the same on every CPU, so a seeded GA run does not depend on the linear
algebra kernel numpy loads (docs/model.md §4, benchmarks/determinism.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any, Mapping

import numpy as np

from ocp.checks import check_flag
from ocp.parameters import Step


GENE_NAMES = ("y0", "xd0", "x1", "k1", "t1", "x2", "k2", "t2")
"""The GA's genes, in the order of every gene vector: the keys of a preset's ``[genes]``."""

GENE_UNITS = {"y0": "m", "xd0": "m/s", "x1": "m", "k1": "1", "t1": "s", "x2": "m", "k2": "1",
              "t2": "s"}
"""SI unit of each gene."""

_SCALE_KIND = {"y0": "absolute", "xd0": "speed", "x1": "length", "k1": "absolute",
               "t1": "duration", "x2": "length", "k2": "absolute", "t2": "duration"}
"""How the ``[genes]`` section of the preset writes each bound: in m (or 1), in units of the mean
speed ``L/T``, of the step length ``L`` or of the step time ``T``."""

X_DEGREE = 5
Y_DEGREE = 3
"""Degree of ``y(t)`` when ``ẏ`` need not be periodic (the paper's cubic)."""
Y_DEGREE_PERIODIC = 4
"""Degree of ``y(t)`` when ``ẏ(0) = ẏ(T)`` is imposed: the quartic (docs/model.md §4)."""


def y_degree(periodic_vertical_velocity: bool) -> int:
    """Degree of ``y(t)``: :data:`Y_DEGREE_PERIODIC` (4) if ``ẏ(0) = ẏ(T)``, else :data:`Y_DEGREE`
    (3)."""
    return Y_DEGREE_PERIODIC if periodic_vertical_velocity else Y_DEGREE


def _scale(kind: str, step: Step) -> float:
    return {"absolute": 1.0, "speed": step.length / step.duration, "length": step.length,
            "duration": step.duration}[kind]


@dataclass(frozen=True, eq=False)
class GeneBounds:
    """Box bounds of the 8 genes, and which of them evolve.

    Attributes
    ----------
    lower, upper : ndarray, shape (8,)
        Bounds in SI units (:data:`GENE_UNITS`), gene order :data:`GENE_NAMES`.
    free : ndarray of bool, shape (8,)
        Genes the GA evolves; the others are fixed at ``lower`` (= ``upper``).
    """

    lower: np.ndarray
    upper: np.ndarray
    free: np.ndarray

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "free"):
            value = np.asarray(getattr(self, name), dtype=bool if name == "free" else float)
            if value.shape != (len(GENE_NAMES),):
                raise ValueError(f"GeneBounds.{name} has shape {value.shape}: expected (8,)")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for i, name in enumerate(GENE_NAMES):
            low, high = self.lower[i], self.upper[i]
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ValueError(f"bounds of gene {name} = [{low!r}, {high!r}] are not allowed: "
                                 f"need finite lower <= upper")
            if self.free[i] and low == high:
                raise ValueError(f"bounds of gene {name} = [{low!r}, {high!r}]: a free gene needs "
                                 f"lower < upper")

    @classmethod
    def from_ranges(cls, ranges: Mapping[str, Any], step: Step, height: float | None = None
                    ) -> "GeneBounds":
        """Bounds from gene ranges in the units of a preset's ``[genes]`` (e.g.
        :attr:`ga.GASettings.gene_ranges`), scaled to ``step``.

        Parameters
        ----------
        ranges : mapping
            Gene name → ``[low, high]`` (``y0`` in m, ``xd0`` in units of ``L/T``, ``x1``,
            ``x2`` of ``L``, ``t1``, ``t2`` of ``T``, ``k1``, ``k2`` in 1).
        step : Step
            Positions scale with ``L``, times with ``T``, the speed with ``L/T``.
        height : float or None
            Constant-height run: ``y0 = height`` [m], ``k1 = k2 = 1`` fixed; ``None``: all free.

        Returns
        -------
        GeneBounds
            In SI units (:data:`GENE_UNITS`).

        Raises
        ------
        ValueError
            A gene missing from the section, or a bound that is not a ``[low, high]`` pair.
        """
        genes = dict(ranges)
        missing = [name for name in GENE_NAMES if name not in genes]
        if missing:
            raise ValueError(f"[genes] is missing {missing}: it needs one [low, high] per gene "
                             f"of {GENE_NAMES}")
        lower, upper = np.empty(len(GENE_NAMES)), np.empty(len(GENE_NAMES))
        for i, name in enumerate(GENE_NAMES):
            pair = genes[name]
            if len(pair) != 2:
                raise ValueError(f"[genes] {name} = {pair!r}: expected [low, high]")
            scale = _scale(_SCALE_KIND[name], step)
            lower[i], upper[i] = float(pair[0]) * scale, float(pair[1]) * scale
        free = np.ones(len(GENE_NAMES), dtype=bool)
        if height is not None:
            for name, value in (("y0", height), ("k1", 1.0), ("k2", 1.0)):
                i = GENE_NAMES.index(name)
                lower[i] = upper[i] = float(value)
                free[i] = False
        return cls(lower, upper, free)

    @property
    def free_lower(self) -> np.ndarray:
        """Lower bounds of the free genes, shape ``(n_free,)``."""
        return self.lower[self.free]

    @property
    def free_upper(self) -> np.ndarray:
        """Upper bounds of the free genes, shape ``(n_free,)``."""
        return self.upper[self.free]

    @property
    def free_names(self) -> tuple[str, ...]:
        """Names of the free genes, in :data:`GENE_NAMES` order."""
        return tuple(name for name, f in zip(GENE_NAMES, self.free) if f)

    def expand(self, free_genes: np.ndarray) -> np.ndarray:
        """Full gene vectors from free ones.

        Parameters
        ----------
        free_genes : ndarray, shape (P, n_free) or (n_free,)
            Values of the free genes [SI], in :attr:`free_names` order.

        Returns
        -------
        ndarray, shape (P, 8) or (8,)
            The fixed genes filled in from ``lower``.
        """
        free_genes = np.asarray(free_genes, dtype=float)
        full = np.broadcast_to(self.lower, free_genes.shape[:-1] + (len(GENE_NAMES),)).copy()
        full[..., self.free] = free_genes
        return full

    def contains(self, genes: np.ndarray) -> np.ndarray:
        """Whether full gene vectors lie inside the box (bounds included).

        Parameters
        ----------
        genes : ndarray, shape (..., 8)
            Gene vectors [SI].

        Returns
        -------
        ndarray of bool, shape (...)
        """
        genes = np.asarray(genes, dtype=float)
        return np.all((genes >= self.lower) & (genes <= self.upper), axis=-1)

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """``{gene: (lower, upper)}`` in SI units."""
        return {name: (float(lo), float(hi))
                for name, lo, hi in zip(GENE_NAMES, self.lower, self.upper)}


@dataclass(frozen=True, eq=False)
class Polynomials:
    """The waypoint polynomials of a population, in normalized time ``s = t / T``.

    Attributes
    ----------
    x : ndarray, shape (P, 6)
        Coefficients of ``x(s) = Σ x[:, k] s^k`` [m], ascending powers.
    y : ndarray, shape (P, 4) or (P, 5)
        Coefficients of ``y(s)`` [m], ascending powers: the cubic, or the quartic when ``ẏ`` is
        periodic (:func:`polynomials` with ``periodic_vertical_velocity=True``).
    duration : float
        Step time ``T`` [s].
    """

    x: np.ndarray
    y: np.ndarray
    duration: float

    @property
    def size(self) -> int:
        """Number of individuals ``P``."""
        return self.x.shape[0]

    @property
    def y_degree(self) -> int:
        """Degree of ``y``: 3 (cubic) or 4 (quartic, periodic ``ẏ``)."""
        return self.y.shape[1] - 1

    def states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States and jerks at times ``t``.

        Parameters
        ----------
        t : ndarray, shape (K,) or (P, K)
            Times [s], shared by every individual or one row each.

        Returns
        -------
        state : ndarray, shape (P, 6, K)
            ``x, y, xd, yd, xdd, ydd`` [SI].
        jerk : ndarray, shape (P, 2, K)
            ``xddd, yddd`` [m/s³].
        """
        s = np.broadcast_to(np.asarray(t, dtype=float) / self.duration,
                            (self.size,) + np.shape(t)[-1:])
        rows = np.empty((self.size, 8, s.shape[-1]))
        for first, coefficients in enumerate((self.x, self.y)):
            for derivative in range(4):
                derived = np.polynomial.polynomial.polyder(coefficients, derivative, axis=1)
                value = np.polynomial.polynomial.polyval(s, derived.T[..., None], tensor=False)
                rows[:, first + 2 * derivative] = value / self.duration**derivative
        return rows[:, :6], rows[:, 6:]


def power_row(s: Any, degree: int, derivative: int = 0) -> list[Any]:
    """A row of the interpolation conditions: ``d^k/ds^k [1, s, ..., s^degree]``.

    Parameters
    ----------
    s : float, ndarray or casadi.SX
        Normalized time ``t / T`` [-].
    degree : int
        Degree of the polynomial.
    derivative : int
        ``k``, the order of the derivative.

    Returns
    -------
    list
        ``degree + 1`` entries of the type of ``s`` (zeros below the derivative's order).
    """
    row: list[Any] = []
    for k in range(degree + 1):
        factor = math.prod(range(k - derivative + 1, k + 1)) if k >= derivative else 0
        row.append(factor * s ** (k - derivative) if k >= derivative else 0 * s)
    return row


def interpolation_conditions(genes: Any, step: Step, periodic_vertical_velocity: bool = False,
                             ) -> tuple[list, list, list, list]:
    """The waypoint conditions as rows and right-hand sides, in normalized time ``s = t / T``.

    Written once for both numpy (one column per individual) and CasADi (symbols).

    Parameters
    ----------
    genes : sequence of 8
        ``y0, xd0, x1, k1, t1, x2, k2, t2`` [SI] (floats, arrays ``(P,)`` or CasADi expressions).
    step : Step
        Step length ``L`` [m] and time ``T`` [s].
    periodic_vertical_velocity : bool
        ``False``: ``y`` is the cubic through the four points. ``True``: the quartic through the
        same points with ``y'(0) − y'(1) = 0`` (``ẏ(0) = ẏ(T)``) as a fifth row.

    Returns
    -------
    x_rows, x_values : list
        Six rows of the quintic's conditions ``x(0), x(s1), x(s2), x(1), x'(0), x'(1)`` and their
        values ``-L/2, x1, x2, L/2, T xd0, T xd0``.
    y_rows, y_values : list
        Four rows of the cubic's ``y(0), y(s1), y(s2), y(1)`` and ``y0, k1 y0, k2 y0, y0``; with
        ``periodic_vertical_velocity`` five rows of the quartic, the fifth ``y'(0) − y'(1)`` with
        the value 0.
    """
    y0, xd0, x1, k1, t1, x2, k2, t2 = genes
    length, duration = step.length, step.duration
    s1, s2 = t1 / duration, t2 / duration
    zero, one = 0 * s1, 0 * s1 + 1
    x_rows = [power_row(zero, X_DEGREE), power_row(s1, X_DEGREE), power_row(s2, X_DEGREE),
              power_row(one, X_DEGREE), power_row(zero, X_DEGREE, 1), power_row(one, X_DEGREE, 1)]
    x_values = [zero - length / 2, x1, x2, zero + length / 2, xd0 * duration, xd0 * duration]
    degree = y_degree(periodic_vertical_velocity)
    y_rows = [power_row(zero, degree), power_row(s1, degree), power_row(s2, degree),
              power_row(one, degree)]
    y_values = [y0, k1 * y0, k2 * y0, y0]
    if periodic_vertical_velocity:
        y_rows.append([start - end for start, end in zip(power_row(zero, degree, 1),
                                                          power_row(one, degree, 1))])
        y_values.append(zero)
    return x_rows, x_values, y_rows, y_values


def polynomials(genes: np.ndarray, step: Step, periodic_vertical_velocity: bool = False,
                ) -> Polynomials:
    """Solve the waypoint polynomials of a population (stacked linear systems, no loop).

    Parameters
    ----------
    genes : ndarray, shape (P, 8) or (8,)
        Full gene vectors in the order :data:`GENE_NAMES` [SI].
    step : Step
        Step length ``L`` [m] and time ``T`` [s].
    periodic_vertical_velocity : bool
        ``y`` is the quartic with ``ẏ(0) = ẏ(T)`` instead of the cubic
        (:func:`interpolation_conditions`); the quintic ``x`` is the same either way.

    Returns
    -------
    Polynomials
        ``P`` quintics ``x`` and cubics (or quartics) ``y``.

    Raises
    ------
    ValueError
        If a waypoint time is not strictly inside ``(0, T)`` or ``t1 >= t2`` (singular system),
        or ``periodic_vertical_velocity`` is not a bool.
    """
    periodic = check_flag("periodic_vertical_velocity", periodic_vertical_velocity)
    genes = np.atleast_2d(np.asarray(genes, dtype=float))
    if genes.ndim != 2 or genes.shape[-1] != len(GENE_NAMES):
        raise ValueError(f"genes has shape {genes.shape}: expected (P, 8)")
    t1, t2 = genes[:, 4], genes[:, 7]
    if not np.all((0 < t1) & (t1 < t2) & (t2 < step.duration)):
        raise ValueError(f"waypoint times must satisfy 0 < t1 < t2 < T = {step.duration:g} s")
    x = solve_stacked(*interpolation_systems(genes, step, periodic, "x"))  # (P, 6)
    y = solve_stacked(*interpolation_systems(genes, step, periodic, "y"))  # (P, 4|5)
    return Polynomials(x=x, y=y, duration=float(step.duration))


def solve_stacked(matrix: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Solve stacked small linear systems by Gaussian elimination with partial pivoting.

    Every operation is an elementwise IEEE ``+ − × ÷`` or a comparison over the stack, in a fixed
    order, so the result is the same bit for bit on every CPU (``numpy.linalg.solve`` calls
    LAPACK, whose kernels round differently per CPU). The pivot is the row of largest magnitude
    in the column (the first such row on ties), as LAPACK's ``getrf`` chooses it.

    Parameters
    ----------
    matrix : ndarray, shape (P, n, n)
        Nonsingular matrices.
    values : ndarray, shape (P, n, 1) or (P, n)
        Right-hand sides.

    Returns
    -------
    ndarray, shape (P, n)
        The solutions.
    """
    a = np.array(matrix, dtype=float)
    count, size = a.shape[0], a.shape[1]
    b = np.array(values, dtype=float).reshape(count, size)
    rows = np.arange(count)
    for column in range(size):
        pivot = column + np.argmax(np.abs(a[:, column:, column]), axis=1)
        for array in (a, b):                     # swap the pivot row into place
            held = array[rows, pivot].copy()
            array[rows, pivot] = array[:, column]
            array[:, column] = held
        factor = a[:, column + 1:, column] / a[:, column, None, column]     # (P, n - column - 1)
        a[:, column + 1:, column:] -= factor[:, :, None] * a[:, column, None, column:]
        b[:, column + 1:] -= factor * b[:, column, None]
    solution = np.empty_like(b)
    for row in range(size - 1, -1, -1):          # back substitution, left to right in each row
        total = b[:, row].copy()
        for k in range(row + 1, size):
            total -= a[:, row, k] * solution[:, k]
        solution[:, row] = total / a[:, row, row]
    return solution


@cache
def _constant_rows(degree: int, periodic_vertical_velocity: bool) -> tuple[np.ndarray, ...]:
    """The rows of :func:`interpolation_conditions` at ``s = 0`` and ``s = 1`` (no gene in them)."""
    zero, one = np.zeros(1), np.ones(1)
    rows = [power_row(zero, degree), power_row(one, degree), power_row(zero, degree, 1),
            power_row(one, degree, 1)]
    if periodic_vertical_velocity:
        rows.append([a - b for a, b in zip(rows[2], rows[3])])
    return tuple(np.stack(np.broadcast_arrays(*row), axis=-1)[0] for row in rows)


def interpolation_systems(genes: np.ndarray, step: Step, periodic_vertical_velocity: bool,
                          coordinate: str) -> tuple[np.ndarray, np.ndarray]:
    """The stacked linear systems of :func:`interpolation_conditions` for numpy genes.

    The same numbers as stacking :func:`interpolation_conditions` (tested), with the rows at
    ``s = 0`` and ``s = 1`` built once: the GA solves these for every batch.

    Parameters
    ----------
    genes : ndarray, shape (P, 8)
        Full gene vectors [SI].
    step : Step
        Step length and time.
    periodic_vertical_velocity : bool
        The quartic ``y`` with ``ẏ(0) = ẏ(T)``.
    coordinate : {"x", "y"}
        The quintic ``x`` or the cubic (quartic) ``y``.

    Returns
    -------
    matrix : ndarray, shape (P, n, n)
    values : ndarray, shape (P, n, 1)
    """
    y0, xd0, x1, k1, t1, x2, k2, t2 = genes.T
    s1, s2 = t1 / step.duration, t2 / step.duration
    count = genes.shape[0]
    degree = X_DEGREE if coordinate == "x" else y_degree(periodic_vertical_velocity)
    periodic = periodic_vertical_velocity and coordinate == "y"
    at_zero, at_one, slope_zero, slope_one, *extra = _constant_rows(degree, periodic)
    matrix = np.empty((count, degree + 1, degree + 1))
    values = np.empty((count, degree + 1, 1))
    matrix[:, 0], matrix[:, 3] = at_zero, at_one
    for row, s in ((1, s1), (2, s2)):
        for k, entry in enumerate(power_row(s, degree)):
            matrix[:, row, k] = entry
    if coordinate == "x":
        matrix[:, 4], matrix[:, 5] = slope_zero, slope_one
        for row, value in enumerate((0.0 - step.length / 2, x1, x2, 0.0 + step.length / 2,
                                     xd0 * step.duration, xd0 * step.duration)):
            values[:, row, 0] = value
    else:
        for row, constant in enumerate(extra):
            matrix[:, 4 + row] = constant
        for row, value in enumerate((y0, k1 * y0, k2 * y0, y0, *[0.0] * len(extra))):
            values[:, row, 0] = value
    return matrix, values
