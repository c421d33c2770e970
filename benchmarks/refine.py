"""``ga.refine_genes`` of the GA's minimum CE on the consistent problem: J, status and time per seed.

Run: ``python benchmarks/refine.py [--seeds 0 1 2 3 4] [--preset consistent]`` from a checkout
with ``PYTHONPATH=.`` (or after ``pip install .``).

For each seed it runs the preset's GA (80 × 50, the exact sign in its ``J_CE`` on the consistent
preset) and refines its best with ``ga.refine_genes`` (the exact-sign phase NLP, docs/model.md §12),
and prints: the GA's ``J_CE``, the refined one (``objective``: the exact-friction problem's, the
phase's sign also in the creep), the phase NLP's own value (``nlp_objective``), the GA's ``sgn``
fitness of the refined genes (``fitness_objective``) and how far it is above (the creep's dips,
§12), Ipopt's status,
``success``, rounds, iterations, the phase structure of the refined genes, the largest
constraint on the dense check, and the wall time of the GA and of the refinement. Then the
median and range of the refined ``J`` and of the refinement's time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)   # this folder's ga.py would shadow the ga package

import numpy as np  # noqa: E402

import ga  # noqa: E402
import ocp  # noqa: E402
from ga.genes import polynomials  # noqa: E402
from ga.phase_refinement import DETECT_SAMPLES, phases  # noqa: E402
from ocp.parameters import problem_settings  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--preset", default="consistent")
    args = parser.parse_args()
    settings = ocp.parameters.load_preset(args.preset)
    step, robot = ocp.Step(**settings["step"]), ocp.Robot(**settings["robot"])
    exact = problem_settings(args.preset)["friction_sign"] == "exact"
    print(f"preset {args.preset!r}, exact sign {exact}; J_CE in N^2 m^2 s")
    print(f"{'seed':>4} {'GA':>9} {'refined':>9} {'phase NLP':>10} {'sgn fit':>9} {'diff':>7} "
          f"{'status':<26} "
          f"{'ok':<5} {'rnd':>3} {'iter':>5} {'phases':<22} {'max g':>9} {'GA s':>6} "
          f"{'refine s':>8}")
    refined, times = [], []
    ga_settings = ga.GASettings.preset(args.preset)
    for seed in args.seeds:
        began = time.perf_counter()
        best = ga.optimize(ocp.Problem.preset(args.preset, robot=robot, step=step, friction_sign="exact" if exact else "smooth"), ga_settings, seed=seed)
        ga_time = time.perf_counter() - began
        began = time.perf_counter()
        local = ga.refine_genes(best, ga_settings)
        refine_time = time.perf_counter() - began
        switch_times, signs = phases(polynomials(local.genes, step,
                                                 best.periodic_vertical_velocity),
                                     robot, DETECT_SAMPLES)
        structure = "".join("+" if s > 0 else "-" for s in signs) + " " + ",".join(
            f"{t:.3f}" for t in switch_times)
        diff = local.fitness_objective / local.objective - 1
        print(f"{seed:>4} {best.energy:9.5f} {local.objective:9.5f} {local.nlp_objective:10.5f} "
              f"{local.fitness_objective:9.5f} {100 * diff:+6.2f}% {local.status:<26} {local.success!s:<5} {local.rounds:>3} "
              f"{local.iterations:>5} {structure:<22} {local.constraint_max.max():9.2e} "
              f"{ga_time:6.1f} {refine_time:8.1f}")
        refined.append(local.objective)
        times.append(refine_time)
    print(f"refined J_CE: median {np.median(refined):.5f}, range {min(refined):.5f} … "
          f"{max(refined):.5f}; refinement time: median {np.median(times):.1f} s, "
          f"range {min(times):.1f} … {max(times):.1f} s")


if __name__ == "__main__":
    main()
