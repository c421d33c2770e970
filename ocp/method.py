"""``ocp.DirectCollocation``: how :func:`ocp.solve` transcribes and solves a :class:`ocp.Problem`.

The mesh, the collocation family, the extra constraint points, the friction-smoothing
continuation, Ipopt's options, the dense repair and the starts: settings of the method, not of
the problem. Validated on construction; the defaults are the method's own (a preset file holds
the problem: robot, step, GA, comparison).

>>> import ocp
>>> fine = ocp.DirectCollocation(intervals=80, constraint_points=8)
>>> ocp.solve(ocp.Problem.paper(), fine)                        # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import ipopt
from .checks import check_choice, check_flag, check_int, check_real
from .collocation import MAX_CONSTRAINT_POINTS, SCHEMES, check_mesh, collocation_coefficients

MAX_DENSE_REPAIRS = 10
"""Most bisections of the intervals that fail the dense check (``dense_repair``)."""

MAX_STARTS = 50
"""Most starts of one multi-start solve."""

SOLVERS = ("auto", "ipopt", "fatrop")
"""NLP solvers of :class:`DirectCollocation`: Ipopt (MUMPS), fatrop (the NLP stage by stage,
:mod:`ocp.stagewise`), or ``"auto"``: per NLP the one measured faster to the same optimum
(:func:`ocp.one_mesh.pick_solver`)."""



@dataclass(frozen=True)
class DirectCollocation:
    """Settings of the direct-collocation method (docs/model.md §5).

    Parameters
    ----------
    intervals : int
        Number of equal mesh intervals (ignored when ``mesh`` is given).
    mesh : sequence of float, optional
        Normalized mesh nodes ``0 = s_0 < ... < s_N = 1``.
    degree : int
        Collocation points per interval (1 to 9).
    scheme : {"legendre", "radau"}
        Collocation points.
    constraint_points : int
        Equally spaced interior points per interval where the path constraints are imposed as
        well (0 to 50): the state is a polynomial, so the ZMP can leave the sole between
        collocation points unless it is checked there too.
    continuation : sequence of float, optional
        Friction smoothings ``ε`` [m/s] solved in turn, each warm-started from the last; the
        last must be the robot's ``friction_smoothing``. Default: geometric from
        ``continuation_start`` by ``continuation_factor`` down to the robot's ``ε``
        (:func:`ocp.solver.default_continuation`), or only the robot's ``ε`` from a warm start
        (:func:`ocp.solver.is_warm_start`).
    continuation_start : float
        First smoothing [m/s] of the default continuation (0.1 m/s: two decades above the
        paper preset's 1e-3 m/s).
    continuation_factor : float
        Ratio of consecutive default stages, > 1 (10).
    ipopt_options : mapping, optional
        Ipopt options passed through (``{"tol": 1e-10, "print_level": 5}``).
    dense_repair : int
        Rounds of bisecting the intervals that fail the dense check between the imposed points
        and solving again (0 to 10; 0 keeps the mesh as given).
    starts : int
        Solve from this many starts and return the best (1 to 50, :func:`ocp.solve`).
    coarse_phases : bool
        With exact friction, no initial guess and more than 40 equal intervals, one more start:
        the phases of a 40-interval solve carried to this mesh (:func:`ocp.solve`); the best
        end is returned and the other in ``Solution.local_optima``.
    solver : {"auto", "ipopt", "fatrop"}
        The NLP solver. ``"ipopt"``: Ipopt with MUMPS on the whole KKT system. ``"fatrop"``:
        fatrop on the NLP rewritten stage by stage (:mod:`ocp.stagewise`, a Riccati recursion
        over the mesh intervals), with Ipopt from the same start where it does not converge.
        ``"auto"`` (default): fatrop where it reaches Ipopt's optimum in less time (a
        smooth-sign NLP at a constant height on a mesh of at most
        :data:`ocp.one_mesh.FATROP_MAX_INTERVALS` intervals, with Ipopt's options left at their
        defaults), Ipopt elsewhere (finer meshes, the free height's continuation, whose adaptive
        barrier fatrop lacks, and exact friction's phase NLPs: benchmarks/solvers.py). Each stage records the solver it used
        (:attr:`ocp.solution.Stage.solver`).
    continuation_paths : sequence of sequences of float
        Further continuations on ``ε`` [m/s], each solved from the default walk, every end a
        start of the multi-start (its label ``"ε 0.01→0.001"``, in
        ``Solution.local_optima``); each must end at the robot's ``ε``. Default none: the
        paper's free problem ends at another local optimum from each path
        (benchmarks/free_optima.py).
    stick_phases : bool
        With exact friction, phases of sign 0 where the smooth solution rests and the friction
        can hold the leg's load (:func:`ocp.exact.detect_phases`): the joint stuck, its
        friction anywhere within ``±F_c`` (docs/model.md §10). ``False``: sliding phases only,
        whose friction stays at ``σ_p F_c`` at rest too.

    Raises
    ------
    ValueError
        On construction, naming the setting, its value and the allowed range.
    """

    intervals: int = 40
    mesh: tuple[float, ...] | None = None
    degree: int = 3
    scheme: str = "legendre"
    constraint_points: int = 2
    continuation: tuple[float, ...] | None = None
    continuation_start: float = 0.1
    continuation_factor: float = 10.0
    ipopt_options: Mapping[str, Any] = field(default_factory=dict)
    dense_repair: int = 2
    starts: int = 1
    coarse_phases: bool = True
    stick_phases: bool = True
    solver: str = "auto"
    continuation_paths: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.mesh is None:
            set_(self, "intervals", int(check_mesh(self.intervals, "intervals").size - 1))
        else:
            nodes = check_mesh(self.mesh, "mesh")
            set_(self, "mesh", tuple(float(v) for v in nodes))
            set_(self, "intervals", int(nodes.size - 1))
        check_choice("scheme", self.scheme, SCHEMES)
        set_(self, "degree", check_int("degree", self.degree, 1, 9))
        collocation_coefficients(self.scheme, self.degree)
        set_(self, "constraint_points", check_int("constraint_points", self.constraint_points,
                                                  0, MAX_CONSTRAINT_POINTS))
        set_(self, "continuation_start", check_real("continuation_start",
                                                    self.continuation_start, 0.0,
                                                    low_open=True, unit="m/s"))
        set_(self, "continuation_factor", check_real("continuation_factor",
                                                     self.continuation_factor, 1.0,
                                                     low_open=True))
        if self.continuation is not None:
            set_(self, "continuation", _smoothings(self.continuation))
        set_(self, "ipopt_options", ipopt.check_options(self.ipopt_options))
        set_(self, "dense_repair", check_int("dense_repair", self.dense_repair, 0,
                                             MAX_DENSE_REPAIRS))
        set_(self, "starts", check_int("starts", self.starts, 1, MAX_STARTS))
        set_(self, "coarse_phases", check_flag("coarse_phases", self.coarse_phases))
        set_(self, "stick_phases", check_flag("stick_phases", self.stick_phases))
        check_choice("solver", self.solver, SOLVERS)
        try:
            paths = tuple(self.continuation_paths)
        except TypeError:
            raise ValueError(f"continuation_paths = {self.continuation_paths!r}: expected a "
                             f"sequence of continuations") from None
        if len(paths) > MAX_STARTS:
            raise ValueError(f"continuation_paths has {len(paths)} paths: at most {MAX_STARTS}")
        checked = []
        for k, path in enumerate(paths):
            try:
                checked.append(_smoothings(path))
            except ValueError as error:
                raise ValueError(str(error).replace("continuation =",
                                                    f"continuation_paths[{k}] =", 1)) from None
        set_(self, "continuation_paths", tuple(checked))

    @property
    def nodes(self) -> np.ndarray:
        """The normalized mesh nodes, shape ``(N + 1,)``."""
        return check_mesh(self.intervals if self.mesh is None else np.array(self.mesh))

    def replace(self, **changes: Any) -> "DirectCollocation":
        """A copy with some settings changed (validated again). Setting ``intervals`` drops a
        given ``mesh``."""
        if "intervals" in changes and "mesh" not in changes:
            changes["mesh"] = None
        return dataclasses.replace(self, **changes)


def _smoothings(values: Any) -> tuple[float, ...]:
    """Positive finite smoothings [m/s] as a tuple; ``ValueError`` naming ``continuation``."""
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        array = np.array([np.nan])
    if array.ndim != 1 or array.size == 0 or not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise ValueError(f"continuation = {values!r}: expected positive friction smoothings "
                         f"[m/s]")
    return tuple(float(v) for v in array)


__all__ = ["MAX_DENSE_REPAIRS", "MAX_STARTS", "SOLVERS", "DirectCollocation"]
