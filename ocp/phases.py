"""The decision vector's layout and the phases of exact Coulomb friction (docs/model.md §10).

A phase of exact friction has a sign: ``+1`` or ``−1`` while the joint slides that way (the
friction ``σ_p F_c``, with ``σ_p v ≥ 0``), or ``0`` while it sticks (``v = 0``, the friction a
decision variable within ``±F_c``, one per mesh interval).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

from .model import JERK, STATE

STICK = 0
"""The sign of a stick phase: the joint at rest, the friction anywhere within ``±F_c``."""

@dataclass(frozen=True)
class Layout:
    """Where each named block sits in the decision vector ``w = [vec(S), X_end, vec(U), F, D]``.

    ``S`` has shape ``(6, N (d + 1))``: per interval, the state at the interval start and at the
    ``d`` collocation points (column-major); ``X_end`` the final state; ``U`` the jerks, ``(2, N)``;
    with exact friction (docs/model.md §10) the friction ``F`` of each interval of a stick phase
    (a fraction of ``F_c`` in ``[−1, 1]``, ``stuck`` entries) and the ``P`` phase durations
    ``D`` [s] follow.
    """

    intervals: int
    degree: int
    phases: int = 0
    stuck: int = 0

    @property
    def points(self) -> int:
        """Columns of ``S``: ``N (d + 1)``."""
        return self.intervals * (self.degree + 1)

    @property
    def size(self) -> int:
        """Length of ``w``: ``6 (N (d + 1) + 1) + 2 N + stuck + P``."""
        return (len(STATE) * (self.points + 1) + len(JERK) * self.intervals + self.stuck
                + self.phases)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split ``w`` into ``S`` (6, N, d + 1), ``X_end`` (6,), ``U`` (2, N)."""
        w = np.asarray(w, dtype=float).ravel()
        n_state = len(STATE) * self.points
        states = w[:n_state].reshape((len(STATE), self.degree + 1, self.intervals),
                                     order="F").transpose(0, 2, 1)
        end = w[n_state:n_state + len(STATE)]
        jerks = w[n_state + len(STATE):self.size - self.phases - self.stuck].reshape(
            (len(JERK), self.intervals), order="F")
        return states, end, jerks

    def durations(self, w: np.ndarray) -> np.ndarray:
        """The phase durations ``D`` [s] in ``w``, shape ``(P,)`` (empty with a smooth sign)."""
        return np.asarray(w, dtype=float).ravel()[self.size - self.phases:]

    def frictions(self, w: np.ndarray) -> np.ndarray:
        """The friction ``F`` of each stick interval in ``w``, as a fraction of ``F_c`` (in
        ``[−1, 1]``), shape ``(stuck,)``."""
        return np.asarray(w, dtype=float).ravel()[self.size - self.phases - self.stuck:
                                                  self.size - self.phases]

    def pack(self, states: np.ndarray, end: np.ndarray, jerks: np.ndarray,
             durations: npt.ArrayLike = (), frictions: npt.ArrayLike | None = None
             ) -> np.ndarray:
        """Inverse of :meth:`unpack` (and :meth:`durations`, :meth:`frictions`; the stick
        frictions default to 0)."""
        by_column = np.asarray(states).transpose(0, 2, 1)             # (6, d + 1, N)
        durations = np.asarray(durations, dtype=float).ravel()
        if durations.size != self.phases:
            raise ValueError(f"durations has {durations.size} entries: expected {self.phases}")
        frictions = (np.zeros(self.stuck) if frictions is None
                     else np.asarray(frictions, dtype=float).ravel())
        if frictions.size != self.stuck:
            raise ValueError(f"frictions has {frictions.size} entries: expected {self.stuck}")
        return np.concatenate([by_column.reshape(-1, order="F"), np.ravel(end),
                               np.asarray(jerks).reshape(-1, order="F"), frictions, durations])


@dataclass(frozen=True)
class Phases:
    """Phases of exact Coulomb friction (docs/model.md §10).

    Attributes
    ----------
    signs : tuple of int
        Per phase, first to last: ``+1`` or ``−1``, the sign of the friction velocity while the
        joint slides (``σ_p v ≥ 0``, friction ``σ_p F_c``), or :data:`STICK` (``0``) while it
        sticks (``v = 0``, friction within ``±F_c``).
    nodes : tuple of int
        Mesh-node indices where the phases start and end, ``0 = nodes[0] < ... < nodes[P] = N``.
    """

    signs: tuple[int, ...]
    nodes: tuple[int, ...]

    def __post_init__(self) -> None:
        if not self.signs or any(sign not in (-1, STICK, 1) for sign in self.signs):
            raise ValueError(f"phase signs = {self.signs!r}: expected one or more of +1, -1 and "
                             f"0 (stick)")
        if (len(self.nodes) != len(self.signs) + 1 or self.nodes[0] != 0
                or any(b <= a for a, b in zip(self.nodes, self.nodes[1:]))):
            raise ValueError(f"phase nodes = {self.nodes!r}: expected {len(self.signs) + 1} "
                             f"rising node indices from 0")

    @property
    def count(self) -> int:
        """Number of phases ``P``."""
        return len(self.signs)

    def of_interval(self) -> np.ndarray:
        """The phase of each mesh interval, shape ``(N,)``."""
        return np.repeat(np.arange(self.count), np.diff(self.nodes))

    def interval_signs(self) -> np.ndarray:
        """The phase sign of each mesh interval (``0`` in a stick phase), shape ``(N,)``."""
        return np.array(self.signs, dtype=float)[self.of_interval()]

    def stuck_intervals(self) -> np.ndarray:
        """Indices of the mesh intervals in stick phases, rising."""
        return np.flatnonzero(self.interval_signs() == STICK)


