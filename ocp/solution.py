"""The result of a collocation solve, sampled from its collocation polynomials."""

from __future__ import annotations

import hashlib
import pickle
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .checks import check_int
from .model import CONSTRAINTS, STATE, for_robot
from .parameters import Robot, objective_of
from .problem import HoldsProblem, Problem
from .integrals import integral_failures
from .trajectory import loopholes

if TYPE_CHECKING:
    from .collocation import Transcription

SAMPLE_FIELDS = ("t", "x", "y", "xd", "yd", "xdd", "ydd", "ankle_torque", "prismatic_torque",
                 "zmp")
"""Keys of :meth:`Solution.sample` (and of every trajectory result of the project)."""

DENSE_CHECK_POINTS = 51
"""Check points per interval (ends included) of the constraint check after a solve."""


DENSE_TOLERANCE = 1e-6
"""The largest value of a path constraint ``g ≤ 0`` accepted on the dense check after a solve,
in the SI units of each ``g`` (m²/s² for the ZMP rows, m/s² for the contact, m for the leg length
and the height, 1 for the torque limits)."""


def dense_tolerance() -> float:
    """:data:`DENSE_TOLERANCE`, the largest ``g`` accepted on the dense check."""
    return DENSE_TOLERANCE

SAMPLE_UNITS = {"t": "s", "x": "m", "y": "m", "xd": "m/s", "yd": "m/s", "xdd": "m/s^2",
                "ydd": "m/s^2", "ankle_torque": "N m", "prismatic_torque": "N m", "zmp": "m"}
"""SI unit of each sample field."""


class SolveError(RuntimeError):
    """Raised by ``ocp.solve(..., raise_on_failure=True)`` when the solve is not a success.

    Attributes
    ----------
    solution : Solution
        The failed solution, for inspection.
    """

    def __init__(self, solution: "Solution") -> None:
        super().__init__(f"collocation solve failed after {solution.iterations} iterations: "
                         f"{solution.failure}")
        self.solution = solution


@dataclass(frozen=True)
class Stage:
    """One Ipopt solve of the friction-smoothing continuation.

    Attributes
    ----------
    friction_smoothing : float
        ``ε`` of this stage [m/s].
    status : str
        Ipopt's return status.
    iterations : int
        Ipopt iterations.
    solve_time : float
        Wall time of the solve [s].
    solver : str
        The NLP solver of this stage: ``"ipopt"`` or ``"fatrop"``
        (:attr:`ocp.DirectCollocation.solver`).
    """

    friction_smoothing: float
    status: str
    iterations: int
    solve_time: float
    solver: str = "ipopt"


START_DEFAULT = "default walk"
""":attr:`Solution.start` of a solve from the default initial guess."""

START_OWN = "the guess's own NLP with its multipliers"
""":attr:`Solution.start` of a warm start on the guess's NLP (mesh, phases) and duals."""

START_OWN_PRIMAL = "the guess's own NLP"
""":attr:`Solution.start` of a start on the guess's NLP from its variables only (another cost,
height or periodicity)."""

START_READ = "the guess read at this NLP's points"
""":attr:`Solution.start` of a guess evaluated or interpolated onto another NLP."""


