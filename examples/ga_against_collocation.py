"""The paper's GA against the collocation's optimum, on a robot of your own.

    python examples/ga_against_collocation.py [--mass 2.5] [--sole 0.03] [--generations 40]

A heavier robot with a shorter sole than the paper's (m = 1.75 kg, ±0.04 m) takes the paper's
step (L = 0.07 m, T = 0.8 s) on the paper's problem, at minimum consumed energy and at minimum
torque change. The GA searches the paper's waypoint polynomials; the collocation searches every
trajectory of its mesh and, started from the GA's walk, ends at or below it. It prints both
costs, the collocation's gap to the GA, and whether each walk holds its constraints between the
points too (the collocation says why when it does not).
"""

import argparse

import ga
import ocp

UNITS = {"energy": "N^2 m^2 s", "torque_change": "N^2 m^2 / s"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mass", type=float, default=2.5, help="the hip mass m [kg]")
    parser.add_argument("--sole", type=float, default=0.03,
                        help="the ZMP's limit about the ankle, half the sole [m]")
    parser.add_argument("--generations", type=int, default=40, help="GA generations")
    args = parser.parse_args()

    paper = ocp.Problem.paper()
    robot = paper.robot.replace(mass=args.mass, zmp_limit=args.sole)
    settings = ga.GASettings.preset("paper", generations=args.generations)
    print(f"robot: m = {robot.mass} kg, sole ±{robot.zmp_limit} m; step L = {paper.step.length} m,"
          f" T = {paper.step.duration} s")
    for cost in ("energy", "torque_change"):
        problem = paper.replace(robot=robot, cost=cost)
        best = ga.optimize(problem, settings, seed=1)
        solution = ocp.solve(problem, initial_guess=best)
        genetic, collocation = getattr(best, cost), getattr(solution, cost)
        print(f"minimum {cost}:")
        print(f"  GA:          J = {genetic:.6g} {UNITS[cost]}, success = {best.success}")
        print(f"  collocation: J = {collocation:.6g} {UNITS[cost]}, success = {solution.success}"
              f", {100 * (1 - collocation / genetic):.1f} % below the GA")
        if not solution.success:
            print(f"  not a success: {solution.failure}")


if __name__ == "__main__":
    main()
