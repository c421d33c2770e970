"""Orthogonal collocation coefficients and the direct-collocation NLP of one step.

Transcription (Biegler, *Nonlinear Programming*, SIAM 2010, ch. 10): on each mesh interval
``[t_k, t_k + h_k]`` the state is the Lagrange polynomial through the interval start ``τ_0 = 0``
and the ``d`` collocation points ``τ_1..τ_d`` (Gauss-Legendre or Gauss-Radau roots); the control
(the jerk) is constant per interval, so that for ``d >= 3`` the polynomials are the exact
solution of the chain of integrators. Integrals use the collocation quadrature.

The symbolic NLP is built once per *structure* (:class:`CollocationGraph`: interval count,
scheme, degree, friction argument, constraint points, phase signs and nodes) and cached, its
Ipopt solvers once per option set; the mesh itself (each interval's share of the step, or of its
phase), robot, step, height and cost are inputs of the built NLP (parameters and bounds), so a
new mesh of as many intervals, or a new value, re-solves it without rebuilding. A
:class:`Transcription` is that NLP on one mesh.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from . import ipopt
from .checks import check_int
from .model import CONSTRAINTS, JERK, STATE, model
from .terms import NO_TERMS, Terms
from .coefficients import SCHEMES, Collocation, collocation_coefficients
from .phases import (STICK, Layout, Phases, direction_conditions, friction_acceleration,
                     interval_friction)
from .parameters import ROBOT_PARAMETERS, Robot
from .stagewise import FatropSolver, StagewiseNLP
from .mesh import MAX_INTERVALS, check_mesh, split_intervals


PARAMETERS = ROBOT_PARAMETERS + ("step_length", "step_duration", "energy_weight",
                                 "torque_change_weight", "custom_weight")
"""Order of the NLP parameter vector ``p``."""

DEFAULT_IPOPT = {"print_level": 0, "sb": "yes", "mu_strategy": "adaptive",
                 "mumps_permuting_scaling": 0}
"""Ipopt options used unless the caller overrides them. MUMPS's permuting scaling (its default)
is off: it makes each factorization of these KKT systems several times slower on fine meshes
(benchmarks/solve.py)."""

FATROP_OPTIONS = {"tol": 1e-8, "max_iter": 100}
"""fatrop's options: Ipopt's default tolerance, so both solvers stop at the same accuracy, and
100 iterations at most (where it converges it takes 7 to 23 on the paper's constant heights; a
stage that does not converge is solved again by Ipopt from the same start, which its 1000
default iterations delayed by 8 to 24 s: benchmarks/RESULTS.md, "fatrop on finer meshes")."""

WARM_START_IPOPT = {"warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-9,
                    "warm_start_mult_bound_push": 1e-9}
"""Ipopt options of a solve started from a converged solution of the same NLP shape."""

BOUNDARY = ("x_start", "x_end", "xd_periodic", "y_periodic", "yd_periodic")
"""Boundary equations of one step (docs/model.md §3), in order; ``yd_periodic`` is optional."""


PHASE_MIN_FRACTION = 1e-3
"""Shortest phase of exact friction, as a fraction of the step time."""

MAX_CONSTRAINT_POINTS = 50
"""Most extra constraint points per interval."""


class Transcription:
    """The direct-collocation NLP of one step for one problem shape.

    Build with :func:`transcription` (cached). The NLP *has* an Ipopt solver, its cost function and
    its layout, those of its structure's :class:`CollocationGraph` (shared by every mesh of as
    many intervals and the same phase nodes); parameters (:meth:`parameters`: the
    :data:`PARAMETERS`, then the mesh's) and bounds are given per solve.

    Parameters
    ----------
    mesh : ndarray, shape (N + 1,)
        Normalized nodes in [0, 1]; interval ``k`` lasts ``T (mesh[k+1] − mesh[k])``.
    scheme, degree : str, int
        Collocation family and number of points per interval.
    friction : str
        Friction argument of the model.
    constraint_points : int
        Equally spaced interior points per interval where the path constraints are imposed too,
        besides the collocation points and the mesh nodes.
    ipopt_options : tuple of (str, value)
        Ipopt options (``"print_level"`` etc.), sorted.
    constraints : tuple of str
        The imposed rows of :data:`CONSTRAINTS`.
    terms : Terms
        The problem's own cost rate and path constraints (:mod:`ocp.terms`): the cost's
        integral is ``custom`` of :meth:`costs`, weighted by the parameter ``custom_weight``; its
        constraints are imposed after the model's.
    phases : Phases or None
        ``None``: the smooth friction sign ``tanh(v / ε)``. Otherwise exact Coulomb friction
        (docs/model.md §10): in a sliding phase ``p`` the friction is ``σ_p F_c`` and
        ``σ_p v ≥ 0`` is imposed; in a stick phase (``σ_p = 0``) ``v = 0`` at its mesh nodes
        (:func:`ocp.phases.direction_conditions`), and the friction is a variable per
        interval within ``±F_c``; the phase durations ``D_p`` are variables (``Σ D_p = T``,
        each at least :data:`PHASE_MIN_FRACTION` ``T``), and interval ``k`` of phase ``p`` lasts
        ``D_p (s_{k+1} − s_k) / (s_b − s_a)``, ``[s_a, s_b]`` the phase on the mesh.
    """

    def __init__(self, mesh: np.ndarray, scheme: str, degree: int, friction: str,
                 constraint_points: int, ipopt_options: tuple[tuple[str, Any], ...],
                 constraints: tuple[str, ...] = CONSTRAINTS, phases: Phases | None = None,
                 terms: Terms = NO_TERMS) -> None:
        self.mesh = np.asarray(mesh, dtype=float)
        self.terms = terms
        self.phases = phases
        self.constraints = tuple(constraints)
        self.collocation = collocation_coefficients(scheme, degree)
        self.friction = friction
        self.constraint_points = int(constraint_points)
        self.ipopt_options = dict(ipopt_options)
        self.model = model(friction, exact_sign=False, terms=terms)
        n = self.mesh.size - 1
        if phases is not None and phases.nodes[-1] != n:
            raise ValueError(f"phases.nodes = {phases.nodes!r} must end at the mesh's last node {n}")
        self._graph = collocation_graph(n, scheme, int(degree), friction, self.constraint_points,
                                        self.constraints, phases, terms)
        self.layout = self._graph.layout
        self.path_points = self._graph.path_points
        self.n_boundary = self._graph.n_boundary
        self.n_equalities = self._graph.n_equalities
        self.n_constraints = self._graph.n_constraints
        steps = np.diff(self.mesh)
        if phases is not None:     # an interval's share of its phase
            steps = steps / np.diff(self.mesh[list(phases.nodes)])[phases.of_interval()]
        self.mesh_parameters = steps
        """The NLP's mesh parameters, shape ``(N,)``: each interval's fraction of the step
        (smooth sign) or of its phase (exact friction); appended to :data:`PARAMETERS` in
        :meth:`parameters`."""

    def parameters(self, values: np.ndarray) -> np.ndarray:
        """The NLP's parameter vector: ``values`` (:data:`PARAMETERS`, in order), then this
        mesh's :attr:`mesh_parameters`. Every mesh of the same structure (interval count,
        collocation, constraint points, phase signs and nodes, terms) solves one built NLP."""
        return np.concatenate([np.asarray(values, dtype=float).ravel(), self.mesh_parameters])

    def costs(self, w: Any, values: np.ndarray) -> tuple[Any, Any, Any]:
        """``J_CE`` [N² m² s], ``J_TC`` [N² m²/s] and the custom cost of the decision vector
        ``w`` on this mesh, ``values`` the :data:`PARAMETERS`."""
        return self._graph.costs(w, self.parameters(values))

    def solver(self, warm: bool = False) -> ca.Function:
        """The Ipopt solver of this NLP (built on first use, then reused).

        Parameters
        ----------
        warm : bool
            The variant for a start from a converged neighbour: Ipopt's warm-start options
            (``warm_start_init_point``, small ``mu_init`` and bound pushes) on top of the rest.
            The two variants share their derivative functions (:class:`ocp.ipopt.SharedNLP`).
        """
        options = dict(DEFAULT_IPOPT)
        if warm:
            options.update(WARM_START_IPOPT)
        options.update(self.ipopt_options)
        return self._graph.nlp.solver(
            {"print_time": False, **{"ipopt." + k: v for k, v in options.items()}},
            shown=self.ipopt_options, name="biped_collocation_warm" if warm else None)

    def fatrop_solver(self, dropped: tuple[str, ...] = ()) -> FatropSolver:
        """The fatrop solver of this NLP rewritten stage by stage (:mod:`ocp.stagewise`), built
        on first use, then reused; called with the arguments of :meth:`solver`'s.

        Parameters
        ----------
        dropped : tuple of str
            Rows of :data:`BOUNDARY` left out: ``("y_periodic", "yd_periodic")`` at a constant
            height, where ``y ≡ h`` and ``ẏ ≡ 0`` already hold them (fatrop's Riccati recursion
            needs rows of full rank; Ipopt regularizes a redundant one).
        """
        unknown = [name for name in dropped if name not in BOUNDARY]
        if unknown:
            raise ValueError(f"dropped = {dropped!r} is not allowed: name rows of {BOUNDARY}")
        rows = tuple(self.n_equalities + BOUNDARY.index(name) for name in sorted(dropped))
        return self._graph.stagewise(rows).solver(FATROP_OPTIONS)

    @property
    def intervals(self) -> int:
        """Number of mesh intervals ``N``."""
        return self.layout.intervals

    def mesh_times(self, duration: float, durations: np.ndarray | None = None) -> np.ndarray:
        """Mesh nodes [s], shape ``(N + 1,)``, of a step of ``duration`` [s].

        With phases, the nodes of phase ``p`` are spread over its duration ``durations[p]`` [s]
        as the mesh spreads them over the phase; ``None``: the mesh itself times ``duration``.
        """
        if self.phases is None or durations is None:
            return self.mesh * duration
        durations = np.asarray(durations, dtype=float).ravel()
        phase = self.phases.of_interval()
        spans = np.diff(self.mesh[list(self.phases.nodes)])[phase]
        steps = durations[phase] * np.diff(self.mesh) / spans
        times = np.concatenate([[0.0], np.cumsum(steps)])
        return times * (duration / times[-1])   # Σ D = T to round-off: end exactly at T

    def initial_durations(self, duration: float) -> np.ndarray:
        """The phase durations [s] of the mesh itself (``mesh × duration``); empty without phases."""
        if self.phases is None:
            return np.zeros(0)
        return np.diff(self.mesh[list(self.phases.nodes)]) * duration

    def interval_signs(self, w: np.ndarray | None = None) -> np.ndarray | None:
        """The friction of each interval as a fraction of ``F_c``, shape ``(N,)``: the phase's
        sign, and in a stick phase the interval's friction in ``w`` (a decision vector; 0
        without one); ``None`` with a smooth sign."""
        if self.phases is None:
            return None
        frictions = (np.zeros(self.layout.stuck) if w is None else self.layout.frictions(w))
        return interval_friction(self.phases, frictions).ravel()

    def node_times(self, duration: float, durations: np.ndarray | None = None) -> np.ndarray:
        """Times of every column of ``S``, shape ``(N, d + 1)`` [s], for a step of ``duration`` [s]
        (and, with phases, phase ``durations`` [s]; default :meth:`initial_durations`)."""
        mesh = self.mesh_times(duration, durations)
        return mesh[:-1, None] + np.diff(mesh)[:, None] * self.collocation.tau[None, :]

    def quadrature(self, states_at: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                   robot: Robot, duration: float, durations: np.ndarray | None = None,
                   own_sign: bool = False, w: np.ndarray | None = None) -> tuple[float, float]:
        """``J_CE`` and ``J_TC`` of any trajectory by this NLP's collocation quadrature.

        Parameters
        ----------
        states_at : callable
            ``t (K,) -> (state (6, K), jerk (2, K))`` of the trajectory.
        robot : Robot
            Parameters (the smooth friction sign with ``robot.friction_smoothing``).
        duration : float
            Step time ``T`` [s].
        durations : ndarray, optional
            With phases (exact friction): the phase durations [s] to use, e.g. a solution's
            (``layout.durations(sol.w)``), and each phase's friction sign; default the mesh's.
        own_sign : bool
            With phases: the friction takes the trajectory's own ``sgn(v)`` at every node,
            not the phase's sign (for a trajectory other than this NLP's solution, e.g. a GA
            polynomial, whose switches are elsewhere).
        w : ndarray, optional
            With stick phases and not ``own_sign``: the decision vector whose stick frictions
            to use (a solution's ``w``); default 0.

        Returns
        -------
        energy, torque_change : float
            The sums the NLP's objective uses, ``Σ_k h_k Σ_j B_j L(t_kj)``: ``J_CE``
            [N² m² s] and ``J_TC`` [N² m² / s].
        """
        times = self.node_times(duration, durations)[:, 1:]                  # (N, d)
        state, jerk = states_at(times.ravel())
        signs = self.interval_signs(w)
        if signs is not None and own_sign:
            rates = model(self.model.friction, exact_sign=True).evaluate(state, jerk, robot)
        else:
            rates = self.model.evaluate(state, jerk, robot, None if signs is None
                                        else np.repeat(signs, self.collocation.degree))
        mesh = self.mesh_times(duration, durations)
        weights = np.diff(mesh)[:, None] * self.collocation.weights[None, :]
        return (float(rates["energy_rate"] @ weights.ravel()),
                float(rates["torque_change_rate"] @ weights.ravel()))

    def constraint_bounds(self, periodic_vertical_velocity: bool, height_holds: bool = False,
                          ) -> tuple[np.ndarray, np.ndarray]:
        """``lbg, ubg``: equalities, boundary conditions, then ``g <= 0`` path constraints.

        Parameters
        ----------
        periodic_vertical_velocity : bool
            Keep ``ẏ(0) = ẏ(T)`` as an equality (else it is free).
        height_holds : bool
            A constant height at or above ``y_min`` is asked (``y ≡ h`` by the bounds of
            :meth:`variable_bounds` and the collocation equations): the rows ``y_min − y <= 0``
            are left free. At ``h = y_min`` they would be active at every point with gradients
            that the equalities already span, a degenerate NLP on which Ipopt needs many
            iterations; the dense check still checks ``y >= y_min``.
        """
        lower = np.zeros(self.n_constraints)
        upper = np.zeros(self.n_constraints)
        periodic = self.n_equalities + BOUNDARY.index("yd_periodic")
        if not periodic_vertical_velocity:
            lower[periodic], upper[periodic] = -np.inf, np.inf
        first = self.n_equalities + self.n_boundary
        lower[first:] = -np.inf
        if height_holds and "height" in self.constraints:
            rows = len(self.constraints) + len(self.terms.constraints)   # vec of (rows, points)
            height = first + self.constraints.index("height") + rows * np.arange(self.path_points)
            upper[height] = np.inf
        return lower, upper

    def variable_bounds(self, height: float | None) -> tuple[np.ndarray, np.ndarray]:
        """``lbx, ubx``: free, or ``y ≡ height``; a stick interval's friction within ``±F_c``.

        Parameters
        ----------
        height : float or None
            The constant height [m], or ``None`` for a free height.
        """
        bounds = []
        for value in (-np.inf, np.inf):
            full = np.full(self.layout.size, value)
            states, end, jerks = self.layout.unpack(full)
            if height is not None:
                # y(0) = h, ẏ(0) = ÿ(0) = 0 and zero vertical jerk: the collocation equations then
                # give y ≡ h exactly, with few fixed variables.
                for name, fixed in (("y", height), ("yd", 0.0), ("ydd", 0.0)):
                    states[STATE.index(name), 0, 0] = fixed
                jerks[JERK.index("yddd")] = 0.0
            bounds.append(self.layout.pack(states, end, jerks, self.layout.durations(full),
                                           np.sign(value) * np.ones(self.layout.stuck)))
        lower, upper = bounds
        return lower, upper


class CollocationGraph:
    """The symbolic NLP of one structure: interval count, collocation, friction argument,
    constraint points, imposed rows, phase signs and nodes, terms (:func:`collocation_graph`).

    The mesh is a parameter (each interval's share of the step, or with phases of its phase,
    after :data:`PARAMETERS`), so every mesh of the structure re-solves one built NLP; the
    Ipopt options are its solvers' (:class:`ocp.ipopt.SharedNLP`, one per option set).
    """

    def __init__(self, intervals: int, scheme: str, degree: int, friction: str,
                 constraint_points: int, constraints: tuple[str, ...], phases: Phases | None,
                 terms: Terms) -> None:
        self.model = model(friction, exact_sign=False, terms=terms)
        self.collocation = collocation_coefficients(scheme, degree)
        self.constraints = tuple(constraints)
        n, d = intervals, degree
        stuck = 0 if phases is None else phases.stuck_intervals().size
        self.layout = Layout(n, d, 0 if phases is None else phases.count, stuck)
        nx, nu = len(STATE), len(JERK)

        states = ca.SX.sym("S", nx, n * (d + 1))
        end = ca.SX.sym("X_end", nx)
        jerks = ca.SX.sym("U", nu, n)
        params = ca.SX.sym("p", len(PARAMETERS))
        fractions = ca.SX.sym("mesh", n)     # each interval's share of the step or its phase
        robot = params[: len(ROBOT_PARAMETERS)]
        named = {name: params[i] for i, name in enumerate(PARAMETERS)}

        eye = ca.DM.eye(n)
        coll = self.collocation
        select = ca.DM(np.vstack([np.zeros((1, d)), np.eye(d)]))
        first = ca.DM(np.eye(d + 1)[:, [0]])
        colloc_states = ca.mtimes(states, ca.kron(eye, select))          # (6, N d)
        start_states = ca.mtimes(states, ca.kron(eye, first))            # (6, N)
        colloc_jerks = ca.mtimes(jerks, ca.kron(eye, ca.DM.ones(1, d)))  # (2, N d)
        durations = ca.SX.sym("D", self.layout.phases)
        frictions = ca.SX.sym("F", stuck)
        if phases is None:      # each interval's step time or phase duration, (1, N) [s]
            scales = named["step_duration"] * ca.DM.ones(1, n)
            signs = interval_frictions = None
        else:
            scales = ca.vec(durations[phases.of_interval()]).T
            signs = phases.interval_signs()                                  # (N,), 0: stick
            interval_frictions = interval_friction(phases, frictions)        # (1, N) of F_c
        steps = scales * fractions.T                                         # (1, N) [s]
        colloc_steps = ca.mtimes(steps, ca.kron(eye, ca.DM.ones(1, d)))  # (1, N d)

        def evaluate(state_columns: ca.SX, jerk_columns: Any, point_friction: Any
                     ) -> dict[str, ca.SX]:
            count = state_columns.shape[1]
            if point_friction is None:
                return self.model.mapped(count)(state=state_columns, jerk=jerk_columns,
                                                robot=robot)
            return self.model.signed_mapped(count)(
                state=state_columns, jerk=jerk_columns, robot=robot, friction_sign=point_friction)

        def per_point(row: Any, points: int) -> Any:   # (1, N) per interval -> (1, N points)
            return None if row is None else ca.mtimes(row, ca.kron(eye, ca.DM.ones(1, points)))

        rates = ca.vertcat(colloc_states[2:, :], colloc_jerks)
        collocation_eq = (ca.mtimes(states, ca.kron(eye, ca.DM(coll.derivative)))
                          - rates * ca.repmat(colloc_steps, nx, 1))
        interval_ends = ca.mtimes(states, ca.kron(eye, ca.DM(coll.end)))       # (6, N)
        continuity = interval_ends - ca.horzcat(start_states[:, 1:], end)

        at_colloc = evaluate(colloc_states, colloc_jerks, per_point(interval_frictions, d))
        # (share × weight) × scale: the association of a mesh given as constants, which CasADi
        # folds so, and so the same numbers whichever mesh this structure is solved on
        spread = ca.kron(eye, ca.DM.ones(1, d))
        quadrature = ca.mtimes(scales, spread) * (
            ca.mtimes(fractions.T, spread) * ca.repmat(ca.DM(coll.weights).T, 1, n))
        energy = ca.sum2(at_colloc["energy_rate"] * quadrature)
        torque_change = ca.sum2(at_colloc["torque_change_rate"] * quadrature)
        custom = ca.sum2(at_colloc["custom_rate"] * quadrature)

        # Path constraints at every collocation point and at the mesh nodes (Radau's last root
        # is the interval end already, so only the first node is added there).
        if scheme == "radau":
            node_states = start_states[:, 0]
            node_jerks = jerks[:, 0]
            node_signs = None if signs is None else signs[:1]
            node_friction = None if interval_frictions is None else interval_frictions[:, 0]
        else:
            node_states = ca.horzcat(start_states, end)
            node_jerks = ca.horzcat(jerks, jerks[:, -1])
            node_signs = None if signs is None else np.append(signs, signs[-1])
            node_friction = (None if interval_frictions is None
                             else ca.horzcat(interval_frictions, interval_frictions[:, -1]))
        if constraint_points:
            # Extra equally spaced interior points per interval, on the state polynomials.
            extra = np.arange(1, constraint_points + 1) / (constraint_points + 1)
            interpolate = ca.DM(coll.basis(extra).T)                        # (d + 1, m)
            node_states = ca.horzcat(node_states, ca.mtimes(states, ca.kron(eye, interpolate)))
            node_jerks = ca.horzcat(node_jerks, ca.mtimes(jerks, ca.kron(eye, ca.DM.ones(
                1, constraint_points))))
            if signs is not None:
                node_signs = np.concatenate([node_signs, np.repeat(signs, constraint_points)])
                node_friction = ca.horzcat(node_friction,
                                           per_point(interval_frictions, constraint_points))
        count = node_states.shape[1]
        # the model's rows need no jerk; the user's own may (x⃛, y⃛, the torque-change rate)
        at_nodes = evaluate(node_states, node_jerks if terms.constraints else ca.DM.zeros(nu, count),
                            node_friction)
        path = ca.horzcat(at_colloc["constraints"], at_nodes["constraints"])
        own = len(CONSTRAINTS) + np.arange(len(terms.constraints))       # the user's rows
        path = path[[CONSTRAINTS.index(name) for name in self.constraints] + own.tolist(), :]
        self.path_points = path.shape[1]
        extra_rows, rest_rows = [], ca.SX(0, 1)
        if phases is not None:
            # The friction velocity keeps the phase's sign at every point where g is imposed
            # (v = 0 at the mesh nodes of a stick phase), and each phase lasts at least
            # PHASE_MIN_FRACTION T.
            point_signs = np.concatenate([np.repeat(phases.interval_signs(), d), node_signs])
            at_node = np.zeros(point_signs.size, bool)
            if scheme == "radau":     # the first node, then each interval's last root
                at_node[[n * d] + list(np.arange(1, n + 1) * d - 1)] = True
            else:                     # the interval starts and the end
                at_node[n * d:n * d + n + 1] = True
            velocity = ca.horzcat(at_colloc["friction_velocity"], at_nodes["friction_velocity"])
            switches = np.array(phases.nodes[1:-1], dtype=int)
            own_rows = (switches * d - 1 if scheme == "radau" else n * d + switches)
            if switches.size:  # a switch node belongs to both phases: there v = 0
                # Legendre imposes the later phase's sign at the node (an interval start) and
                # Radau the earlier one's (its last root is the interval end): add the other
                other = np.array(phases.signs[1:] if scheme == "radau" else phases.signs[:-1],
                                 dtype=float)
                at_switches = evaluate(start_states[:, switches.tolist()],
                                       ca.DM.zeros(nu, switches.size),
                                       ca.DM.zeros(1, switches.size))
                velocity = ca.horzcat(velocity, at_switches["friction_velocity"])
                point_signs = np.concatenate([point_signs, other])
                at_node = np.append(at_node, np.ones(switches.size, bool))
            point_signs, kind = direction_conditions(
                point_signs, at_node, point_signs.size - switches.size + np.arange(switches.size),
                own_rows)
            sliding, resting = np.flatnonzero(kind == 1), np.flatnonzero(kind == 0)
            extra_rows = [ca.vec(-velocity[:, sliding.tolist()] * ca.DM(point_signs[sliding]).T),
                          PHASE_MIN_FRACTION * named["step_duration"] - durations]
            starts = [a for a, sign in zip(phases.nodes, phases.signs) if sign == STICK]
            rate = friction_acceleration(self.model.point, ca.horzcat(start_states, end)[
                :, [k + step for k in starts for step in (0, 1)]], robot)
            rest_rows = ca.vertcat(ca.vec(velocity[:, resting.tolist()]),
                                   ca.vec(rate[:, 0::2] - rate[:, 1::2]))

        x0, xT = start_states[:, 0], end
        half = named["step_length"] / 2
        boundary = ca.vertcat(x0[0] + half, xT[0] - half, x0[2] - xT[2], x0[1] - xT[1],
                              x0[3] - xT[3])
        if phases is not None:
            boundary = ca.vertcat(boundary, ca.sum1(durations) - named["step_duration"])
        self.n_boundary = boundary.numel()

        w = ca.vertcat(ca.vec(states), end, ca.vec(jerks), frictions, durations)
        g = ca.vertcat(ca.vec(collocation_eq), ca.vec(continuity), rest_rows, boundary,
                       ca.vec(path), *extra_rows)
        objective = (named["energy_weight"] * energy + named["torque_change_weight"] * torque_change
                     + named["custom_weight"] * custom)
        self.n_equalities = collocation_eq.numel() + continuity.numel() + rest_rows.numel()
        self.n_constraints = g.numel()
        everything = ca.vertcat(params, fractions)
        per_interval = [ca.sum1(ca.reshape(at_colloc[rate] * quadrature, d, n))
                        for rate in ("energy_rate", "torque_change_rate", "custom_rate")]
        stuck_of = {} if phases is None else {int(k): m for m, k in
                                               enumerate(phases.stuck_intervals())}
        self.stage_pieces = {
            "x": w, "p": everything, "g": g, "globals": durations,
            "node_states": ca.horzcat(states[:, ::d + 1], end),
            "interval_ends": interval_ends,
            "controls": [ca.vertcat(ca.vec(states[:, k * (d + 1) + 1:(k + 1) * (d + 1)]),
                                    jerks[:, k], frictions[[stuck_of[k]]] if k in stuck_of
                                    else ca.SX(0, 1)) for k in range(n)],
            "objective_pieces": (named["energy_weight"] * per_interval[0]
                                 + named["torque_change_weight"] * per_interval[1]
                                 + named["custom_weight"] * per_interval[2]),
            "continuity_rows": collocation_eq.numel() + np.arange(nx * n).reshape(n, nx).T,
        }
        """What :class:`ocp.stagewise.StagewiseNLP` rewrites stage by stage."""
        self.costs = ca.Function("costs", [w, everything], [energy, torque_change, custom],
                                 ["w", "p"], ["energy", "torque_change", "custom"])
        self.nlp = ipopt.SharedNLP("biped_collocation", {"x": w, "p": everything,
                                                         "f": objective, "g": g})
        self._stagewise: dict[tuple[int, ...], StagewiseNLP] = {}

    def stagewise(self, dropped: tuple[int, ...] = ()) -> StagewiseNLP:
        """This NLP stage by stage without the rows ``dropped`` (:class:`StagewiseNLP`), built
        once per set of dropped rows."""
        if dropped not in self._stagewise:
            self._stagewise[dropped] = StagewiseNLP(self.stage_pieces, dropped)
        return self._stagewise[dropped]


@lru_cache(maxsize=32)
def collocation_graph(intervals: int, scheme: str, degree: int, friction: str,
                      constraint_points: int, constraints: tuple[str, ...], phases: Phases | None,
                      terms: Terms) -> CollocationGraph:
    """The :class:`CollocationGraph` of a structure, built once per process."""
    return CollocationGraph(intervals, scheme, degree, friction, constraint_points, constraints,
                            phases, terms)


@lru_cache(maxsize=64)
def cached_transcription(mesh: tuple[float, ...], scheme: str, degree: int, friction: str,
            constraint_points: int, ipopt_options: tuple[tuple[str, Any], ...],
            constraints: tuple[str, ...], phases: Phases | None, terms: Terms = NO_TERMS
            ) -> Transcription:
    return Transcription(np.array(mesh), scheme, degree, friction, constraint_points,
                         ipopt_options, constraints, phases, terms)


def transcription(mesh: np.ndarray, scheme: str, degree: int, friction: str,
                  constraint_points: int = 0, ipopt_options: Mapping[str, Any] | None = None,
                  constraints: tuple[str, ...] = CONSTRAINTS, phases: Phases | None = None,
                  terms: Terms = NO_TERMS) -> Transcription:
    """The cached :class:`Transcription` of a problem shape (built on first use).

    Parameters
    ----------
    mesh : ndarray, shape (N + 1,)
        Normalized nodes from 0 to 1 (:func:`check_mesh`).
    scheme, degree : str, int
        Collocation family (:data:`SCHEMES`) and points per interval (1 to 9).
    friction : str
        Friction argument of the model.
    constraint_points : int
        Extra equally spaced interior points per interval for the path constraints (0 to
        :data:`MAX_CONSTRAINT_POINTS`).
    ipopt_options : mapping, optional
        Ipopt options of the built solver.
    constraints : tuple of str
        The path constraints of :data:`ocp.CONSTRAINTS` the NLP imposes
        (:func:`ocp.model.imposed_constraints` of the robot: a torque limit of ``inf`` adds no
        rows, so the paper's problem is the NLP it always was).
    phases : Phases, optional
        Exact Coulomb friction in phases of constant sign (:class:`Transcription`); ``None``:
        the smooth sign.
    terms : Terms
        The problem's own cost and path constraints (:mod:`ocp.terms`).

    Returns
    -------
    Transcription
    """
    collocation_coefficients(scheme, degree)  # validates
    unknown = [name for name in constraints if name not in CONSTRAINTS]
    if unknown or not constraints:
        raise ValueError(f"constraints = {constraints!r} is not allowed: name some of "
                         f"{CONSTRAINTS}")
    constraint_points = check_int("constraint_points", constraint_points, 0, MAX_CONSTRAINT_POINTS)
    options = tuple(sorted((ipopt_options or {}).items()))
    if phases is not None and friction == "none":
        raise ValueError("phases are not allowed with friction = 'none': there is no friction "
                         "sign to fix")
    return cached_transcription(tuple(float(v) for v in mesh), scheme, int(degree), friction,
                   constraint_points, options, tuple(constraints), phases, terms)


__all__ = ["MAX_CONSTRAINT_POINTS", "MAX_INTERVALS", "PARAMETERS", "PHASE_MIN_FRACTION", "SCHEMES",
           "Collocation", "CollocationGraph", "Layout", "Phases", "Transcription",
           "collocation_graph", "cached_transcription", "check_mesh",
           "collocation_coefficients", "split_intervals", "transcription"]
