"""Accuracy of ``ocp.solve`` on the paper's step: constraints between knots, quadrature, mesh.

Run: ``python benchmarks/accuracy.py [--refine]``. Prints, for minimum CE, minimum TC and the
100 mm constant height: Ipopt's status, the ZMP and contact margins on 20,001 samples, ``J_CE``
against an independent trapezoidal quadrature of the sampled torques, and the change of ``J_CE``
when the mesh is doubled; then the error estimate of :func:`ocp.accuracy.estimate_error` against the
number of intervals, with the observed order; with ``--refine``, a refinement to 1e-6.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import ocp

CASES = {
    "min CE (free)": {"cost": "energy"},
    "min TC (free)": {"cost": "torque_change"},
    "CE at y = 0.100 m": {"cost": "energy", "height": 0.100},
    "min CE, periodic yd, no friction": {"cost": "energy", "periodic_vertical_velocity": True,
                                         "friction": "none"},
}


TIGHT = {"tol": ocp.accuracy.IPOPT_TOLERANCE}


def _robot_and_options(robot: ocp.Robot, options: dict) -> tuple[ocp.Robot, dict]:
    options = dict(options)
    friction = options.pop("friction", None)
    return (robot.replace(friction=friction) if friction else robot), options


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refine", action="store_true", help="also refine to 1e-6 (~2 min)")
    args = parser.parse_args()
    base, step = ocp.Robot.paper(), ocp.Step.paper()
    print(f"{'case':<34} {'status':<16} {'max|zmp| mm':>11} {'min(ydd+g)':>11} {'flight':>7} "
          f"{'J_CE (N=40)':>12} {'vs trapz':>9} {'J_CE (N=80)':>12} {'change':>8}")
    for name, options in CASES.items():
        robot, options = _robot_and_options(base, options)
        coarse = ocp.solver.solve_with(step, robot, intervals=40, **options)
        fine = ocp.solver.solve_with(step, robot, intervals=80, **options)
        s = coarse.sample(20001)
        normal = s["ydd"] + robot.gravity
        pushing = normal > 0.01 * robot.gravity
        print(f"{name:<34} {coarse.status[:16]:<16} {1e3 * np.abs(s['zmp'][pushing]).max():11.3f} "
              f"{normal.min():11.2e} {1 - pushing.mean():7.1%} {coarse.energy:12.6f} "
              f"{coarse.energy / ocp.accuracy.independent_quadrature(coarse)[0] - 1:+9.3%} {fine.energy:12.6f} "
              f"{fine.energy / coarse.energy - 1:+8.3%}")
    print("(max|zmp| where the ground pushes, ydd + g > 0.01 g; 'flight' is the rest of the step)")
    print()
    print("error estimate (relative state error, re-solve on the bisected mesh) and its order:")
    print(f"{'case':<34} " + " ".join(f"{'N=' + str(n):>12}" for n in (10, 20, 40, 80)))
    for name in ("min TC (free)", "CE at y = 0.100 m", "min CE, periodic yd, no friction"):
        robot, options = _robot_and_options(base, CASES[name])
        errors = [ocp.accuracy.estimate_error(ocp.solver.solve_with(step, robot, intervals=n, ipopt_options=TIGHT,
                                               **options)).max_error
                  for n in (10, 20, 40, 80)]
        orders = [np.log2(a / b) for a, b in zip(errors[:-1], errors[1:])]
        print(f"{name:<34} " + " ".join(f"{e:12.3e}" for e in errors))
        print(f"{'  observed order':<34} {'':>12} " + " ".join(f"{p:12.2f}" for p in orders))
    if args.refine:
        print()
        started = time.perf_counter()
        robot, options = _robot_and_options(base, CASES["CE at y = 0.100 m"])
        result = ocp.refine_mesh(ocp.solver.solve_with(step, robot, intervals=20, **options), tolerance=1e-6)
        for intervals, error, energy in result.history:
            print(f"  {intervals:5d} intervals: estimate {error:.3e}, J_CE {energy:.8f}")
        print(f"refinement of 'CE at y = 0.100 m' to 1e-6: "
              f"{'converged' if result.converged else 'NOT converged'} in "
              f"{time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