def interval_friction(phases: Phases, frictions: ca.SX | np.ndarray) -> ca.SX | np.ndarray:
    """The friction of each mesh interval as a fraction of ``F_c``, row ``(1, N)``: the phase's
    sign, and in the stick intervals their ``frictions`` (CasADi symbols or numbers, shape
    ``(stuck,)``)."""
    signs = phases.interval_signs()
    stuck = phases.stuck_intervals()
    if isinstance(frictions, (ca.SX, ca.MX)):
        if not stuck.size:
            return ca.DM(signs).T
        pick = np.zeros((stuck.size, signs.size))
        pick[np.arange(stuck.size), stuck] = 1.0
        return ca.DM(signs).T + ca.mtimes(ca.vec(frictions).T, ca.DM(pick))
    values = signs.copy()
    values[stuck] = np.asarray(frictions, dtype=float).ravel()
    return values[None, :]


def friction_acceleration(point: ca.Function, state: ca.SX, robot: ca.SX) -> ca.SX:
    """``v̇``, the rate of the friction velocity, at the columns of ``state`` (6, K): by the chain
    rule on the model's ``point`` function (``v`` depends on the positions and velocities only,
    so the accelerations in ``state`` suffice). Row ``(1, K)``.

    A stick phase imposes the same ``v̇`` at its first two mesh nodes
    (:func:`direction_conditions`)."""
    if not state.shape[1]:
        return ca.SX(1, 0)
    column = ca.SX.sym("state", len(STATE))
    parameters = ca.SX.sym("robot", robot.numel())
    velocity = point(column, ca.DM.zeros(len(JERK)), parameters)[
        list(point.name_out()).index("friction_velocity")]
    rate = ca.jtimes(velocity, column, ca.vertcat(column[2:], ca.DM.zeros(len(JERK))))
    function = ca.Function("friction_acceleration", [column, parameters], [rate])
    return function.map(state.shape[1])(state, robot)


def direction_conditions(point_signs: np.ndarray, at_node: np.ndarray, switch_rows: np.ndarray,
                         own_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which friction-velocity rows of the NLP are inequalities ``σ v ≥ 0`` (sliding) and which
    equalities ``v = 0`` (stick), over the points where the path constraints are imposed plus
    one row per switch node.

    A stick phase imposes ``v = 0`` at its mesh nodes only, its ends included: one condition
    per interval, on the interval's two jerks (the other moves the mass along the circle
    ``l = const``); at more points per interval the ``C²`` piecewise cubics could not follow
    the circle at all. Then ``v̇`` at the nodes can alternate in sign from node to node (the
    condition carries ``v̇_{k+1} ≈ −v̇_k``), and ``|v|`` between them with it; the same ``v̇``
    at the phase's first two nodes (:func:`friction_acceleration`) starts that mode at zero.
    Conditions at the interval midpoints, or on ``l`` or ``v̇`` at the nodes, let the mode grow
    from interval to interval instead. ``|v|`` between the nodes is left to the dense check.

    Parameters
    ----------
    point_signs : ndarray, shape (K,)
        The phase sign at each row's point (the other phase's at the switch rows).
    at_node : ndarray of bool, shape (K,)
        Rows at mesh nodes.
    switch_rows, own_rows : ndarray of int, shape (S,)
        Per switch node, its row with the other phase's sign and its row with its own.

    Returns
    -------
    signs : ndarray, shape (K,)
        ``point_signs`` with a switch node next to a stick phase made ``0`` (``v = 0`` there).
    kind : ndarray of int, shape (K,)
        ``1``: inequality ``−σ v ≤ 0``; ``0``: equality ``v = 0``; ``−1``: no row.
    """
    signs = np.array(point_signs, dtype=float)
    keep = np.ones(signs.size, bool)
    for switch, own in zip(switch_rows, own_rows):
        if signs[switch] == STICK or signs[own] == STICK:   # one condition: v = 0 at the node
            signs[own] = STICK
            keep[switch] = False
    keep &= (signs != STICK) | np.asarray(at_node, bool)
    kind = np.where(~keep, -1, np.where(signs == STICK, 0, 1))
    return signs, kind

__all__ = ["STICK", "Layout", "Phases", "direction_conditions", "friction_acceleration",
           "interval_friction"]
