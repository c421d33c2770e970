"""Cost of one Ipopt iteration: the exact-friction NLP against the smooth one on the same mesh.

Run: ``python benchmarks/exact_iteration.py [--intervals 40 80]``. For each ``N``: the smooth
consistent minimum CE (``Robot.consistent()``, ``Step.paper()``, the consistent preset's
``[problem]``, the ε continuation on ``N`` equal intervals) gives the phases of constant friction
sign (``ocp.solver.detect_phases``) and the phase mesh of ``N`` intervals that ``ocp.solve``
builds for them. On that one mesh the smooth NLP (``tanh(v / ε)`` at the robot's ε) and the exact
NLP (docs/model.md §10: fixed signs, ``σ_p v ≥ 0``, free phase durations) are solved, each from
the smooth optimum (its states at the NLP's nodes, no multipliers), with ``ocp.solve``'s Ipopt
options. Printed per NLP: Ipopt's iterations, wall time per iteration and in all, the share of
it in the NLP's function evaluations (CasADi's ``t_wall_nlp_*``), the nonzeros of the constraint
Jacobian and of the Lagrangian Hessian (the sparsity of ``nlp_jac_g`` and ``nlp_hess_l``); then,
from a second, identical solve that writes Ipopt's journal at level 7 to a file, MUMPS's
factorizations per iteration (inertia corrections and the adaptive μ need more than one) and
the size of its factor (``INFO(9)``, doubles, the median over the factorizations); and the
ratios exact / smooth. A timing is one solve on a shared machine: the load is printed.

``--refined`` adds, per ``N``, the mesh that the whole exact solve (``ocp.solve(...,
friction_sign="exact")``) ends on, after its splits at acceleration jumps (docs/model.md §10,
step 3): both NLPs on the solution's nodes (the exact one with its phases), from that solution.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import tempfile
import time

import numpy as np

import ocp
from ocp.collocation import Phases, transcription
from ocp.model import STATE
from ocp.parameters import problem_settings
from ocp.solver import detect_phases, phase_mesh


def _start(problem, solution) -> np.ndarray:
    """The decision vector of ``problem`` from ``solution``'s polynomials at the NLP's nodes
    (the jerk of each interval its mean), as ``ocp.solve`` starts from a trajectory."""
    duration = solution.step.duration
    times = problem.node_times(duration)
    state, _ = solution.states_at(np.append(times.ravel(), duration))
    states = state[:, :-1].reshape(len(STATE), *times.shape)
    rows = [STATE.index("xdd"), STATE.index("ydd")]
    accelerations = np.column_stack([states[rows, :, 0], state[rows, -1]])
    jerks = np.diff(accelerations, axis=1) / (np.diff(problem.mesh) * duration)
    return problem.layout.pack(states, state[:, -1], jerks, problem.initial_durations(duration))


def _solve(mesh, phases, smooth, robot, step, periodic, options) -> dict:
    """One Ipopt solve of the NLP of ``mesh`` (and ``phases``) from ``smooth``."""
    problem = transcription(mesh, "legendre", 3, robot.friction, 2, options,
                            ocp.model.imposed_constraints(robot), phases)
    solver = problem.solver()
    lbx, ubx = problem.variable_bounds(None)
    lbg, ubg = problem.constraint_bounds(periodic)
    p = np.concatenate([robot.vector(), step.vector(), ocp.Problem(robot, step).weights])
    started = time.perf_counter()
    result = solver(x0=_start(problem, smooth), p=problem.parameters(p), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - started
    stats = solver.stats()
    energy = float(problem.costs(result["x"], p)[0])
    return {"iterations": int(stats["iter_count"]), "wall": wall, "status": stats["return_status"],
            "evaluations": sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")),
            "jacobian": solver.get_function("nlp_jac_g").sparsity_out(1).nnz(),
            "hessian": solver.get_function("nlp_hess_l").sparsity_out(0).nnz(),
            "variables": problem.layout.size, "constraints": problem.n_constraints,
            "energy": energy}


def _factorizations(mesh, phases, smooth, robot, step, periodic) -> tuple[float, float]:
    """MUMPS factorizations per iteration and the median factor size of the same solve, read
    from Ipopt's journal at level 7 (a file: the timed solve prints nothing)."""
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "ipopt.out")
        run = _solve(mesh, phases, smooth, robot, step, periodic,
                     {"output_file": path, "file_print_level": 7})
        with open(path, encoding="utf-8", errors="replace") as journal:
            sizes = [int(v) for v in re.findall(r"\(INFO\(9\)\) = (\d+)", journal.read())]
    return len(sizes) / max(run["iterations"], 1), statistics.median(sizes) if sizes else np.nan


