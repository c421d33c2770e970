"""The consistent problem (``data/consistent.toml``) by collocation: convergence in mesh and ε.

Run: ``python benchmarks/consistent.py [--intervals 40 80 160] [--smoothing 1e-3 1e-4]
[--starts 5]`` from a checkout with ``PYTHONPATH=.`` (or after ``pip install .``).

For minimum CE, minimum TC and y = 100 mm on the paper's step with ``Robot.consistent()`` and
``ẏ(0) = ẏ(T)`` it prints three tables:

1. **Exact friction** (``friction_sign="exact"``, the preset's): the first mesh solved cold from
   ``--starts`` starts, each finer mesh started from the first mesh's solution (the same local
   optimum followed through the meshes), and the spread of J over the meshes.
2. **The local optima** of the cold multi-start of table 1 (J and status per start).
3. **Smooth friction** ``tanh(v/ε)`` for each ``--smoothing`` and mesh, cold, for comparison: how
   J moves with ε and the mesh when the sign is smoothed.
4. **The minimum-TC reference** (``ocp.constant_torque_walk``, docs/model.md §11), with
   ``--problems reference``: J_CE for 100 to 800 RK4 steps and each ``--smoothing``, the quadrature
   gap, the torques and the walk's shape.

Columns: the J minimized, J_CE, ``success``, the mesh actually solved (jump splitting and dense
repair add intervals), the gap between the reported J and an independent trapezoid quadrature
(``ocp.accuracy.independent_quadrature``, 40001 times, with the solution's own friction sign), the least
normal force over m g on 8001 samples, ``max |τ|``, ``max |τ_f|``, the ZMP margin, ``ẏ(0) − ẏ(T)``,
the switch times and the wall time.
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

HEADER = (f"{'problem':<11} {'sign':>6} {'N asked':>7} {'N':>4} {'success':>7} {'J':>11} "
          f"{'J_CE':>9} {'quad gap':>9} {'N/mg min':>8} {'|tau|max':>8} {'|tau_f|max':>10} "
          f"{'ZMP mm':>7} {'yd jump':>8} {'wall s':>7}  switches [s]")


def measure(solution: ocp.Solution, cost: str, wall: float) -> dict:
    """The checks of one solution."""
    robot = solution.robot
    samples = solution.sample(8001)
    energy, torque_change = ocp.accuracy.independent_quadrature(solution, 40001)
    value = getattr(solution, cost)
    independent = energy if cost == "energy" else torque_change
    return {
        "J": value, "J_CE": solution.energy, "success": solution.success,
        "intervals": solution.intervals,
        "quadrature_gap": independent / value - 1.0 if value else float("nan"),
        "normal": float(np.min(samples["ydd"] + robot.gravity) / robot.gravity),
        "ankle": float(np.max(np.abs(samples["ankle_torque"]))),
        "prismatic": float(np.max(np.abs(samples["prismatic_torque"]))),
        "zmp_margin": float(robot.zmp_limit - np.max(np.abs(samples["zmp"]))),
        "jump": float(samples["yd"][0] - samples["yd"][-1]),
        "switches": solution.switch_times, "wall": wall,
    }


def row(name: str, sign: str, asked: int, r: dict) -> str:
    switches = " ".join(f"{t:.5f}" for t in r["switches"])
    return (f"{name:<11} {sign:>6} {asked:7d} {r['intervals']:4d} {str(r['success']):>7} "
            f"{r['J']:11.6g} {r['J_CE']:9.6f} {100 * r['quadrature_gap']:+8.3f}% "
            f"{r['normal']:8.3f} {r['ankle']:8.3f} {r['prismatic']:10.3f} "
            f"{1e3 * r['zmp_margin']:7.2f} {r['jump']:+8.1e} {r['wall']:7.2f}  {switches}")


def spread(values: list[float]) -> str:
    return f"{100 * (max(values) - min(values)) / min(values):.3f} %" if min(values) > 0 else "-"


def reference_table(step: ocp.Step, robot: ocp.Robot, smoothings: list[float]) -> None:
    """Table 4: the cheapest walk of zero torque change, in RK4 steps and ε."""
    print("4. the minimum-TC reference: the cheapest walk of zero torque change")
    print(f"{'steps':>6} {'eps':>7} {'success':>7} {'J_CE':>11} {'smoothed J':>11} {'quad gap':>9} "
          f"{'tau':>8} {'F N':>8} {'tau_f':>15} {'y0 mm':>7} {'l min mm':>8} {'xd0':>7} "
          f"{'N/mg min':>8} {'wall s':>7}  switches [s]")
    energies = []
    for steps in (100, 200, 400, 800):
        for epsilon in smoothings:
            started = time.perf_counter()
            walk = ocp.constant_torque_walk(step, robot, steps=steps, smoothing=epsilon)
            wall = time.perf_counter() - started
            samples = walk.sample(40001)
            rate = 0.5 * (samples["ankle_torque"] ** 2 + samples["prismatic_torque"] ** 2)
            gap = np.trapezoid(rate, samples["t"]) / walk.energy - 1.0
            energies.append(walk.energy)
            motor = f"{samples['prismatic_torque'].min():.3f}/{samples['prismatic_torque'].max():.3f}"
            print(f"{steps:6d} {epsilon:7.0e} {str(walk.success):>7} {walk.energy:11.7f} "
                  f"{walk.energy_smoothed:11.7f} {100 * gap:+8.4f}% {walk.ankle_torque:8.1e} "
                  f"{walk.leg_force:8.4f} {motor:>15} {1e3 * walk.initial_state[1]:7.2f} "
                  f"{1e3 * np.min(np.hypot(samples['x'], samples['y'])):8.2f} "
                  f"{walk.initial_state[2]:7.4f} "
                  f"{np.min(samples['ydd'] + robot.gravity) / robot.gravity:8.3f} {wall:7.2f}  "
                  + " ".join(f"{t:.4f}" for t in walk.switch_times), flush=True)
    print(f"{'':<6} spread of J_CE over steps and eps: {spread(energies)}\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, nargs="+", default=[40, 80, 160])
    parser.add_argument("--smoothing", type=float, nargs="+", default=[1e-3, 1e-4])
    parser.add_argument("--starts", type=int, default=5)
    parser.add_argument("--problems", nargs="+", default=[*PROBLEMS, "reference"],
                        choices=[*PROBLEMS, "reference"])
    args = parser.parse_args()
    step = ocp.Step.preset("consistent")
    robot = ocp.Robot.consistent()
    common = {"periodic_vertical_velocity": True}
    if "reference" in args.problems:
        reference_table(step, robot, args.smoothing)
    args.problems = [name for name in args.problems if name != "reference"]
    if not args.problems:
        return

    print("1. exact friction: first mesh cold from", args.starts, "starts, finer meshes from it")
    print(HEADER)
    optima = {}
    for name in args.problems:
        options = PROBLEMS[name]
        first, values = None, []
        for intervals in args.intervals:
            started = time.perf_counter()
            solution = ocp.solver.solve_with(step, robot, intervals=intervals, friction_sign="exact",
                                 starts=args.starts if first is None else 1,
                                 initial_guess=first, **common, **options)
            r = measure(solution, options["cost"], time.perf_counter() - started)
            values.append(r["J"])
            print(row(name, "exact", intervals, r), flush=True)
            if first is None:
                first, optima[name] = solution, solution.local_optima
        print(f"{'':<11} spread of J over the meshes: {spread(values)}")

    print("\n2. local optima of the cold multi-start (first mesh)")
    for name, found in optima.items():
        for optimum in found:
            print(f"{name:<11} {optimum.start:<16} J = {optimum.objective:.6g}  J_CE = "
                  f"{optimum.energy:.6f}  {'success' if optimum.success else optimum.status}")

    print("\n3. smooth friction tanh(v/eps), every mesh cold")
    print(HEADER)
    for name in args.problems:
        options = PROBLEMS[name]
        for epsilon in args.smoothing:
            smooth = robot.replace(friction_smoothing=epsilon)
            values = []
            for intervals in args.intervals:
                started = time.perf_counter()
                solution = ocp.solver.solve_with(step, smooth, intervals=intervals, **common, **options)
                r = measure(solution, options["cost"], time.perf_counter() - started)
                values.append(r["J"])
                print(row(name, f"{epsilon:.0e}", intervals, r), flush=True)
            print(f"{'':<11} eps {epsilon:.0e}: spread of J over the meshes: {spread(values)}")


if __name__ == "__main__":
    main()
