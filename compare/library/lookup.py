"""Real-time lookup in a gait library: the optimum at any ``(L, T)`` inside the grid.

Why this interpolant. Every optimum is a piecewise polynomial in the normalized time
``τ = t / T`` (degree ``d`` per mesh interval). The table puts all of them on one mesh, the union
of their meshes (a point's dense repair only refines the library's mesh), so that each optimum is
*exactly* its polynomials there: the values at the ``d + 1`` nodes of each union interval, which
lie inside one interval of the point's own mesh. Stored are the derivatives with respect to
``τ`` (``x, T ẋ, T² ẍ`` and the same for ``y``), which are linear in each other, and these are
interpolated bilinearly over ``(L, T²)``. In normalized time the step's physics sees ``T`` only
as ``T²`` (``m (Y Ẍ − X (Ÿ + g T²)) / T²`` is the ankle torque, and the Coulomb force enters the
leg's force balance beside ``m g``, so as ``F_c T²`` too; only the friction smoothing's
``tanh(Ẏ / (T ε))`` breaks this): linear in ``T²`` is the natural interpolation. On the minimum-TC
library of the default grid it cut the optimality gap at five held-out points about 4.5-fold
against linear in ``T`` (from 1–261 % to 0.4–58 %; ``T³``, ``1 / T`` and ``1 / T²`` were worse).
Hence the lookup

- returns a grid point's optimum exactly (to round-off);
- is itself a chain of integrators: its ``ẋ`` is the derivative of its ``x``, on the same
  polynomial basis as :meth:`ocp.Solution.states_at`;
- keeps every linear boundary condition of the step: ``x(0) = −L/2``, ``x(T) = L/2`` (linear in
  ``L``), ``ẋ(0) = ẋ(T)``, ``y(0) = y(T)`` (and ``ẏ(0) = ẏ(T)`` when imposed);
- costs one weighted sum of four arrays (a few thousand numbers): microseconds.

The paper proposes a neural network instead; with 99 optima per cost a network would need
training, would not reproduce the grid's optima, and would not keep the boundary conditions. What
bilinear interpolation does not keep are the nonlinear path constraints (ZMP, reach): between grid
points the result is a blend, measured in ``benchmarks/library.py`` (optimality gap against a
fresh :func:`ocp.solve` and the constraints on a dense sampling). With exact friction the phases'
switch times move from point to point; the table's union mesh then has many intervals, and the
blend smears the switch (the lookup samples with the smooth sign of the robot's ``ε``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

import ocp
from ocp.checks import check_int, check_real
from ocp.solution import sample_trajectory

from .status import SOLVED

if TYPE_CHECKING:                     # the library's type only: lookup stands below it
    from .points import Library

_SCALE_POWERS = np.array([0, 0, 1, 1, 2, 2])
"""``T`` to this power turns each state of :data:`ocp.STATE` into its ``τ``-derivative."""


@dataclass(frozen=True, eq=False)
class Lookup:
    """An interpolated optimum: a trajectory with ``states_at(t)`` and ``sample(n)``.

    Attributes
    ----------
    step : ocp.Step
        The queried step.
    robot : ocp.Robot
    mesh : ndarray, shape (M + 1,)
        Normalized mesh of the table (fractions of ``T``).
    nodes : ndarray, shape (6, M, d + 1)
        The state at each interval's start and collocation points, SI.
    collocation : ocp.collocation.Collocation
        The polynomial basis.
    """

    step: ocp.Step
    robot: ocp.Robot
    mesh: np.ndarray = field(repr=False)
    nodes: np.ndarray = field(repr=False)
    collocation: ocp.collocation.Collocation = field(repr=False)

    def states_at(self, t: Any) -> tuple[np.ndarray, np.ndarray]:
        """State ``(6, K)`` and jerk ``(2, K)`` at times ``t`` in ``[0, T]`` [s], as
        :meth:`ocp.Solution.states_at`."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        duration = self.step.duration
        if not np.all(np.isfinite(t)) or np.any(t < -1e-12) or np.any(t > duration * (1 + 1e-12)):
            raise ValueError(f"t must be finite and lie in [0, {duration:g}] s")
        mesh = self.mesh * duration
        interval = np.clip(np.searchsorted(mesh, t, side="right") - 1, 0, mesh.size - 2)
        steps = np.diff(mesh)[interval]
        local = np.clip((t - mesh[interval]) / steps, 0.0, 1.0)
        coefficients = self.collocation
        nodes = self.nodes[:, interval, :]
        state = np.einsum("skr,kr->sk", nodes, coefficients.basis(local))
        slope = coefficients.basis_derivative(local) / steps[:, None]
        jerk = np.einsum("skr,kr->sk", nodes[[4, 5]], slope)
        return state, jerk

    def sample(self, n: int = 2001) -> dict[str, np.ndarray]:
        """Equally spaced samples (:data:`ocp.SAMPLE_FIELDS`), as :meth:`ocp.Solution.sample`."""
        t = np.linspace(0.0, self.step.duration, check_int("n", n, 2))
        return sample_trajectory(t, *self.states_at(t), self.robot)