@dataclass(frozen=True, eq=False)
class Solution(HoldsProblem):
    """A collocation solution of one step.

    Attributes
    ----------
    success : bool
        ``True`` only when Ipopt converged (:attr:`converged`) AND every path constraint holds
        on the dense check between the points where the NLP imposed it (:attr:`constraint_max`
        within :func:`dense_tolerance`) AND :attr:`energy` and :attr:`torque_change` are the
        integrals of the solved walk to :data:`ocp.integrals.INTEGRAL_TOLERANCE` relative
        (:attr:`integral_gap`). ``Solved_To_Acceptable_Level`` or any failure is ``False``;
        :attr:`failure` says why in words.
    status : str
        Ipopt's return status of the last solve, in its own words.
    converged : bool
        The last Ipopt solve returned ``Solve_Succeeded``.
    energy : float
        ``J_CE = ½ ∫ (τ² + τ_f²) dt`` [N² m² s], by the collocation quadrature.
    torque_change : float
        ``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt`` [N² m² / s], by the collocation quadrature.
    problem : Problem
        The problem solved (robot, step, cost, height, periodicity, friction sign, the user's
        own cost and constraints), the one given to :func:`ocp.solve`; :attr:`robot`,
        :attr:`step`, :attr:`cost` (by name), :attr:`height` and
        :attr:`periodic_vertical_velocity` read it.
    iterations : int
        Ipopt iterations, summed over the continuation stages.
    solve_time : float
        Wall time of all Ipopt solves [s] (building the NLP excluded).
    build_time : float
        Wall time spent building the NLP for this call [s] (0 when it was cached).
    stages : tuple of Stage
        The continuation on the friction smoothing, first to last.
    interval_error : ndarray, shape (N,), or None
        Estimated relative state error per mesh interval, set by :func:`ocp.refine_mesh` (``None``
        until estimated; see :mod:`ocp.accuracy`).
    constraint_max : ndarray, shape (9 + own constraints,)
        Largest value of each path constraint ``g <= 0`` (order :data:`ocp.CONSTRAINTS`) on the
        dense check made after every solve (:data:`DENSE_CHECK_POINTS` per interval): a positive
        entry above ``DENSE_TOLERANCE`` is a violation between the points where
        the NLP imposed the constraint, and makes ``success`` false.
        :func:`ocp.accuracy.constraint_violation` gives it per interval.
    integral_gap : ndarray, shape (2,), or None
        ``reported / integral − 1`` of :attr:`energy` and :attr:`torque_change` (the order of
        :data:`ocp.integrals.GAP_NAMES`) against the solved walk's own integrals
        (:func:`ocp.integrals.walk_integrals`: 64 Gauss points on each mesh interval), filled in
        with the dense check; ``None`` before it (and in files written before it).
    start : str
        Where the last NLP started: :data:`START_DEFAULT`, :data:`START_OWN` (the initial
        guess's own NLP, mesh and phases, with its multipliers: the fast warm start),
        :data:`START_OWN_PRIMAL` or :data:`START_READ` (the guess evaluated at this NLP's
        points). With :attr:`stages` (the solver and iterations of each), the path a solve took.
    """

    success: bool
    status: str
    converged: bool
    energy: float
    torque_change: float
    problem: Problem
    iterations: int
    solve_time: float
    build_time: float
    stages: tuple[Stage, ...]
    transcription: "Transcription" = field(repr=False)
    w: np.ndarray = field(repr=False)
    lam_w: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    interval_error: np.ndarray | None = field(default=None, repr=False)
    constraint_max: np.ndarray | None = field(default=None, repr=False)
    direction_max: float | None = field(default=None, repr=False)
    local_optima: tuple["LocalOptimum", ...] = field(default=(), repr=False)
    custom_cost: float | None = None
    start: str = START_DEFAULT
    integral_gap: np.ndarray | None = field(default=None, repr=False)

    def __getstate__(self) -> dict:
        """Pickle by value: the NLP as the arguments that rebuild it (CasADi's symbols do not
        pickle), so that a solution can go to a worker process and back."""
        state = dict(self.__dict__)
        problem = state.pop("transcription", None)
        if problem is not None:
            state["transcription_shape"] = (
                tuple(problem.mesh), problem.collocation.scheme, problem.collocation.degree,
                problem.friction, problem.constraint_points, dict(problem.ipopt_options),
                problem.constraints, problem.phases, problem.terms)
        return state

    def __dask_tokenize__(self) -> tuple[str, str]:
        """A token for Dask's task keys: a digest of the solution's pickled state
        (:meth:`__getstate__`: the numbers and the NLP's shape), so equal tokens mean the same
        content (a copy read back from a pickle may get another). The NLP itself, its CasADi
        solver, is neither rebuilt nor pickled to tokenize a task that carries the solution (a
        gait library's neighbour)."""
        return ("ocp.Solution", hashlib.sha256(pickle.dumps(self.__getstate__())).hexdigest())

    def __setstate__(self, state: dict) -> None:
        """The inverse of :meth:`__getstate__`. The NLP is the cached one of that shape
        (:func:`ocp.collocation.transcription`), built on first use in this process: a process that only
        passes the solution on (a sweep's scheduler) never builds it."""
        self.__dict__.update(state)

    def __getattr__(self, name: str):
        shape = self.__dict__.get("transcription_shape") if name == "transcription" else None
        if shape is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        from .collocation import transcription   # the NLP stands above the solution

        mesh, scheme, degree, friction, points, options, constraints, phases, terms = shape
        problem = transcription(np.array(mesh), scheme, degree, friction, points, options,
                                constraints, phases, terms)
        self.__dict__["transcription"] = problem
        del self.__dict__["transcription_shape"]
        return problem

    @property
    def violations(self) -> dict[str, float]:
        """Path constraints whose dense-check maximum exceeds :func:`dense_tolerance`, by name.

        With exact friction also ``friction_direction``: the largest ``−σ_p v`` [m/s], the
        friction velocity against its phase's sign, and in a stick phase the largest ``|v|``."""
        if self.constraint_max is None:
            return {}
        tolerance = dense_tolerance()
        names = (CONSTRAINTS if len(self.constraint_max) == len(CONSTRAINTS)
                 else self.transcription.model.constraint_names)
        found = {name: float(value) for name, value in zip(names, self.constraint_max)
                 if not value <= tolerance}
        if self.direction_max is not None and not self.direction_max <= tolerance:
            found["friction_direction"] = float(self.direction_max)
        return found

    @property
    def objective(self) -> float:
        """``J`` of the minimized cost: :attr:`energy`, :attr:`torque_change`, their weighted
        sum (:func:`ocp.parameters.weighted_cost`) or :attr:`custom_cost`."""
        return objective_of(self.cost, self.energy, self.torque_change, self.custom_cost)

    @property
    def feasible(self) -> bool:
        """Ipopt converged and every path constraint holds on the dense check (no
        :attr:`violations`): a walk the robot can make, whether or not its J is its walk's
        integral (:attr:`success` also needs that)."""
        return bool(self.converged and not self.violations)

    @property
    def rank(self) -> tuple[int, float]:
        """How two ends of one problem compare, the lower the better: ``(0, J)`` feasible
        (converged, the dense check holds: a walk the robot can make, whether or not its J is
        its walk's integral, which :attr:`success` also says), ``(1, J)`` converged but failing
        the dense check, ``(2, J)`` not converged (``J`` :attr:`objective`, ``inf`` where it is
        not finite): of two walks the robot can make, the cheaper one, as the NLP prices it."""
        tier = 0 if self.feasible else 1 if self.converged else 2
        value = self.objective
        return tier, value if np.isfinite(value) else np.inf

    @property
    def friction_sign(self) -> str:
        """``"smooth"`` (``tanh(v / ε)``) or ``"exact"`` (phases of constant sign, docs/model.md §10)."""
        return "smooth" if self.transcription.phases is None else "exact"

    @property
    def phase_signs(self) -> tuple[int, ...]:
        """The friction sign of each phase (exact friction), first to last: ``±1`` sliding,
        ``0`` stuck (docs/model.md §10); empty when smooth."""
        phases = self.transcription.phases
        return () if phases is None else phases.signs

    @property
    def switch_times(self) -> np.ndarray:
        """Times [s] where one phase of exact friction ends and the next begins (a change of
        sign, or between sliding and sticking; the free phase ends)."""
        phases = self.transcription.phases
        if phases is None:
            return np.zeros(0)
        return self.mesh_times[list(phases.nodes[1:-1])]

    def friction_sign_at(self, t: np.ndarray) -> np.ndarray | None:
        """The friction at times ``t`` [s] as a fraction of ``F_c``: the phase's sign ``±1``
        while sliding, in a stick phase the solved friction of the interval, in ``[−1, 1]``
        (``None`` with a smooth sign: the model's own).

        At a switch time the later phase's.
        """
        signs = self.transcription.interval_signs(self.w)
        if signs is None:
            return None
        return signs[self._interval_of(np.atleast_1d(np.asarray(t, dtype=float)))]

    def _interval_of(self, t: np.ndarray) -> np.ndarray:
        mesh = self.mesh_times
        return np.clip(np.searchsorted(mesh, t, side="right") - 1, 0, self.intervals - 1)

    @property
    def loopholes(self) -> tuple[str, ...]:
        """The loopholes of the paper's problem this walk uses, in words: flight, an unpriced
        vertical-velocity jump at the step change (:func:`ocp.trajectory.loopholes`); empty for
        a walk the robot could make in these two respects."""
        return loopholes(self)

    @property
    def failure(self) -> str:
        """Why the solution is not a success, in words (empty for a success)."""
        if not self.converged:
            return f"Ipopt did not converge ({self.status})"
        if self.violations:
            worst = ", ".join(f"{name} g = {value:.3g}" for name, value in self.violations.items())
            return (f"Ipopt converged, but the dense check fails between the imposed points: "
                    f"{worst} > {dense_tolerance():g}")
        off = integral_failures(self.integral_gap)
        if off:
            words = ", ".join(f"{'J_CE' if name == 'energy' else 'J_TC'} by {100 * gap:+.3g} %"
                              for name, gap in off.items())
            return (f"Ipopt converged and the constraints hold, but the reported J is not the "
                    f"integral of the walk: {words} (the collocation's quadrature misses what "
                    f"changes fast inside an interval, such as a smoothed friction's switch: "
                    f"docs/model.md §5)")
        return ""

    @property
    def scheme(self) -> str:
        """Collocation family, ``"legendre"`` or ``"radau"``."""
        return self.transcription.collocation.scheme

    @property
    def degree(self) -> int:
        """Collocation points per interval."""
        return self.transcription.collocation.degree

    @property
    def intervals(self) -> int:
        """Number of mesh intervals (after any dense repair)."""
        return self.transcription.intervals

    @property
    def mesh_times(self) -> np.ndarray:
        """Mesh nodes [s], shape ``(N + 1,)`` (with exact friction, at the solved phase durations)."""
        problem = self.transcription
        return problem.mesh_times(self.step.duration, problem.layout.durations(self.w))

    def interval_times(self, points: int) -> np.ndarray:
        """``points`` equally spaced times [s] in each interval (ends included), shape (N, points)."""
        mesh = self.mesh_times
        fractions = np.linspace(0.0, 1.0, points)
        return mesh[:-1, None] + np.diff(mesh)[:, None] * fractions[None, :]

    def interval_constraints(self, points: int = DENSE_CHECK_POINTS) -> np.ndarray:
        """Largest value of each path constraint per mesh interval on ``points`` times,
        ``(9 + own constraints, N)``.

        Rows in the order of :data:`ocp.CONSTRAINTS`, each in its own unit (m²/s², m/s², m, and 1 for the torque limits).
        """
        return self._interval_check(points)[0]

    def _interval_check(self, points: int = DENSE_CHECK_POINTS) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`interval_constraints` and, per interval, the largest ``−σ v`` [m/s], ``|v|`` in
        a stick phase (zeros with a smooth sign). Each interval is evaluated with its own
        phase's friction, ends included. A phase of no positive duration (a failed solve can
        end there) fails every row of every interval (``inf``)."""
        if np.any(self.transcription.layout.durations(self.w) <= 0):
            rows = len(self.transcription.model.constraint_names)
            return np.full((rows, self.intervals), np.inf), np.full(self.intervals, np.inf)
        times = self.interval_times(points)
        state, jerk = self.states_at(times.ravel())
        frictions = self.transcription.interval_signs(self.w)
        point_frictions = None if frictions is None else np.repeat(frictions, points)
        values = self.transcription.model.evaluate(state, jerk, self.robot, point_frictions)
        rows = len(self.transcription.model.constraint_names)
        constraints = values["constraints"].reshape(rows, *times.shape).max(axis=2)
        if frictions is None or self.transcription.phases is None:    # a smooth sign
            return constraints, np.zeros(times.shape[0])
        velocity = values["friction_velocity"].reshape(times.shape)
        signs = self.transcription.phases.interval_signs()[:, None]
        against = np.where(signs == 0, np.abs(velocity), -velocity * signs).max(axis=1)
        return constraints, against

    def states_at(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """State and jerk at times ``t`` from the collocation polynomials.

        Parameters
        ----------
        t : array_like, shape (K,)
            Times in ``[0, T]`` [s].

        Returns
        -------
        state : ndarray, shape (6, K)
            ``x, y, xd, yd, xdd, ydd``.
        jerk : ndarray, shape (2, K)
            ``xddd, yddd``: the derivative of the acceleration polynomials (the interval's
            constant jerk for ``degree >= 3``).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        duration = self.step.duration
        if not np.all(np.isfinite(t)):
            raise ValueError(f"t = {t!r} is not allowed: times must be finite, in [0, "
                             f"{duration:g}] s")
        if np.any(t < -1e-12) or np.any(t > duration * (1 + 1e-12)):
            raise ValueError(f"t must lie in [0, {duration:g}] s: got [{t.min():g}, {t.max():g}]")
        mesh = self.mesh_times
        interval = self._interval_of(t)
        local = (t - mesh[interval]) / (mesh[interval + 1] - mesh[interval])
        local = np.clip(local, 0.0, 1.0)
        coefficients = self.transcription.collocation
        nodes, _, _ = self.transcription.layout.unpack(self.w)              # (6, N, d+1)
        state = np.einsum("skr,kr->sk", nodes[:, interval, :], coefficients.basis(local))
        steps = np.diff(mesh)[interval]
        slope = coefficients.basis_derivative(local) / steps[:, None]        # (K, d+1) [1/s]
        accelerations = nodes[[STATE.index("xdd"), STATE.index("ydd")]][:, interval, :]
        jerk = np.einsum("skr,kr->sk", accelerations, slope)
        return state, jerk

    def sample(self, n: int = 2001) -> dict[str, np.ndarray]:
        """Equally spaced samples over the step, from the collocation polynomials.

        Parameters
        ----------
        n : int
            Number of samples, from ``t = 0`` to ``t = T`` inclusive (at least 2).

        Returns
        -------
        dict of str to ndarray, each shape (n,)
            ``t`` [s], ``x, y`` [m], ``xd, yd`` [m/s], ``xdd, ydd`` [m/s²], ``ankle_torque``,
            ``prismatic_torque`` [N m], ``zmp`` [m] (see :data:`SAMPLE_FIELDS`).
        """
        t = np.linspace(0.0, self.step.duration, check_int("n", n, 2))
        return sample_trajectory(t, *self.states_at(t), self.robot, self.friction_sign_at(t))


