"""Solve a step of your own by collocation, check it, and plot its torques.

    python examples/solve_your_step.py [--length 0.09] [--duration 0.9] [--paper] [--figure F]

The robot takes a 9 cm step in 0.9 s at minimum consumed energy, on the physically consistent
problem (Coulomb friction with stiction, actuator limits, no velocity jump; about 10 s), or with
--paper on the paper's own problem (its loopholes then show). It prints the cost, whether the
constraints hold between the collocation points too, the walk's loopholes, and with --figure
writes the torques over the step.
"""

import argparse

import ocp
from ocp.trajectory import loopholes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--length", type=float, default=0.09, help="step length L [m]")
    parser.add_argument("--duration", type=float, default=0.9, help="step duration T [s]")
    parser.add_argument("--paper", action="store_true", help="the paper's problem instead")
    parser.add_argument("--figure", help="write the torques over the step to this PNG")
    args = parser.parse_args()

    preset = ocp.Problem.paper() if args.paper else ocp.Problem.consistent()
    problem = preset.replace(step=ocp.Step(args.length, args.duration))
    solution = ocp.solve(problem)
    print(f"minimum CE of L = {args.length} m, T = {args.duration} s: "
          f"J_CE = {solution.energy:.6f} N^2 m^2 s, success = {solution.success}")
    print(f"  {solution.intervals} intervals, {solution.iterations} Ipopt iterations, "
          f"friction sign {solution.friction_sign} {solution.phase_signs or ''}")
    if not solution.success:
        print(f"  not a success: {solution.failure}")
    print(f"  loopholes: {', '.join(loopholes(solution)) or 'none'}")
    if args.figure:
        from matplotlib.figure import Figure

        samples = solution.sample(401)
        figure = Figure(figsize=(6, 3.5), layout="constrained")
        axes = figure.add_subplot()
        axes.plot(samples["t"], samples["ankle_torque"], label="ankle torque")
        axes.plot(samples["t"], samples["prismatic_torque"], label="prismatic motor torque")
        axes.set(xlabel="t [s]", ylabel="torque [N m]")
        axes.legend()
        figure.savefig(args.figure, dpi=100)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
