"""Wall time of ``ocp.solve``: cold (build + solve) and warm re-solve for a new step length.

Run: ``python benchmarks/solve.py [--runs 5] [--problem paper|consistent]``. Prints medians
over the runs, Ipopt's iteration counts and where the time goes (NLP build, Ipopt's function
evaluations, the rest of Ipopt). A cold run clears both NLP caches first
(``ocp.collocation.cached_transcription``, the NLP on one mesh, and
``ocp.collocation.collocation_graph``, the symbolic NLP of a structure), so it pays for building
the CasADi NLP and Ipopt. A warm run is ``ocp.solve(problem, DirectCollocation(mesh=own mesh),
initial_guess=solution)`` for a new step length: the converged neighbour skips the continuation
(final smoothing only) and, on its own mesh (the cold solve's, after any dense repair), reuses
the built NLP and its multipliers. ``--problem consistent`` solves ``data/consistent.toml``'s problem
(exact friction: a cold solve is the smooth solve, the phase NLP and its jump splits; a warm
one starts from the exact solution, keeps its phases and builds the phase NLP of the new step).
"""

from __future__ import annotations

import argparse
import statistics
import time

import ocp
from ocp.collocation import cached_transcription, collocation_graph

CASES = {
    "min CE (free)": {"cost": "energy"},
    "min TC (free)": {"cost": "torque_change"},
    "CE at y = 0.100 m": {"cost": "energy", "height": 0.100},
}


def _evaluation_time(runs: list[dict]) -> float:
    """Wall time [s] the Ipopt runs spent in CasADi function evaluations."""
    return sum(value for stats in runs for key, value in stats.items()
               if key.startswith("t_wall_nlp_"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--problem", choices=("paper", "consistent"), default="paper")
    args = parser.parse_args()
    print(f"{'case':<20} {'cold [s]':>9} {'build [s]':>9} {'iters':>6} "
          f"{'warm [ms]':>10} {'iters':>6} {'eval share':>10}")
    for name, options in CASES.items():
        problem = ocp.Problem.preset(args.problem, **options)
        cold, build, cold_iterations = [], [], []
        for _ in range(args.runs):
            cached_transcription.cache_clear()
            collocation_graph.cache_clear()
            started = time.perf_counter()
            solution = ocp.solve(problem)
            cold.append(time.perf_counter() - started)
            build.append(solution.build_time)
            cold_iterations.append(solution.iterations)
        step = problem.step
        # warm: a new step length from the converged neighbour (final smoothing only) on its
        # own mesh (after any dense repair), so the built NLP and its multipliers are reused;
        # the first re-solve builds the warm-start solver variant, so it is not timed
        own_mesh = ocp.DirectCollocation(mesh=tuple(solution.transcription.mesh))
        ocp.solve(problem.replace(step=step.replace(length=step.length * 1.005)), own_mesh,
                  initial_guess=solution)
        warm, warm_iterations, shares = [], [], []
        for k in range(args.runs):
            new_step = step.replace(length=step.length * (1.01 + 0.01 * k))
            runs: list[dict] = []
            with ocp.ipopt.observing(lambda name, stats, runs=runs: runs.append(stats)):
                started = time.perf_counter()
                again = ocp.solve(problem.replace(step=new_step), own_mesh,
                                  initial_guess=solution)
                warm.append(time.perf_counter() - started)
            warm_iterations.append(again.iterations)
            shares.append(_evaluation_time(runs) / again.solve_time)
            assert again.success, again.failure
        print(f"{name:<20} {statistics.median(cold):9.3f} {statistics.median(build):9.3f} "
              f"{statistics.median(cold_iterations):6.0f} {1e3 * statistics.median(warm):10.1f} "
              f"{statistics.median(warm_iterations):6.0f} {statistics.median(shares):10.0%}")
    print("eval share: fraction of the warm Ipopt time spent in CasADi function evaluations "
          "(the rest is Ipopt and its linear solver MUMPS)")


if __name__ == "__main__":
    main()