@dataclass(frozen=True)
class LocalOptimum:
    """One start of a multi-start solve (:func:`ocp.solve` with ``starts``) and where it ended.

    Attributes
    ----------
    start : str
        Where the start came from (``"default"``, ``"guess"``, ``"height 0.150 m"``, ``"GA #2"``).
    objective : float
        The minimized cost at the end [N² m² s for energy, N² m²/s for torque change].
    energy, torque_change : float
        ``J_CE`` [N² m² s] and ``J_TC`` [N² m²/s].
    success : bool
        Converged and the dense check holds.
    status : str
        Ipopt's status, or the failure in words.
    """

    start: str
    objective: float
    energy: float
    torque_change: float
    success: bool
    status: str


def sample_trajectory(t: np.ndarray, state: np.ndarray, jerk: np.ndarray | None,
                      robot: Robot, friction_sign: np.ndarray | None = None
                      ) -> dict[str, np.ndarray]:
    """The :data:`SAMPLE_FIELDS` of a trajectory given as states at times ``t``.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Times [s].
    state : ndarray, shape (6, K)
        ``x, y, xd, yd, xdd, ydd``.
    jerk : ndarray, shape (2, K), or None
        Jerks (not needed for the sampled fields).
    robot : Robot
        Parameters and friction argument (smooth sign).
    friction_sign : ndarray, shape (K,), optional
        The friction sign per time (exact friction); default the model's smooth sign.
    """
    values = for_robot(robot).evaluate(state, jerk, robot, friction_sign)
    samples = {"t": np.asarray(t, dtype=float)}
    samples.update({name: state[i].copy() for i, name in enumerate(STATE)})
    samples.update({name: values[name] for name in ("ankle_torque", "prismatic_torque", "zmp")})
    return samples
