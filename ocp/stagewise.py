"""The collocation NLP rewritten stage by stage, for a structure-exploiting solver (fatrop).

fatrop (Vanroye et al., IROS 2023; shipped in CasADi's wheel) solves an NLP whose variables come
stage by stage, ``x_0 u_0 x_1 u_1 … x_N``, whose rows are per stage the dynamics
``x_{k+1} − F_k(x_k, u_k) = 0`` then the stage's own constraints ``g_k(x_k, u_k)``, and whose
objective is a sum of stage terms: its Newton step is a Riccati recursion over the stages instead
of a sparse factorization of the whole KKT matrix.

:class:`StagewiseNLP` takes a :class:`ocp.collocation.CollocationGraph` (the one NLP of a
structure, the same rows and cost) and rewrites it so, without writing the model twice:

- stage ``k`` is mesh interval ``k``: its state ``x_k`` is the state at the interval start, its
  control ``u_k`` the states at the collocation points, the jerk and (in a stick interval) the
  friction; the dynamics rows are the continuity rows;
- the phase durations ``D_p`` (exact friction) and the start values that the periodic boundary
  rows compare with the end are *carried* states: ``D`` is a state of every stage
  (``D_{k+1} = D_k``), the start values from stage 1 on;
- a row that reads the next interval's start state (the path rows at the last node, a stick
  phase's friction-rate condition) reads it as the interval's end, ``F_k(x_k, u_k)``, which
  equals it on every feasible point.

The rewritten NLP has the same feasible set and objective (its variables are the old ones plus
copies), so its optimum is the same; :meth:`StagewiseNLP.solver` returns a callable with the
arguments and outputs of the original ``nlpsol`` (decision vector, bounds and multipliers in the
original order), so a solve with fatrop and one with Ipopt are interchangeable.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from .ipopt import SUCCESS

FATROP_STATUSES = {0: SUCCESS, 1: "Unknown_Error", 2: "Maximum_Iterations_Exceeded",
                   5: "Exception"}
"""fatrop's return flags and the status each is reported as."""


