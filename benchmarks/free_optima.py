"""The local optima of the paper's free problem: a stated multi-start of its minimum CE and TC.

Run: ``python benchmarks/free_optima.py [--starts 8] [--seeds 5]`` from a checkout with
``PYTHONPATH=.`` (or after ``pip install .``).

The paper's free problem (``ocp.Problem.paper()``: smoothed friction of ``ẏ cos θ``, no contact
margin, no actuator limits) has many local optima. For each cost this solves the default mesh
(40 intervals, Legendre degree 3) from ``--starts`` starts of ``ocp.solve`` (start 1 the
default walk, the others constant-height walks spread between ``height_min`` and the leg's
reach, ``ocp.solver.spread_starts``), from the best walk of the paper's GA with each of
``--seeds`` seeds, both with Ipopt and the default continuation on ``ε`` (0.1, 0.01, 0.001 m/s),
and from the default walk along other continuation paths (:data:`PATHS`) with Ipopt and with
fatrop; it prints every end (J; success, feasible with a J that is not its walk's integral, or
infeasible; time) and the best feasible one.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)          # benchmarks/ga.py must not shadow the ga package

import ga  # noqa: E402
import ocp  # noqa: E402


PATHS = ((1.0, 0.1, 0.01, 0.001), (0.1, 0.001), (0.01, 0.001), (0.001,))
"""Continuation paths on the friction smoothing ``ε`` [m/s] besides the default, each ending at
the paper's 1e-3 m/s."""


def _verdict(end) -> str:
    """``success``, ``feasible, J not the walk's integral`` or ``infeasible`` (a Solution or a
    LocalOptimum, whose status holds the failure in words)."""
    if end.success:
        return "success"
    failure = getattr(end, "failure", None) or end.status
    return ("feasible, J not the walk's integral" if "not the integral" in failure
            else "infeasible")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=8, help="starts of ocp.solve")
    parser.add_argument("--seeds", type=int, default=5, help="GA seeds, each a start")
    args = parser.parse_args()
    for cost in ("energy", "torque_change"):
        problem = ocp.Problem.paper(cost=cost)
        ends = []
        began = time.perf_counter()
        best = ocp.solve(problem, ocp.DirectCollocation(starts=args.starts, solver="ipopt"))
        elapsed = time.perf_counter() - began
        for optimum in best.local_optima:
            ends.append((optimum.start, optimum.objective, _verdict(optimum), elapsed / args.starts))
        for seed in range(args.seeds):
            walk = ga.optimize(problem, seed=seed)
            began = time.perf_counter()
            solution = ocp.solve(problem, ocp.DirectCollocation(solver="ipopt"),
                                 initial_guess=walk)
            ends.append((f"GA seed {seed}", solution.objective, _verdict(solution),
                         time.perf_counter() - began))
        for solver in ("ipopt", "fatrop"):
            for path in ((0.1, 0.01, 0.001),) + PATHS:
                if solver == "ipopt" and path == (0.1, 0.01, 0.001):
                    continue                      # the default start above
                began = time.perf_counter()
                solution = ocp.solve(problem, ocp.DirectCollocation(solver=solver,
                                                                    continuation=path))
                ends.append((f"{solver} ε {'→'.join(f'{e:g}' for e in path)}",
                             solution.objective, _verdict(solution),
                             time.perf_counter() - began))
        print(f"\nminimum {cost} of the paper's free problem (N = 40):")
        for name, value, verdict, seconds in sorted(ends, key=lambda end: end[1]):
            print(f"  {name:<26} J = {value:<10.6g} {verdict:<40} ({seconds:.1f} s)")
        good = [value for _, value, verdict, _ in ends if verdict != "infeasible"]
        if good:
            print(f"  {len(good)} of {len(ends)} feasible, J from {min(good):.6g} to "
                  f"{max(good):.6g}; best {min(good):.6g}")


if __name__ == "__main__":
    main()