class Table:
    """The interpolation table of one cost of a library (built once, then each lookup is cheap).

    Parameters
    ----------
    library : Library
    cost : str
    """

    def __init__(self, library: Library, cost: str) -> None:
        sweep = library.sweeps[cost]
        self.robot = library.robot
        self.lengths, self.durations = library.lengths, library.durations
        self.cost = cost
        solved: dict[tuple[int, int], ocp.Solution] = {}
        for index, point in sweep.points.items():
            if point.status == SOLVED:
                if point.solution is None:
                    raise ValueError(f"the {cost} library's point {index} is solved but holds "
                                     f"no solution")
                solved[index] = point.solution
        if not solved:
            raise ValueError(f"the {cost} library has no solved point to look up")
        first = next(iter(solved.values()))
        self.collocation = first.transcription.collocation
        fractions = [np.asarray(s.mesh_times / s.step.duration if s.friction_sign == "exact"
                                else s.transcription.mesh) for s in solved.values()]
        self.mesh = np.unique(np.concatenate(fractions))
        tau = self.collocation.tau
        fraction = (self.mesh[:-1, None] + np.diff(self.mesh)[:, None] * tau[None, :])
        shape = (self.lengths.size, self.durations.size, 6, self.mesh.size - 1, tau.size)
        self.values = np.full(shape, np.nan)
        for (i, j), solution in solved.items():
            duration = solution.step.duration
            state, _ = solution.states_at((fraction * duration).ravel())
            scale = duration ** _SCALE_POWERS
            self.values[i, j] = (state * scale[:, None]).reshape(6, *fraction.shape)
        self.solved = np.zeros(shape[:2], dtype=bool)
        for index in solved:
            self.solved[index] = True

    def trajectory(self, length: float, duration: float) -> Lookup:
        """The bilinear interpolant over ``(L, T²)`` at ``(length, duration)`` (see the module).

        Raises
        ------
        ValueError
            ``length`` or ``duration`` outside the grid, or a corner of its cell not solved.
        """
        length = check_real("length", length, float(self.lengths[0]), float(self.lengths[-1]),
                            unit="m")
        duration = check_real("duration", duration, float(self.durations[0]),
                              float(self.durations[-1]), unit="s")
        i, u = _cell(self.lengths, length)
        j, v = _cell(self.durations ** 2, duration ** 2)     # linear in T² (see the module)
        corners = [(i, j, (1 - u) * (1 - v)), (i + 1, j, u * (1 - v)), (i, j + 1, (1 - u) * v),
                   (i + 1, j + 1, u * v)]
        corners = [(a, b, weight) for a, b, weight in corners if weight != 0.0]
        missing = [(a, b) for a, b, _ in corners if not self.solved[a, b]]
        if missing:
            raise ValueError(f"(length, duration) = ({length:g} m, {duration:g} s): the grid "
                             f"points {missing} of its cell are not solved in the {self.cost} "
                             f"library")
        values = corners[0][2] * self.values[corners[0][0], corners[0][1]]
        for a, b, weight in corners[1:]:
            values = values + weight * self.values[a, b]
        nodes = values / (duration ** _SCALE_POWERS)[:, None, None]
        return Lookup(ocp.Step(length, duration), self.robot, self.mesh, nodes, self.collocation)


def _cell(axis: np.ndarray, value: float) -> tuple[int, float]:
    """The cell ``[axis[k], axis[k + 1]]`` holding ``value`` and the fraction in it; a grid
    value gives fraction 0 (or 1 at the last), so that it picks that point alone."""
    k = int(np.clip(np.searchsorted(axis, value, side="right") - 1, 0, axis.size - 2))
    fraction = (value - axis[k]) / (axis[k + 1] - axis[k])
    return k, float(fraction)


def table_of(library: Library, cost: str) -> Table:
    """The library's :class:`Table` of ``cost``, built on first use and kept with the library."""
    cache = library.__dict__.setdefault("_tables", {})
    if cost not in cache:
        cache[cost] = Table(library, cost)
    return cache[cost]
