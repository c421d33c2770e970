"""The gait library's data: how points are solved (:class:`Settings`), one finished point
(:class:`Point`), a point waiting for its next attempt (:class:`Retry`), one cost over the grid
(:class:`Sweep`) and the library (:class:`Library`). No solving here: see
:mod:`compare.library`."""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import ocp

from ..crossval import margins
from ..settings import Study
from .lookup import table_of
from .status import FAILED, SOLVED

DEFAULT_LENGTHS = (0.02, 0.12, 11)
"""Default step lengths [m]: ``numpy.linspace(0.02, 0.12, 11)``."""

DEFAULT_DURATIONS = (0.4, 1.2, 9)
"""Default step durations [s]: ``numpy.linspace(0.4, 1.2, 9)``."""

CHECKPOINT_SECONDS = 30.0
"""A running sweep writes its file at most this often (and at the end)."""

METRIC_SAMPLES = 2001
"""Samples of each optimum for its margins and height range."""

METRICS = ("energy", "torque_change", "zmp_margin", "contact_margin", "velocity_jump",
           "flight_fraction", "height_min", "height_max")
"""Per point numbers of :meth:`Sweep.metric`: ``J_CE`` [N² m² s], ``J_TC`` [N² m²/s], the
margins of :func:`compare.crossval.margins` [m, m/s², m/s, 1], the lowest and highest ``y`` [m]."""


LIBRARY_IPOPT = {"fast_step_computation": "yes", "mumps_scaling": 0}
"""Ipopt options of a library's solves. A warm re-solve is about 10 Ipopt iterations, and three
quarters of its time is the linear algebra of the KKT systems (Ipopt's timing statistics);
these two skip the residual check of each step's linear solve and MUMPS's scaling of each
factorization (their effect on the warm re-solve time: benchmarks/RESULTS.md, "Gait library").
A point still succeeds only if Ipopt converged and the dense check holds."""


@dataclass(frozen=True)
class Settings:
    """How every point of a library is solved (one mesh for all: the lookup interpolates on it).

    Attributes
    ----------
    name : str
        The name of the problem's preset, a label the library's file keeps (its ``preset``
        attribute): ``"paper"`` (smooth friction sign) or ``"consistent"`` (exact sign,
        periodic ``ẏ``); :meth:`of` sets it with :attr:`problem`.
    intervals : int
        Mesh intervals of the library's mesh (equal; the dense repair may refine a point's own).
    degree : int
        Collocation points per interval.
    dense_repair : int
        Most dense-repair rounds per point (:func:`ocp.solver.repair_dense`); 10 (the most),
        where :func:`ocp.solve` makes 2: the paper's minimum-CE optima touch the ZMP bound and
        are not mesh-converged, and on the default grid the graded repair needed 3 rounds in
        the median and all 10 at one point (so a harder grid may need more than the cap).
    ipopt_options : dict
        Passed to :func:`ocp.solve`; default :data:`LIBRARY_IPOPT` (``{"max_iter": 1}`` forces
        failures in tests).
    repair : str
        How a round refines the failing intervals: ``"graded"`` (split by the size of the
        violation, :func:`ocp.solver.graded_parts`) or ``"bisect"`` (what :func:`ocp.solve`
        does; with 6 rounds it left 28 of the 99 minimum-CE points of the default grid failing
        the dense check by 1.2e-6 to 7.8e-6; version-1 files without this setting read so,
        :mod:`compare.store.legacy`).
    problem : ocp.Problem
        The problem of the preset ``name``: its robot (the sweep's robot), step (the grid
        point nearest it is the seed), periodicity and friction sign; each point sets its own
        step and cost, the robot is the sweep's. Default ``ocp.Problem.paper()``.
    """

    name: str = "paper"
    intervals: int = 40
    degree: int = 3
    dense_repair: int = 10
    ipopt_options: Mapping[str, Any] = field(default_factory=lambda: dict(LIBRARY_IPOPT))
    repair: str = "graded"
    problem: ocp.Problem = field(default_factory=ocp.Problem.paper)

    @classmethod
    def of(cls, study: Study, **changes: Any) -> "Settings":
        """The settings of a library of ``study``'s problem (its ``name`` and ``problem``);
        keyword arguments set the other fields (``intervals=20`` ...)."""
        return cls(name=study.name, problem=study.problem, **changes)

    @property
    def friction_sign(self) -> ocp.FrictionSign:
        """``"smooth"`` or ``"exact"``: the problem's ``friction_sign``."""
        return self.problem.friction_sign

    @property
    def periodic(self) -> bool:
        """The problem's ``periodic_vertical_velocity``."""
        return self.problem.periodic_vertical_velocity


@dataclass(frozen=True, eq=False)
class Point:
    """One finished grid point of one cost.

    Attributes
    ----------
    status : str
        :data:`SOLVED` (the solution converged and every constraint holds between the points:
        a walk the robot can make) or :data:`FAILED`.
    message : str
        Why it failed, in words; for a solved point whose J is not its walk's integral
        (:attr:`ocp.Solution.integral_gap`), that (``solution.failure``); else empty.
    source : tuple of int
        Grid index ``(i, j)`` of the neighbour the last attempt started from; ``(-1, -1)``: cold
        (the seed) or none (no candidate was solved).
    attempts : int
        Solves made (one per candidate tried).
    solution : ocp.Solution or None
        The last attempt's result (after the dense repair); ``None`` when no attempt was made.
    warm : ocp.Solution or None
        The same on the library's mesh, before any repair: what the neighbours start from.
    wall_time : float
        Wall time of the job(s) [s], in the worker.
    """

    status: str
    message: str
    source: tuple[int, int]
    attempts: int
    solution: ocp.Solution | None
    warm: ocp.Solution | None
    wall_time: float