def _compare(name, mesh, phases, start, robot, step, periodic) -> None:
    """The rows of the smooth and the exact NLP on ``mesh`` from ``start``, and their ratios."""
    rows = {}
    for label, nlp_phases in (("smooth", None), ("exact", phases)):
        row = _solve(mesh, nlp_phases, start, robot, step, periodic, {})
        row["per_iteration"] = row["wall"] / max(row["iterations"], 1)
        row["factorizations"], row["factor"] = _factorizations(mesh, nlp_phases, start, robot,
                                                               step, periodic)
        rows[label] = row
        print(f"{name:>4} {label:<7} {row['iterations']:>6} "
              f"{1e3 * row['per_iteration']:>8.1f} {row['wall']:>9.2f} "
              f"{100 * row['evaluations'] / row['wall']:>6.0f} {row['jacobian']:>8} "
              f"{row['hessian']:>8} {row['factorizations']:>9.2f} {row['factor']:>8.0f}  "
              f"{row['energy']:.6f} ({row['status']})", flush=True)
    exact, base = rows["exact"], rows["smooth"]
    print(f"{name:>4} {'ratio':<7} {exact['iterations'] / base['iterations']:>6.2f} "
          f"{exact['per_iteration'] / base['per_iteration']:>8.2f} "
          f"{exact['wall'] / base['wall']:>9.2f} {'':>6} "
          f"{exact['jacobian'] / base['jacobian']:>8.2f} "
          f"{exact['hessian'] / base['hessian']:>8.2f} "
          f"{exact['factorizations'] / base['factorizations']:>9.2f} "
          f"{exact['factor'] / base['factor']:>8.2f}  exact / smooth "
          f"({mesh.size - 1} intervals, phases {phases.signs}, {exact['variables']} / "
          f"{base['variables']} variables, {exact['constraints']} / {base['constraints']} "
          f"constraints)", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, nargs="+", default=[40, 80])
    parser.add_argument("--refined", action="store_true",
                        help="also the refined mesh the exact solve ends on")
    args = parser.parse_args()
    robot, step = ocp.Robot.consistent(), ocp.Step.paper()
    periodic = problem_settings("consistent")["periodic_vertical_velocity"]
    print(f"load average at the start: {os.getloadavg()[0]:.2f}")
    header = (f"{'N':>4} {'NLP':<7} {'iters':>6} {'ms/iter':>8} {'solve [s]':>9} {'eval %':>6} "
              f"{'jac nnz':>8} {'hess nnz':>8} {'fact/iter':>9} {'factor':>8}  J_CE")
    print(header)
    for intervals in args.intervals:
        smooth = ocp.solve(ocp.Problem(robot, step, periodic_vertical_velocity=periodic),
                           ocp.DirectCollocation(intervals=intervals))
        signs, bounds = detect_phases(smooth, robot)
        mesh, nodes = phase_mesh(bounds, intervals)
        _compare(f"{intervals}", mesh, Phases(signs, nodes), smooth, robot, step, periodic)
        if args.refined:
            exact = ocp.solve(ocp.Problem(robot, step, periodic_vertical_velocity=periodic,
                                          friction_sign="exact"),
                              ocp.DirectCollocation(intervals=intervals))
            mesh = exact.mesh_times / step.duration     # the solved nodes, for both NLPs
            mesh[0], mesh[-1] = 0.0, 1.0
            _compare(f"{intervals}r", mesh, exact.transcription.phases, exact, robot, step,
                     periodic)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