class StagewiseNLP:
    """A collocation graph's NLP, stage by stage (module docstring).

    Parameters
    ----------
    pieces : mapping
        What :class:`ocp.collocation.CollocationGraph` keeps of its symbols: ``x`` (the
        decision vector), ``p``, ``g``, ``node_states`` (6, N + 1) the interval starts and the
        end, ``interval_ends`` (6, N) each interval's end as a function of its own variables,
        ``controls`` (a list of N SX vectors, interval ``k``'s collocation states, jerk and
        friction), ``globals`` (the phase durations), ``objective_pieces`` (1, N) and
        ``continuity_rows`` (6, N) the row indices of the continuity equations in ``g``.

    Raises
    ------
    ValueError
        A row that no stage holds (it reads variables of two stages that are neither
        neighbours through the end state nor the start and the end).
    """

    def __init__(self, pieces: Mapping[str, Any], dropped: tuple[int, ...] = ()) -> None:
        x, g = pieces["x"], pieces["g"]
        nodes: ca.SX = pieces["node_states"]
        ends: ca.SX = pieces["interval_ends"]
        controls: list[ca.SX] = list(pieces["controls"])
        durations: ca.SX = pieces["globals"]
        continuity = np.asarray(pieces["continuity_rows"], dtype=int)        # (6, N)
        n = len(controls)
        nx_state = nodes.shape[0]
        size = x.numel()

        # which stage every old variable belongs to (-1: a global), and its role
        stage_of = np.full(size, -2)
        index = _indices(x)
        node_index = [[index[_key(nodes[i, k])] for i in range(nx_state)] for k in range(n + 1)]
        for k in range(n + 1):
            stage_of[node_index[k]] = k
        control_index = [[index[_key(v)] for v in _entries(controls[k])] for k in range(n)]
        for k in range(n):
            stage_of[control_index[k]] = k
        global_index = [index[_key(v)] for v in _entries(durations)]
        stage_of[global_index] = -1
        if np.any(stage_of == -2):
            raise ValueError("a decision variable belongs to no stage")
        is_node = np.zeros(size, bool)
        is_node[np.concatenate(node_index)] = True

        # every row but the continuity ones: the stage it belongs to
        sparsity = ca.jacobian_sparsity(g, x)
        rows_of, cols = sparsity.get_triplet()
        rows_of, cols = np.asarray(rows_of, dtype=int), np.asarray(cols, dtype=int)
        dynamic = np.zeros(g.numel(), bool)
        dynamic[continuity.ravel()] = True
        left_out = np.zeros(g.numel(), bool)
        left_out[list(dropped)] = True
        row_columns: list[list[int]] = [[] for _ in range(g.numel())]
        for row, col in zip(rows_of, cols):
            if stage_of[col] >= 0:
                row_columns[row].append(int(col))

        def only_nodes(row: int | np.integer, stage: int) -> bool:
            """Whether ``row`` reads only the node state among ``stage``'s variables."""
            return all(is_node[c] for c in row_columns[row] if stage_of[c] == stage)

        start_used: set[int] = set()       # entries of x_0 read by a row of the last stage
        placed: list[list[int]] = [[] for _ in range(n + 1)]
        ahead = np.zeros(g.numel(), bool)     # reads x_{k+1}: read as F_k
        across = np.zeros(g.numel(), bool)    # reads x_0 in the last stage: read as carried
        for row in np.flatnonzero(~dynamic & ~left_out):
            stages = sorted({int(stage_of[c]) for c in row_columns[row]})
            if not stages:
                placed[0].append(int(row))
            elif len(stages) == 1:
                placed[stages[0]].append(int(row))
            elif (len(stages) == 2 and stages[1] == stages[0] + 1
                  and only_nodes(row, stages[1])):
                placed[stages[0]].append(int(row))
                ahead[row] = True
            elif stages == [0, n] and only_nodes(row, 0):
                placed[n].append(int(row))
                across[row] = True
                start_used.update(c for c in row_columns[row] if stage_of[c] == 0)
            else:
                raise ValueError(f"row {row} of the NLP reads stages {stages}: no stage holds it")
        carried_old = np.array(sorted(start_used), dtype=int)          # old indices in x_0
        n_carried, n_global = carried_old.size, len(global_index)

        # the new variables: per stage [x_k, carried c_k (k >= 1), D_k], then u_k
        old = [x[i] for i in range(size)]
        carried = [ca.SX.sym(f"carried_{k}", n_carried) for k in range(n + 1)]
        copies = [ca.vertcat(*[old[i] for i in global_index])] + [
            ca.SX.sym(f"D_{k}", n_global) for k in range(1, n + 1)]
        blocks: list[ca.SX] = []
        source: list[int] = []                  # the old variable each new one copies
        nx: list[int] = []
        nu: list[int] = []
        for k in range(n + 1):
            state = [ca.vertcat(*[old[i] for i in node_index[k]])]
            src = list(node_index[k])
            if k >= 1 and n_carried:
                state.append(carried[k])
                src += carried_old.tolist()
            if n_global:
                state.append(copies[k])
                src += list(global_index)
            blocks += state
            nx.append(sum(s.numel() for s in state))
            if k < n:
                blocks.append(ca.vertcat(*[old[i] for i in control_index[k]]))
                src += control_index[k]
                nu.append(len(control_index[k]))
            else:
                nu.append(0)
            source += src
        self.source = np.array(source, dtype=int)
        """For every new variable, the old variable it is (or copies)."""
        self.first = np.full(size, -1)
        for position, old_index in enumerate(self.source):
            if self.first[old_index] < 0:
                self.first[old_index] = position
        new_x = ca.vertcat(*blocks)

        globals_old = ca.vertcat(*[old[i] for i in global_index])
        start_old = ca.vertcat(*[old[i] for i in carried_old])
        rows: list[ca.SX] = []
        origin: list[int] = []                  # the old row of each new row (-1: a copy row)
        sign: list[float] = []
        ng: list[int] = []
        for k in range(n + 1):
            if k < n:                            # dynamics: x_{k+1} − F_k, carried, D
                dyn = [nodes[:, k + 1] - ends[:, k]]
                origin += continuity[:, k].tolist()
                sign += [-1.0] * nx_state
                if n_carried:
                    previous = start_old if k == 0 else carried[k]
                    dyn.append(carried[k + 1] - previous)
                    origin += [-1] * n_carried
                    sign += [1.0] * n_carried
                if n_global:
                    dyn.append(copies[k + 1] - copies[k])
                    origin += [-1] * n_global
                    sign += [1.0] * n_global
                rows.append(ca.vertcat(*dyn))
            own = placed[k]
            if own:
                expression = g[own]
                targets, values = [globals_old], [copies[k]]
                if k < n and ahead[own].any():
                    targets.append(nodes[:, k + 1])
                    values.append(ends[:, k])
                if k == n and across[own].any():
                    targets.append(start_old)
                    values.append(carried[k])
                rows.append(ca.substitute(expression, ca.vertcat(*targets), ca.vertcat(*values)))
                origin += own
                sign += [1.0] * len(own)
            ng.append(len(own))
        self.origin = np.array(origin, dtype=int)
        """For every new row, the old row it is (``-1``: the copy of a carried state)."""
        self.sign = np.array(sign)
        """+1, or −1 where the new row is the old one negated (the dynamics)."""
        pieces_objective = pieces["objective_pieces"]
        objective = 0
        for k in range(n):
            objective += ca.substitute(pieces_objective[k], globals_old, copies[k])
        self.nlp = {"x": new_x, "p": pieces["p"], "f": objective, "g": ca.vertcat(*rows)}
        self.structure = {"N": n, "nx": nx, "nu": nu, "ng": ng}
        self.size = size
        self.n_rows = g.numel()
        self._solvers: dict[tuple[tuple[str, Any], ...], Any] = {}

    def solver(self, options: Mapping[str, Any], name: str = "biped_collocation_fatrop"
               ) -> "FatropSolver":
        """The fatrop solver of ``options`` (fatrop's own: ``tol``, ``mu_init`` …), built once."""
        key = tuple(sorted(options.items()))
        if key not in self._solvers:
            function = ca.nlpsol(name, "fatrop", self.nlp, {
                "structure_detection": "manual", **self.structure, "print_time": False,
                "fatrop": {"print_level": 0, **dict(options)}})
            self._solvers[key] = FatropSolver(self, function)
        return self._solvers[key]

    # the maps between the original order and this one
    def to_stagewise(self, values: np.ndarray) -> np.ndarray:
        """A vector over the original variables in this NLP's order (copies repeated)."""
        return np.asarray(values, dtype=float).ravel()[self.source]

    def from_stagewise(self, values: np.ndarray) -> np.ndarray:
        """This NLP's decision vector in the original order (the first of each copy)."""
        return np.asarray(values, dtype=float).ravel()[self.first]

    def variable_multipliers(self, values: np.ndarray) -> np.ndarray:
        """Bound multipliers in the original order: the copies' summed."""
        out = np.zeros(self.size)
        np.add.at(out, self.source, np.asarray(values, dtype=float).ravel())
        return out

    def row_bounds(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The original rows' bounds in this NLP's order (0 for the copy rows)."""
        lower, upper = np.asarray(lower, float).ravel(), np.asarray(upper, float).ravel()
        mapped = self.origin >= 0
        new_lower, new_upper = np.zeros(self.origin.size), np.zeros(self.origin.size)
        new_lower[mapped] = lower[self.origin[mapped]]
        new_upper[mapped] = upper[self.origin[mapped]]
        flip = self.sign < 0
        new_lower[flip], new_upper[flip] = -new_upper[flip], -new_lower[flip]
        return new_lower, new_upper

    def row_values(self, values: np.ndarray) -> np.ndarray:
        """Row values (or multipliers) of this NLP in the original order."""
        out = np.zeros(self.n_rows)
        mapped = self.origin >= 0
        out[self.origin[mapped]] = (self.sign * np.asarray(values, float).ravel())[mapped]
        return out

    def rows_to_stagewise(self, values: np.ndarray) -> np.ndarray:
        """Row multipliers of the original order in this NLP's (0 for the copy rows)."""
        out = np.zeros(self.origin.size)
        mapped = self.origin >= 0
        out[mapped] = self.sign[mapped] * np.asarray(values, float).ravel()[self.origin[mapped]]
        return out


class FatropSolver:
    """A fatrop ``nlpsol`` of a :class:`StagewiseNLP` called as the original NLP's solver:
    ``solver(x0=, p=, lbx=, ubx=, lbg=, ubg=, lam_x0=, lam_g0=)`` in the original order, the
    outputs ``x``, ``f``, ``g``, ``lam_x``, ``lam_g`` likewise; :meth:`stats` with
    ``return_status`` named as Ipopt names it."""

    def __init__(self, stagewise: StagewiseNLP, function: ca.Function) -> None:
        self.stagewise = stagewise
        self.function = function

    def name(self) -> str:
        return self.function.name()

    def __call__(self, **arguments: Any) -> dict[str, Any]:
        s = self.stagewise
        call: dict[str, Any] = {"p": arguments.get("p", 0)}
        size = s.size
        for key in ("x0", "lbx", "ubx", "lam_x0"):
            if key in arguments:
                call[key] = s.to_stagewise(np.broadcast_to(arguments[key], (size,)))
        lower = np.broadcast_to(arguments.get("lbg", -np.inf), (s.n_rows,))
        upper = np.broadcast_to(arguments.get("ubg", np.inf), (s.n_rows,))
        call["lbg"], call["ubg"] = s.row_bounds(lower, upper)
        if "lam_g0" in arguments:
            call["lam_g0"] = s.rows_to_stagewise(arguments["lam_g0"])
        result = self.function(**call)
        return {"x": s.from_stagewise(result["x"]), "f": result["f"],
                "g": s.row_values(result["g"]),
                "lam_x": s.variable_multipliers(result["lam_x"]),
                "lam_g": s.row_values(result["lam_g"])}

    def stats(self) -> dict[str, Any]:
        stats = dict(self.function.stats())
        flag = int(stats.get("fatrop", {}).get("return_flag", stats.get("return_status", 1)))
        stats["return_status"] = FATROP_STATUSES.get(flag, f"fatrop_return_flag_{flag}")
        stats["solver"] = "fatrop"
        return stats


def _key(entry: ca.SX) -> int:
    return int(entry.element_hash())


def _entries(vector: ca.SX) -> list[ca.SX]:
    return [vector[i] for i in range(vector.numel())]


def _indices(x: ca.SX) -> dict[int, int]:
    return {_key(x[i]): i for i in range(x.numel())}


__all__ = ["FATROP_STATUSES", "FatropSolver", "StagewiseNLP"]
