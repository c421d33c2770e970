"""Your own cost and path constraint, solved by both methods on one model.

    python examples/own_cost.py [--generations 50]

A mixed cost (consumed energy plus a little torque change) under a cap on the rate of the
normal force, on the paper's step: the collocation's optimum and the GA's (its waypoint
polynomials), each with its cost and its largest constraint value.
"""

import argparse

import ga
import ocp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=50, help="GA generations")
    args = parser.parse_args()

    mixed = ocp.Integrand("mixed", lambda q: q["energy_rate"] + 0.01 * q["torque_change_rate"])
    cap = ocp.PathConstraint("normal_force_rate",
                             lambda q: (q["mass"] * q["yddd"] / 20.0) ** 2 - 1.0)
    problem = ocp.Problem.paper(cost=mixed, constraints=(cap,))
    solution = ocp.solve(problem)
    best = ga.optimize(problem, ga.GASettings.preset("paper", generations=args.generations),
                       seed=0)
    print(f"collocation: J = {solution.custom_cost:.6f}, success = {solution.success}")
    if not solution.success:
        print(f"  not a success: {solution.failure}")
    print(f"GA:          J = {best.custom_cost:.6f}, success = {best.success}, "
          f"largest g of the cap {best.constraint_max[-1]:.3g}")
    print(f"the collocation's optimum is {100 * (1 - solution.custom_cost / best.custom_cost):.1f} %"
          f" below the GA's")


if __name__ == "__main__":
    main()
