"""The reference a simulation tracks: the walk as one CasADi function of time (the collocation
polynomials of a Solution, a result's exact states, or samples interpolated)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from .collocation import collocation_coefficients
from .solution import Solution
from .trajectory import Trajectory, duration_of, has_states, states_of

REFERENCE_FIELDS = ("x", "y", "xd", "yd", "xdd", "ydd")
"""Entries of the reference, in order: position [m], velocity [m/s], acceleration [m/s²]."""


@dataclass(frozen=True, eq=False)
class Reference:
    """A trajectory as the simulator reads it.

    ``kind`` selects the cached integrator: ``("collocation", N, scheme, degree)`` builds the
    solution's polynomials into the ODE (``data`` is their mesh [s] and node values), ``("call",)``
    calls ``point(t)`` from the ODE through a ``casadi.Callback``. ``values(t)`` gives the
    reference ``(6, K)`` at the output times: the same polynomials (:meth:`Solution.states_at`),
    or the same function.
    """

    start: float
    end: float
    kind: tuple[Any, ...]
    data: np.ndarray
    values: Callable[[np.ndarray], np.ndarray]
    point: Callable[[float], np.ndarray] | None = None


@lru_cache(maxsize=32)
def collocation_polynomials(intervals: int, scheme: str, degree: int) -> ca.Function:
    """``(t, mesh[N + 1], nodes[6 (d + 1), N]) -> reference[6]``: collocation polynomials, exactly.

    The interval is picked by ``casadi.pw_const`` (its index, a sum of unit steps, is exact) and
    a one-hot product that copies its mesh nodes and node values unchanged; the state is then
    ``Σ_r X_r ℓ_r(s)`` with the basis of :meth:`Collocation.lagrange`, the arithmetic of
    :meth:`Solution.states_at`. Outside ``[0, T]`` the end intervals' polynomials continue.
    """
    coefficients = collocation_coefficients(scheme, degree)
    t = ca.SX.sym("t")
    mesh = ca.SX.sym("mesh", intervals + 1)
    nodes = ca.SX.sym("nodes", len(REFERENCE_FIELDS) * (degree + 1), intervals)
    index = ca.pw_const(t, mesh[1:-1], ca.DM(np.arange(intervals, dtype=float)))
    one_hot = ca.vertcat(*(index == k for k in range(intervals)))
    start, stop = ca.dot(mesh[:-1], one_hot), ca.dot(mesh[1:], one_hot)
    basis = ca.vertcat(*coefficients.lagrange((t - start) / (stop - start)))
    values = ca.reshape(ca.mtimes(nodes, one_hot), len(REFERENCE_FIELDS), degree + 1)
    return ca.Function("collocation_reference", [t, mesh, nodes], [ca.mtimes(values, basis)],
                       ["t", "mesh", "nodes"], ["reference"])


def solution_reference(solution: Solution) -> Reference:
    problem = solution.transcription
    nodes, _, _ = problem.layout.unpack(solution.w)                         # (6, N, d + 1)
    table = nodes.transpose(0, 2, 1).reshape(-1, problem.intervals, order="F")
    mesh = solution.mesh_times
    return Reference(0.0, float(mesh[-1]),
                      ("collocation", problem.intervals, solution.scheme, solution.degree),
                      np.concatenate([mesh, table.ravel(order="F")]),
                      lambda t: solution.states_at(t)[0])


def states_at_reference(source: Trajectory) -> Reference:
    """Any object with ``states_at(t)`` and ``.step``: called exactly where the ODE asks."""
    duration = duration_of(source, "trajectory")

    def values(t: np.ndarray) -> np.ndarray:
        return states_of(source, t, "trajectory")

    values(np.array([0.0, duration]))   # a malformed trajectory fails before the integrator
    return Reference(0.0, duration, ("call",), np.zeros(0), values,
                      lambda t: values(np.array([t]))[:, 0])


def sampled_reference(trajectory: Any, count: int) -> Reference:
    """A trajectory with ``sample(n)`` only: a cubic B-spline through ``count`` samples.

    The one reference that is not exact; it serves objects that predate ``states_at``.
    """
    samples = trajectory.sample(count)
    missing = [name for name in ("t",) + REFERENCE_FIELDS if name not in samples]
    if missing:
        raise ValueError(f"trajectory.sample(n) is missing {missing}: it must return t and "
                         f"{', '.join(REFERENCE_FIELDS)}")
    arrays = {name: np.asarray(samples[name], dtype=float).ravel()
              for name in ("t",) + REFERENCE_FIELDS}
    sizes = {array.size for array in arrays.values()}
    grid = arrays["t"]
    if len(sizes) != 1 or grid.size < 4:
        raise ValueError(f"trajectory.sample(n) returned arrays of sizes {sorted(sizes)}: "
                         f"expected one common size of at least 4")
    if not all(np.all(np.isfinite(array)) for array in arrays.values()):
        raise ValueError("trajectory.sample(n) returned non-finite values")
    if np.any(np.diff(grid) <= 0):
        raise ValueError("trajectory.sample(n) returned times t that are not strictly increasing")
    table = np.stack([arrays[name] for name in REFERENCE_FIELDS])
    spline = ca.interpolant("reference", "bspline", [grid], table.ravel(order="F"))

    def values(t: np.ndarray) -> np.ndarray:
        return np.asarray(spline.map(t.size)(t[None, :]))

    return Reference(float(grid[0]), float(grid[-1]), ("call",), np.zeros(0), values,
                      lambda t: np.asarray(spline(t)).ravel())


def reference_of(trajectory: Any, count: int) -> Reference:
    if isinstance(trajectory, Solution):
        return solution_reference(trajectory)
    if has_states(trajectory):
        return states_at_reference(trajectory)
    if callable(getattr(trajectory, "sample", None)):
        return sampled_reference(trajectory, count)
    raise ValueError(f"trajectory = {type(trajectory).__name__}: pass an ocp.Solution or an object "
                     f"with states_at(t) and .step (or sample(n) returning t, "
                     f"{', '.join(REFERENCE_FIELDS)})")


__all__ = ["REFERENCE_FIELDS", "Reference", "collocation_polynomials", "reference_of",
           "sampled_reference", "solution_reference", "states_at_reference"]
