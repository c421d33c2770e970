"""Stick phases: where does letting the joint stick (friction anywhere within ±F_c at rest) lower
the consistent problem's minimum CE?

Run: ``python benchmarks/stick.py [--lengths 0.05 0.07] [--durations 0.6 0.8]
[--forces 4 8 12] [--intervals 40] [--prismatic-torque-max 1.2] [--dense-repair 2]`` from a
checkout with ``PYTHONPATH=.`` (or after ``pip install .``).

For every step ``(L, T)`` and Coulomb force ``F_c`` of the grid, the consistent minimum CE
(``ocp.Problem.consistent()``, exact friction) is solved with
``DirectCollocation(stick_phases=False)`` from the default start (sliding phases only: at rest
the friction stays at its phase's bound ``σ_p F_c``), then with ``stick_phases=True`` (the
default) from that solution: its own NLP re-solved, then phases of sign 0 wherever it rests
with the leg's load below ``F_c`` (``ocp.exact.stick_where_resting``, docs/model.md §10), so
both columns belong to the same local optimum (where the solve without stick phases does not
converge, the one with them starts from the default walk too). Columns: ``L``, ``T``, ``F_c``,
``J`` without and with stick phases, ``Δ = 1 − J_with / J_without`` in %, the phase signs of
each, ``success`` of each (converged and the dense check), and for the solution without stick
phases the share of the step at rest (``|v| ≤ 1e-6 m/s``) and the share at rest with the leg's
load below ``F_c`` (where a stick phase needs less motor force). Then the wall time of each.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import ocp
from ocp.exact import EXACT_REST_SPEED
from ocp.model import for_robot


def resting(solution: ocp.Solution, samples: int = 4001) -> tuple[float, float]:
    """Shares of the step at rest, and at rest with the leg's load below ``F_c``."""
    robot = solution.robot
    t = np.linspace(0.0, solution.step.duration, samples)
    values = for_robot(robot).evaluate(*solution.states_at(t), robot, solution.friction_sign_at(t))
    rest = np.abs(values["friction_velocity"]) <= EXACT_REST_SPEED
    load = values["prismatic_force"] - values["friction_force"]
    return float(rest.mean()), float((rest & (np.abs(load) < robot.friction_force)).mean())


def signs_text(solution: ocp.Solution) -> str:
    return " ".join(f"{sign:+d}" if sign else "0" for sign in solution.phase_signs) or "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lengths", type=float, nargs="+", default=[0.05, 0.07], help="L [m]")
    parser.add_argument("--durations", type=float, nargs="+", default=[0.6, 0.8], help="T [s]")
    parser.add_argument("--forces", type=float, nargs="+", default=[4.0, 8.0, 12.0],
                        help="F_c [N]")
    parser.add_argument("--intervals", type=int, default=40)
    parser.add_argument("--prismatic-torque-max", type=float, default=None,
                        help="the prismatic motor's limit [N m] (default the preset's 1.2)")
    parser.add_argument("--dense-repair", type=int, default=2,
                        help="rounds of the dense repair (DirectCollocation.dense_repair)")
    args = parser.parse_args()

    base = ocp.Problem.consistent()
    if args.prismatic_torque_max is not None:
        base = base.replace(robot=base.robot.replace(
            prismatic_torque_max=args.prismatic_torque_max))
    print(f"{'L m':>5} {'T s':>4} {'F_c N':>5} {'J without':>10} {'J with':>10} {'Δ %':>7} "
          f"{'phases without':>15} {'phases with':>15} {'ok w/o':>6} {'ok with':>7} "
          f"{'rest %':>6} {'holdable %':>10} {'s w/o':>6} {'s with':>6}")
    for length in args.lengths:
        for duration in args.durations:
            for force in args.forces:
                problem = base.replace(robot=base.robot.replace(friction_force=force),
                                       step=ocp.Step(length, duration))
                method = ocp.DirectCollocation(intervals=args.intervals,
                                               dense_repair=args.dense_repair)
                walls = []
                started = time.perf_counter()
                without = ocp.solve(problem, method.replace(stick_phases=False))
                walls.append(time.perf_counter() - started)
                started = time.perf_counter()
                with_ = ocp.solve(problem, method,
                                  initial_guess=without if without.converged else None)
                walls.append(time.perf_counter() - started)
                rest, holdable = (resting(without) if without.converged
                                  else (float("nan"), float("nan")))
                change = (100.0 * (1.0 - with_.energy / without.energy) if without.success
                          else float("nan"))
                print(f"{length:5.3f} {duration:4.2f} {force:5.1f} {without.energy:10.6f} "
                      f"{with_.energy:10.6f} {change:7.2f} {signs_text(without):>15} "
                      f"{signs_text(with_):>15} {str(without.success):>6} "
                      f"{str(with_.success):>7} {100 * rest:6.1f} {100 * holdable:10.1f} "
                      f"{walls[0]:6.1f} {walls[1]:6.1f}", flush=True)


if __name__ == "__main__":
    main()
