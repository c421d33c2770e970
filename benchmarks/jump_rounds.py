"""What each round that splits the intervals holding an acceleration jump buys (exact friction).

Run: ``python benchmarks/jump_rounds.py [--rounds 0 1 2 4]`` from a checkout with
``PYTHONPATH=.`` (or after ``pip install .``).

The consistent problem's minimum CE (``ocp.Problem.consistent()``) at three steps, solved cold
with ``ocp.exact.JUMP_ROUNDS`` set to each ``--rounds``: ``J``, its change from the previous
row, the mesh, the iterations of each stage and the wall time. The rounds stop by themselves
once every interval holding a jump is shorter than ``JUMP_WIDTH`` ``T``.
"""

from __future__ import annotations

import argparse
import os
import time

import ocp
import ocp.exact as exact

STEPS = ((0.07, 0.8), (0.04, 0.6), (0.10, 1.0))
"""(L [m], T [s]): the preset's step and two corners of the library's grid."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, nargs="+", default=[0, 1, 2, 4])
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    print(f"{'L, T':>11} {'rounds':>6} {'J_CE':>14} {'change':>10} {'N':>4} {'wall s':>7}  "
          f"iterations per stage")
    saved = exact.JUMP_ROUNDS
    try:
        for length, duration in STEPS:
            problem = ocp.Problem.consistent().replace(step=ocp.Step(length, duration))
            last = None
            for rounds in args.rounds:
                exact.JUMP_ROUNDS = rounds
                started = time.perf_counter()
                solution = ocp.solve(problem)
                wall = time.perf_counter() - started
                change = "" if last is None else f"{solution.energy / last - 1:+.2e}"
                print(f"{length:5.2f} {duration:4.2f} {rounds:6d} {solution.energy:14.10f} "
                      f"{change:>10} {solution.intervals:4d} {wall:7.2f}  "
                      f"{[stage.iterations for stage in solution.stages]}"
                      f"{'' if solution.success else '  FAILED'}")
                last = solution.energy
    finally:
        exact.JUMP_ROUNDS = saved


if __name__ == "__main__":
    main()
