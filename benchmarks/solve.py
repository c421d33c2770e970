"""Wall time of ``ocp.solve``: cold (build + solve) and warm re-solve for a new step length.

Run: ``python benchmarks/solve.py [--runs 5] [--problem paper|consistent]``. Prints medians
over the runs, Ipopt's iteration counts and where the time goes (NLP build, Ipopt's function
evaluations, the rest of Ipopt). A cold run clears the NLP cache first, so it pays for building
the CasADi NLP and Ipopt. ``--problem consistent`` solves ``data/consistent.toml``'s problem
(exact friction: a cold solve is the smooth solve, the phase NLP and its jump splits; a warm
one starts from the exact solution, keeps its phases and builds the phase NLP of the new step).
"""

from __future__ import annotations

import argparse
import statistics
import time

import ocp
from ocp.collocation import cached_transcription

CASES = {
    "min CE (free)": {"cost": "energy"},
    "min TC (free)": {"cost": "torque_change"},
    "CE at y = 0.100 m": {"cost": "energy", "height": 0.100},
}


def _evaluation_time(solver) -> float:
    stats = solver.stats()
    return sum(value for key, value in stats.items() if key.startswith("t_wall_nlp_"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--problem", choices=("paper", "consistent"), default="paper")
    args = parser.parse_args()
    robot, step = ocp.Robot.preset(args.problem), ocp.Step.preset(args.problem)
    problem = ocp.parameters.problem_settings(args.problem)
    print(f"{'case':<20} {'cold [s]':>9} {'build [s]':>9} {'iters':>6} "
          f"{'warm [ms]':>10} {'iters':>6} {'eval share':>10}")
    for name, options in CASES.items():
        cold, build, cold_iterations = [], [], []
        for _ in range(args.runs):
            cached_transcription.cache_clear()
            started = time.perf_counter()
            solution = ocp.solver.solve_with(step, robot, **options, **problem)
            cold.append(time.perf_counter() - started)
            build.append(solution.build_time)
            cold_iterations.append(solution.iterations)
        # warm: a new step length from the converged neighbour, final smoothing only
        ocp.solve(step.replace(length=0.0705), robot, initial_guess=solution,
                  continuation=[robot.friction_smoothing], **options, **problem)  # warm variant
        warm, warm_iterations, shares = [], [], []
        for k in range(args.runs):
            new_step = step.replace(length=step.length * (1.01 + 0.01 * k))
            started = time.perf_counter()
            again = ocp.solve(new_step, robot, initial_guess=solution,
                              continuation=[robot.friction_smoothing], **options, **problem)
            warm.append(time.perf_counter() - started)
            warm_iterations.append(again.iterations)
            warm_solver = again.transcription.solver(warm=again.friction_sign == "smooth")
            shares.append(_evaluation_time(warm_solver) / again.solve_time)
            assert again.success, again.failure
        print(f"{name:<20} {statistics.median(cold):9.3f} {statistics.median(build):9.3f} "
              f"{statistics.median(cold_iterations):6.0f} {1e3 * statistics.median(warm):10.1f} "
              f"{statistics.median(warm_iterations):6.0f} {statistics.median(shares):10.0%}")
    print("eval share: fraction of the warm Ipopt time spent in CasADi function evaluations "
          "(the rest is Ipopt and its linear solver MUMPS)")


if __name__ == "__main__":
    main()
