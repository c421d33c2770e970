"""Ipopt against fatrop (the NLP stage by stage, ``ocp.stagewise``) per run kind.

Run: ``python benchmarks/solvers.py [--repeats 3]`` from a checkout with ``PYTHONPATH=.`` (or
after ``pip install .``).

For each run kind it solves the one NLP with ``DirectCollocation(solver="ipopt")`` and
``solver="fatrop"`` and prints per solver: the stages' iterations, ms an iteration, the solve
time (median of ``--repeats`` solves of the built NLP; the first solve, which builds it, is not
timed), J, ``success``, and the solver each stage used (a fatrop stage that does not converge
is solved again by Ipopt). The kinds: the paper's constant heights (cold, the default walk);
the paper's free minimum CE (cold: the continuation over ε); a warm re-solve of the paper's
free minimum CE at a neighbouring step length on its own mesh; the consistent problem's
smooth constant-height walk at 200 mm (its three ε stages); the consistent exact-friction
minimum CE re-solved warm at L + 5 % (the phase NLP); the constant heights of 100 and 250 mm on
80 intervals. ``DirectCollocation(solver="auto")`` (its row beside the two) takes fatrop only
where this table shows it reaching Ipopt's J in less time, with an iteration cap
(``ocp.collocation.FATROP_OPTIONS``) after which Ipopt takes over.
"""

from __future__ import annotations

import argparse
import statistics
import time

import ocp


def _run(problem: ocp.Problem, method: ocp.DirectCollocation, guess=None) -> tuple:
    started = time.perf_counter()
    solution = ocp.solve(problem, method, initial_guess=guess)
    return solution, time.perf_counter() - started


def _kinds() -> list[tuple[str, ocp.Problem, dict, object]]:
    paper = ocp.Problem.paper(cost="energy")
    consistent = ocp.Problem.consistent()
    near = ocp.Step(length=paper.step.length * 1.05, duration=paper.step.duration)
    free = ocp.solve(paper, ocp.DirectCollocation(solver="ipopt"))
    exact = ocp.solve(consistent, ocp.DirectCollocation(solver="ipopt"))
    consistent_near = ocp.Step(length=consistent.step.length * 1.05,
                               duration=consistent.step.duration)
    return [
        ("paper, y = 100 mm, cold", paper.replace(height=0.100), {}, None),
        ("paper, y = 125 mm, cold", paper.replace(height=0.125), {}, None),
        ("paper, y = 250 mm, cold", paper.replace(height=0.250), {}, None),
        ("paper, y = 100 mm, 80 intervals, cold", paper.replace(height=0.100), {"intervals": 80},
         None),
        ("paper, y = 250 mm, 80 intervals, cold", paper.replace(height=0.250), {"intervals": 80},
         None),
        ("paper, free min CE, cold", paper, {"dense_repair": 0}, None),
        ("paper, free min CE, warm L+5%", paper.replace(step=near),
         {"mesh": free.transcription.mesh, "dense_repair": 0}, free),
        ("consistent smooth, y = 200 mm", consistent.replace(height=0.2, friction_sign="smooth"),
         {}, None),
        ("consistent exact min CE, warm L+5%", consistent.replace(step=consistent_near),
         {"dense_repair": 0}, exact),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    repeats = parser.parse_args().repeats
    print(f"{'run kind':<38} {'solver':>7} {'iters':>6} {'ms/iter':>8} {'solve ms':>9} "
          f"{'J':>14} {'success':>7}  stages")
    for label, problem, settings, guess in _kinds():
        for solver in ("ipopt", "fatrop", "auto"):
            method = ocp.DirectCollocation(solver=solver, **settings)
            _run(problem, method, guess)                          # builds the NLP
            times, solution = [], None
            for _ in range(repeats):
                solution, _wall = _run(problem, method, guess)
                times.append(solution.solve_time)
            iterations = solution.iterations
            solve = statistics.median(times)
            print(f"{label:<38} {solver:>7} {iterations:6d} {1e3 * solve / max(iterations, 1):8.2f} "
                  f"{1e3 * solve:9.1f} {solution.objective:14.10g} {str(solution.success):>7}  "
                  f"{'+'.join(stage.solver for stage in solution.stages)}")


if __name__ == "__main__":
    main()
