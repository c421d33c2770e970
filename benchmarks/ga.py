"""Benchmark of the paper's GA: wall time, fitness throughput, spread over seeds, refinement, pymoo.

Run from the repository root::

    python benchmarks/ga.py                    # everything
    python benchmarks/ga.py --site DIR         # DIR holds pymoo (a benchmark-only dependency)

Prints plain text; nothing is written.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ga  # noqa: E402
import ocp  # noqa: E402


def paper_run_time(step: ocp.Step, robot: ocp.Robot, repeats: int) -> None:
    started = time.perf_counter()
    first = ga.optimize(step, robot, cost="energy", seed=0)
    cold = time.perf_counter() - started
    times = [ga.optimize(step, robot, cost="energy", seed=0).wall_time for _ in range(repeats)]
    print(f"paper run (80 x 50, CE, seed 0): cold {cold:.3f} s (mapped functions built), "
          f"warm median {statistics.median(times):.3f} s over {repeats} "
          f"(min {min(times):.3f}); {first.evaluations} evaluations; J_CE = {first.energy:.5f}")


def throughput(step: ocp.Step, robot: ocp.Robot, size: int) -> None:
    bounds = ga.GeneBounds.from_preset(step)
    genes = bounds.lower + np.random.default_rng(0).random((size, 8)) * (bounds.upper - bounds.lower)
    config = ocp.load_preset()["ga"]
    fitness = ga.Fitness.from_config(step, robot, "energy", config)
    fitness(genes[:64])
    started = time.perf_counter()
    fitness(genes)
    elapsed = time.perf_counter() - started
    points = fitness.grid(ga.polynomials(genes[:1], step))[0].shape[1]
    print(f"fitness throughput: {size} individuals in {elapsed:.3f} s = {size / elapsed:,.0f} "
          f"individuals/s ({points} quadrature points each, "
          f"{size * points / elapsed / 1e6:.2f} M model points/s)")


def seeds(step: ocp.Step, robot: ocp.Robot, count: int, refine: bool) -> None:
    rows = []
    print(f"{'seed':>4} {'best J_CE':>10} {'gen<=1%':>7} {'evals':>5} {'max|zmp| mm':>11} "
          f"{'success':>7}" + (f" {'refined J':>10} {'GA above':>8} {'Ipopt status':>27} "
                               f"{'time s':>6}" if refine else ""))
    for seed in range(count):
        result = ga.optimize(step, robot, cost="energy", seed=seed)
        zmp = np.max(np.abs(result.sample(2001)["zmp"])) * 1e3
        line = (f"{seed:>4} {result.energy:>10.5f} {result.converged_generation():>7} "
                f"{result.evaluations:>5} {zmp:>11.2f} {str(result.success):>7}")
        row = [result.energy, result.converged_generation()]
        if refine:
            local = ga.refine(result)
            line += (f" {local.objective:>10.5f} {result.energy / local.objective - 1:>8.1%} "
                     f"{local.status:>27} {local.solve_time:>6.1f}")
            row.append(local.objective)
        print(line)
        rows.append(row)
    values = np.array(rows)
    best = values[:, 0]
    print(f"best J_CE over {count} seeds: min {best.min():.5f}, max {best.max():.5f}, "
          f"mean {best.mean():.5f}, std {best.std(ddof=1):.5f} "
          f"(spread (max-min)/min = {(best.max() - best.min()) / best.min():.1%}); "
          f"within 1 % of final by generation: median {int(np.median(values[:, 1]))}, "
          f"max {int(values[:, 1].max())}")
    if refine:
        print(f"refined J_CE: min {values[:, 2].min():.5f}, max {values[:, 2].max():.5f}; "
              f"GA best above its refined local optimum by "
              f"{np.median(best / values[:, 2] - 1):.1%} (median)")


def pymoo_comparison(step: ocp.Step, robot: ocp.Robot, count: int) -> None:
    try:
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.problem import Problem as PymooProblem
        from pymoo.optimize import minimize
    except ImportError:
        print("pymoo: not installed (pip install pymoo, or --site DIR); comparison skipped")
        return
    import pymoo

    config = ocp.load_preset()["ga"]
    bounds = ga.GeneBounds.from_preset(step)
    problem = ga.Problem(bounds, ga.Fitness.from_config(step, robot, "energy", config))

    class Biped(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=8, n_obj=1, xl=bounds.lower, xu=bounds.upper)

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = problem.costs(x)

    ours, theirs, our_time, their_time = [], [], [], []
    for seed in range(count):
        mine = ga.optimize(step, robot, cost="energy", seed=seed)
        started = time.perf_counter()
        result = minimize(Biped(), GA(pop_size=int(config["population"]), eliminate_duplicates=True),
                          ("n_evals", mine.evaluations), seed=seed, verbose=False)
        their_time.append(time.perf_counter() - started)
        ours.append(mine.value)
        our_time.append(mine.wall_time)
        theirs.append(float(result.F[0]))
    print(f"pymoo {pymoo.__version__} GA (pop 80, SBX + polynomial mutation, its defaults) on the "
          f"same fitness and the same number of evaluations, {count} seeds:")
    print(f"  GAOT (ours): best J median {np.median(ours):.5f} [min {min(ours):.5f}, max "
          f"{max(ours):.5f}], wall {np.median(our_time):.3f} s")
    print(f"  pymoo GA   : best J median {np.median(theirs):.5f} [min {min(theirs):.5f}, max "
          f"{max(theirs):.5f}], wall {np.median(their_time):.3f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--population", type=int, default=10_000)
    parser.add_argument("--no-refine", action="store_true")
    parser.add_argument("--site", default=None, help="extra site directory holding pymoo")
    arguments = parser.parse_args()
    if arguments.site:
        sys.path.append(arguments.site)
    step, robot = ocp.Step.paper(), ocp.Robot.paper()
    print(f"robot: friction {robot.friction!r}, eps {robot.friction_smoothing} m/s; "
          f"step L = {step.length} m, T = {step.duration} s")
    paper_run_time(step, robot, arguments.repeats)
    throughput(step, robot, arguments.population)
    seeds(step, robot, arguments.seeds, not arguments.no_refine)
    pymoo_comparison(step, robot, arguments.seeds)


if __name__ == "__main__":
    main()
