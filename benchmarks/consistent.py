"""The consistent problem (``data/consistent.toml``) by collocation: convergence in mesh and ε.

Run: ``python benchmarks/consistent.py [--intervals 40 80 160] [--smoothing 1e-3 1e-4]`` from a
checkout with ``PYTHONPATH=.`` (or after ``pip install .``). For minimum CE, minimum TC and
y = 100 mm on the paper's step with ``Robot.consistent()`` and ``ẏ(0) = ẏ(T)``, it solves each
mesh and friction smoothing from the default start (continuation down to ε) and prints J_CE,
J_TC, ``success``, the mesh actually solved (dense repair), the gap between the reported J and an
independent trapezoid quadrature of the sampled torques (``ocp.independent_quadrature``), the
share of the step below the force margin, ``max |τ|``, ``max |τ_f|``, the ZMP margin and the wall
time, and, per problem and ε, the spread of J over the meshes (the issue asks for < 0.1 %).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import ocp

PROBLEMS = {
    "min CE": {"cost": "energy"},
    "min TC": {"cost": "torque_change"},
    "y = 100 mm": {"cost": "energy", "height": 0.100},
}


def measure(step: ocp.Step, robot: ocp.Robot, options: dict, intervals: int) -> dict:
    """One solve of the consistent problem and its checks."""
    started = time.perf_counter()
    solution = ocp.solve(step, robot, intervals=intervals, periodic_vertical_velocity=True,
                         **options)
    wall = time.perf_counter() - started
    samples = solution.sample(4001)
    energy, torque_change = ocp.independent_quadrature(solution, 20001)
    cost = getattr(solution, options["cost"])
    independent = energy if options["cost"] == "energy" else torque_change
    margin = robot.contact_margin * robot.gravity
    return {
        "J": cost, "J_CE": solution.energy, "J_TC": solution.torque_change,
        "success": solution.success, "intervals": solution.intervals,
        "quadrature_gap": independent / cost - 1.0,
        "below_margin": float(np.mean(samples["ydd"] + robot.gravity < margin - 1e-6)),
        "ankle": float(np.max(np.abs(samples["ankle_torque"]))),
        "prismatic": float(np.max(np.abs(samples["prismatic_torque"]))),
        "zmp_margin": float(robot.zmp_limit - np.max(np.abs(samples["zmp"]))),
        "wall": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, nargs="+", default=[40, 80, 160])
    parser.add_argument("--smoothing", type=float, nargs="+", default=[1e-3, 1e-4])
    args = parser.parse_args()
    step = ocp.Step.preset("consistent")
    print(f"{'problem':<11} {'eps':>7} {'N asked':>7} {'N':>4} {'success':>7} {'J':>11} "
          f"{'J_CE':>9} {'quad gap':>9} {'<margin':>7} {'|tau|max':>8} {'|tau_f|max':>10} "
          f"{'ZMP mm':>7} {'wall s':>7}")
    for name, options in PROBLEMS.items():
        for epsilon in args.smoothing:
            robot = ocp.Robot.consistent(friction_smoothing=epsilon)
            values = []
            for intervals in args.intervals:
                r = measure(step, robot, options, intervals)
                values.append(r["J"])
                print(f"{name:<11} {epsilon:7.0e} {intervals:7d} {r['intervals']:4d} "
                      f"{str(r['success']):>7} {r['J']:11.6g} {r['J_CE']:9.5f} "
                      f"{100 * r['quadrature_gap']:+8.3f}% {100 * r['below_margin']:6.2f}% "
                      f"{r['ankle']:8.3f} {r['prismatic']:10.3f} {1e3 * r['zmp_margin']:7.2f} "
                      f"{r['wall']:7.2f}")
            spread = (max(values) - min(values)) / min(values)
            print(f"{'':<11} {epsilon:7.0e} spread of J over the meshes: {100 * spread:.3f} %")


if __name__ == "__main__":
    main()