REPAIRS = ("graded", "bisect")
"""The values of :attr:`Settings.repair`."""


@dataclass(frozen=True, eq=False)
class Retry:
    """A point of a running sweep that failed an attempt and waits for its next candidate.

    Kept in the library's file at every checkpoint, so that a resumed sweep goes on from the
    next candidate as an uninterrupted one does (and does not repeat a failed attempt).

    Attributes
    ----------
    candidate : int
        Index of the next candidate to try (:func:`compare.library.candidates`).
    tries : int
        Attempts made so far (jobs that raised included).
    spent : float
        Wall time of those attempts' jobs [s].
    last : Point or None
        The last failed attempt: reported as the point's result when no candidate is left.
    """

    candidate: int
    tries: int
    spent: float
    last: Point | None


@dataclass(frozen=True, eq=False)
class Sweep:
    """The points of one cost over the grid.

    Attributes
    ----------
    cost : str
        ``"energy"`` or ``"torque_change"``.
    lengths, durations : ndarray
        The grid [m], [s].
    points : dict of (i, j) to Point
        Finished points (all of them after a complete sweep).
    pending : dict of (i, j) to Retry
        Unfinished points that failed an attempt (empty after a complete sweep).
    """

    cost: str
    lengths: np.ndarray
    durations: np.ndarray
    points: dict[tuple[int, int], Point]
    pending: dict[tuple[int, int], Retry] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Every grid point is finished (solved or failed)."""
        return len(self.points) == self.lengths.size * self.durations.size

    def status(self) -> np.ndarray:
        """Status per point, shape ``(len(lengths), len(durations))``; ``""`` where not finished."""
        table = np.full((self.lengths.size, self.durations.size), "", dtype=object)
        for index, point in self.points.items():
            table[index] = point.status
        return table.astype(str)

    def metric(self, name: str) -> np.ndarray:
        """One of :data:`METRICS` per point (NaN where not solved), shape ``(nL, nT)``."""
        if name not in METRICS:
            raise ValueError(f"name = {name!r} is not allowed: choose one of {METRICS}")
        table = np.full((self.lengths.size, self.durations.size), np.nan)
        for index, point in self.points.items():
            if point.status == SOLVED:
                if point.solution is None:
                    raise ValueError(f"the {self.cost} library's point {index} is solved but "
                                     f"holds no solution")
                table[index] = point_metrics(point.solution)[name]
        return table


def starts_neighbours(point: Point) -> bool:
    """Whether a finished point can warm-start its neighbours: its solve on the library's mesh
    converged (a point that failed only the dense check after it is still an Ipopt optimum
    there, and a good start; it stays reported as failed)."""
    return point.warm is not None and point.warm.converged


_METRICS: dict[int, dict[str, float]] = {}
""":func:`point_metrics` of the solutions alive, by ``id``; an entry goes with its solution."""


def point_metrics(solution: ocp.Solution) -> dict[str, float]:
    """:data:`METRICS` of one optimum (computed once per solution object)."""
    cached = _METRICS.get(id(solution))
    if cached is not None:
        return cached
    samples = solution.sample(METRIC_SAMPLES)
    values = {"energy": solution.energy, "torque_change": solution.torque_change,
              **margins(samples, solution.robot),
              "height_min": float(samples["y"].min()), "height_max": float(samples["y"].max())}
    _METRICS[id(solution)] = values
    weakref.finalize(solution, _METRICS.pop, id(solution), None)
    return values


@dataclass(frozen=True, eq=False)
class Library:
    """Optimal steps over a grid of ``(L, T)``, one :class:`Sweep` per cost.

    Attributes
    ----------
    robot : ocp.Robot
    settings : Settings
    lengths, durations : ndarray
        Step lengths [m] and durations [s], rising.
    sweeps : dict of str to Sweep
        By cost.
    wall_time : float
        Wall time of the sweeps that made it [s] (summed over resumed runs).
    """

    robot: ocp.Robot
    settings: Settings
    lengths: np.ndarray
    durations: np.ndarray
    sweeps: dict[str, Sweep]
    wall_time: float = 0.0

    @property
    def complete(self) -> bool:
        """Every point of every cost is finished."""
        return all(sweep.complete for sweep in self.sweeps.values())

    def counts(self) -> dict[str, dict[str, int]]:
        """Per cost: points ``solved``, ``failed`` and ``missing``."""
        total = self.lengths.size * self.durations.size
        out = {}
        for cost, sweep in self.sweeps.items():
            status = [point.status for point in sweep.points.values()]
            out[cost] = {SOLVED: status.count(SOLVED), FAILED: status.count(FAILED),
                         "missing": total - len(status)}
        return out

    def trajectory(self, length: float, duration: float, cost: str | None = None):
        """The interpolated optimum at ``(length, duration)``, in well under a millisecond.

        See :mod:`compare.library.lookup` (:class:`compare.library.lookup.Lookup`): a trajectory with
        ``states_at(t)`` and ``sample(n)``, exactly the stored optimum at a grid point.

        Parameters
        ----------
        length : float
            Step length ``L`` [m], within the grid.
        duration : float
            Step time ``T`` [s], within the grid.
        cost : str, optional
            Which sweep; default the only one, or ``"energy"``.
        """
        return table_of(self, self._cost(cost)).trajectory(length, duration)

    def _cost(self, cost: str | None) -> str:
        if cost is None:
            cost = next(iter(self.sweeps)) if len(self.sweeps) == 1 else "energy"
        if cost not in self.sweeps:
            raise ValueError(f"cost = {cost!r} is not in this library: it holds "
                             f"{sorted(self.sweeps)}")
        return cost
