"""The weighted cost ``J_CE + w J_TC`` over ``w`` by both methods: a table and a figure.

Usage::

    python benchmarks/front.py [--problem paper|consistent] [--seed S] [--out front.png]

For each weight ``w`` [s²] the problem's cost is ``ocp.parameters.weighted_cost(1, w)``; the GA
runs its default settings with one seed, and the collocation solves the same problem from three
starts (the default walk, the GA's optimum and the previous weight's optimum) and keeps the
best (``Solution.local_optima`` has the others), the previous weight's a walk the robot can make
(``Solution.feasible``). Prints ``w``, both costs, the collocation's ``feasible`` and ``success``
(its J its walk's integral too) and the GA's ``success`` and plots ``J_TC`` against ``J_CE`` (log scale) with one point per weight.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)   # this folder's ga.py would shadow the ga package

import matplotlib  # noqa: E402

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402

import ga  # noqa: E402
import ocp  # noqa: E402
from ocp.parameters import weighted_cost  # noqa: E402

WEIGHTS = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
"""The weights ``w`` [s²] of ``J_TC``."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", choices=("paper", "consistent"), default="paper")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="front.png")
    args = parser.parse_args()
    base = ocp.Problem.preset(args.problem)
    settings = ga.GASettings.preset(args.problem)
    rows, previous = [], None
    method = ocp.DirectCollocation(starts=3)
    print(f"{'w [s^2]':>8} {'colloc J_CE':>12} {'J_TC':>10} {'feasible':>8} {'success':>7} "
          f"{'GA J_CE':>10} {'J_TC':>10} {'ok':>3} {'time [s]':>8}")
    for weight in WEIGHTS:
        started = time.perf_counter()
        problem = base.replace(cost=weighted_cost(1.0, weight))
        best = ga.optimize(problem, settings, seed=args.seed)
        solution = ocp.solve(problem, method, initial_guess=[None, best]
                             + ([] if previous is None else [previous]))
        rows.append((weight, solution, best))
        previous = solution if solution.feasible else previous   # a walk the robot can make
        print(f"{weight:8.0e} {solution.energy:12.5f} {solution.torque_change:10.4g} "
              f"{'yes' if solution.feasible else 'no':>8} "
              f"{'yes' if solution.success else 'no':>7} {best.energy:10.5f} "
              f"{best.torque_change:10.4g} {'yes' if best.success else 'no':>3} "
              f"{time.perf_counter() - started:8.1f}")
    figure = Figure(figsize=(6, 4.5))
    axes = figure.add_subplot()
    for method, index, marker in (("collocation", 1, "o-"), ("GA (seed %d)" % args.seed, 2, "s--")):
        axes.plot([row[index].energy for row in rows], [row[index].torque_change for row in rows],
                  marker, label=method)
        for row in rows:
            axes.annotate(f"w={row[0]:g}", (row[index].energy, row[index].torque_change),
                          fontsize=7, xytext=(3, 3), textcoords="offset points")
    axes.set_yscale("log")
    axes.set_xlabel("J_CE [N² m² s]")
    axes.set_ylabel("J_TC [N² m²/s]")
    axes.set_title(f"minimum of J_CE + w J_TC, {args.problem} problem")
    axes.legend()
    figure.tight_layout()
    figure.savefig(args.out, dpi=120)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
