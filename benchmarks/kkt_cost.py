"""What one Ipopt iteration and one NLP build cost on the consistent problem, against the mesh.

Run: ``python benchmarks/kkt_cost.py [--intervals 40 89 160] [--orders]`` from a checkout with
``PYTHONPATH=.`` (or after ``pip install .``).

1. **An iteration against N.** The smooth-sign consistent NLP (``Robot.consistent()``, periodic
   ``ẏ``, ``ε`` of the preset) solved cold through its continuation on ``N`` equal intervals, then
   once more from its own solution (the warm start on its own NLP): iterations and ms an
   iteration per stage. Ipopt's time is the augmented system's factorization in MUMPS (its
   ``print_timing_statistics``), so this is the cost of MUMPS on these KKT matrices.
2. **MUMPS's orderings** (``--orders``): ``mumps_pivot_order`` 7 (automatic, the default), 0
   (AMD), 2 (AMF), 4 (PORD), 5 (METIS), 6 (QAMD) on the 89-interval NLP, 40 iterations of the
   ``ε = 0.01`` stage: ms an iteration and the objective there (the iterates part when the
   pivoting does).
3. **A build and its serialization.** The exact-friction phase NLP of the consistent optimum
   (as ``ocp.solve`` ends, its mesh and phases): the symbolic graph, ``nlpsol`` (the
   derivative functions), and ``Function.serialize`` / ``deserialize`` of the built solver,
   with the bytes (what a disk cache of built solvers would save).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import casadi as ca

import ocp
from ocp import collocation


def per_iteration(stages) -> str:
    return ", ".join(f"{stage.iterations} it × {1e3 * stage.solve_time / max(stage.iterations, 1):.1f} ms"
                     for stage in stages)


def iterations_against_mesh(intervals: list[int]) -> None:
    print("1. the smooth consistent NLP: iterations x ms an iteration per stage")
    problem = ocp.Problem.consistent().replace(friction_sign="smooth")
    for n in intervals:
        method = ocp.DirectCollocation(intervals=n, dense_repair=0)
        cold = ocp.solve(problem, method)
        warm = ocp.solve(problem, method, initial_guess=cold)
        print(f"  N = {n:4d}: cold {per_iteration(cold.stages)}; warm on its own NLP "
              f"{per_iteration(warm.stages)}")


def orderings() -> None:
    print("2. MUMPS's orderings, N = 89, 40 iterations at eps = 0.01")
    base = ocp.Problem.consistent().replace(friction_sign="smooth")
    problem = dataclasses.replace(base, robot=base.robot.replace(friction_smoothing=0.01))
    for order in (7, 0, 2, 4, 5, 6):
        method = ocp.DirectCollocation(intervals=89, dense_repair=0, continuation=(0.1, 0.01),
                                       ipopt_options={"mumps_pivot_order": order, "max_iter": 40})
        solution = ocp.solve(problem, method)
        print(f"  mumps_pivot_order {order}: {per_iteration(solution.stages)}; "
              f"J {solution.objective:.10g}")


def build_and_serialize() -> None:
    print("3. the consistent optimum's phase NLP: build and serialization")
    solution = ocp.solve(ocp.Problem.consistent())
    nlp = solution.transcription
    started = time.perf_counter()
    graph = collocation.CollocationGraph(nlp.intervals, nlp.collocation.scheme,
                                         nlp.collocation.degree, nlp.friction,
                                         nlp.constraint_points, nlp.constraints, nlp.phases,
                                         nlp.terms)
    built = time.perf_counter()
    solver = graph.nlp.solver({"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    derived = time.perf_counter()
    data = solver.serialize()
    serialized = time.perf_counter()
    ca.Function.deserialize(data)
    loaded = time.perf_counter()
    hessian = solver.get_function("nlp_hess_l")
    print(f"  N = {nlp.intervals}, phases {nlp.phases.signs}: graph {built - started:.2f} s, "
          f"nlpsol {derived - built:.2f} s (Hessian {hessian.n_instructions():,} instructions), "
          f"serialize {serialized - derived:.2f} s ({len(data) / 1e6:.0f} MB), deserialize "
          f"{loaded - serialized:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, nargs="+", default=[40, 89, 160])
    parser.add_argument("--orders", action="store_true", help="also table 2")
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs, casadi {ca.__version__}")
    iterations_against_mesh(args.intervals)
    if args.orders:
        orderings()
    build_and_serialize()


if __name__ == "__main__":
    main()
