"""Closed-loop tracking of the paper's step: the paper's ZMP law, with and without feed-forward.

Run from the repository root: ``PYTHONPATH=. python benchmarks/simulate.py [--figure figures/simulate_zmp.png]``. Solves the minimum-CE
and minimum-TC trajectories of the paper's step (free height) and the minimum-CE one at
``y = 0.100 m``, tracks each with :func:`ocp.simulate` from its exact initial state and from a
5 mm / 0.05 m/s perturbed start, prints the tracking error, the ZMP margin and when the ZMP left
the sole or the contact was lost, then the perturbed feed-forward case for softer gains. Writes a
plot like the paper's Fig. 10: the ZMP over time with the sole limits, plan beside simulation.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ocp  # noqa: E402
from ocp.simulation import Gains, simulate  # noqa: E402

OFFSET = (0.005, 0.005, 0.05, 0.05)   # dx, dy [m], dxd, dyd [m/s]
CASES = {
    "min CE (free)": {"cost": "energy"},
    "min TC (free)": {"cost": "torque_change"},
    "CE at y = 0.100 m": {"cost": "energy", "height": 0.100},
}
FLIGHT = 0.01   # normal force below this fraction of m g counts as (nearly) no contact


def _time(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"


def _row(name: str, start: str, law: str, sim, robot: ocp.Robot) -> str:
    light = np.mean(sim.normal_force < FLIGHT * robot.mass * robot.gravity)
    return (f"{name:<18} {start:<9} {law:<13} {1e3 * sim.max_tracking_error:9.4f} "
            f"{1e3 * sim.zmp_margin:10.2f} {_time(sim.left_sole_at):>9} "
            f"{_time(sim.lost_contact_at):>9} {np.min(sim.normal_force):8.2f} "
            f"{np.mean(~sim.contact):7.1%} {light:7.1%}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure", type=Path, default=Path("figures/simulate_zmp.png"))
    parser.add_argument("--frequencies", default="25,15,10,7,5",
                        help="natural frequencies [rad/s] of the gain sweep (comma separated)")
    args = parser.parse_args()
    robot, step = ocp.Robot.paper(), ocp.Step.paper()
    gains = Gains.tuned(robot)
    print(f"gains: k_p = {gains.k_px:.2f} N/m, k_v = {gains.k_vx:.2f} N s/m in x and y "
          f"(omega = 25 rad/s, zeta = 1); zmp_limit = {1e3 * robot.zmp_limit:g} mm; "
          f"perturbed start offset (dx, dy, dxd, dyd) = {OFFSET} m, m/s")
    header = (f"{'trajectory':<18} {'start':<9} {'law':<13} {'err [mm]':>9} {'margin[mm]':>10} "
              f"{'left [s]':>9} {'lost [s]':>9} {'min N[N]':>8} {'no cont':>7} {'N<1%mg':>7}")
    print(header)
    print("-" * len(header))
    solutions, simulations, elapsed = {}, {}, []
    for name, options in CASES.items():
        solution = ocp.solver.solve_with(step, robot, **options)
        assert solution.success, solution.status
        solutions[name] = solution
        for start, offset in (("exact", None), ("perturbed", OFFSET)):
            for law, feed_forward in (("paper", False), ("feed-forward", True)):
                started = time.perf_counter()
                sim = simulate(solution, robot, feed_forward=feed_forward, initial_offset=offset)
                elapsed.append(time.perf_counter() - started)
                assert sim.success, sim.status
                simulations[name, start, law] = sim
                print(_row(name, start, law, sim, robot))
    print(f"simulate(): median {1e3 * np.median(elapsed):.0f} ms per call (2001 output times, "
          f"CVODES, rtol 1e-10)")
    print("err: max |position error|; margin: zmp_limit - max|zmp| where the ground pushes "
          "(N > 1e-5 N); left/lost: first time the ZMP left the sole / N went below -1e-5 N;\n"
          "no cont: share of the step with |N| <= 1e-5 N or N < 0 (ZMP undefined); "
          "N<1%mg: share with N below 1 % of the weight")

    print("\nperturbed start, feed-forward, softer gains (zeta = 1):")
    sweep_header = f"{'trajectory':<18} {'omega':>6} {'k_p[N/m]':>9} {'k_v[Ns/m]':>9} " \
                   f"{'err [mm]':>9} {'margin[mm]':>10} {'left [s]':>9} {'lost [s]':>9}"
    print(sweep_header)
    print("-" * len(sweep_header))
    for name in ("min TC (free)", "CE at y = 0.100 m"):
        for frequency in (float(value) for value in args.frequencies.split(",")):
            soft = Gains.tuned(robot, frequency=frequency)
            sim = simulate(solutions[name], robot, gains=soft, feed_forward=True,
                           initial_offset=OFFSET)
            print(f"{name:<18} {frequency:6.1f} {soft.k_px:9.2f} {soft.k_vx:9.2f} "
                  f"{1e3 * sim.max_tracking_error:9.4f} {1e3 * sim.zmp_margin:10.2f} "
                  f"{_time(sim.left_sole_at):>9} {_time(sim.lost_contact_at):>9}")

    _figure(args.figure, robot, solutions, simulations)
    print(f"\nwrote {args.figure}")


def _figure(path: Path, robot: ocp.Robot, solutions, simulations) -> None:
    names = list(solutions)
    figure, axes = plt.subplots(len(names), 2, figsize=(11, 3.2 * len(names)), sharex=True,
                                squeeze=False)
    limit_mm = 1e3 * robot.zmp_limit
    for row, name in enumerate(names):
        plan = solutions[name].sample(2001)
        for column, start in enumerate(("exact", "perturbed")):
            ax = axes[row, column]
            paper = simulations[name, start, "paper"]
            forward = simulations[name, start, "feed-forward"]
            flight = plan["ydd"] + robot.gravity < FLIGHT * robot.gravity
            if flight.any():
                ax.fill_between(plan["t"], -3 * limit_mm, 3 * limit_mm, where=flight,
                                color="0.85", step="mid", label="plan: N < 1% m g (ZMP ill-defined)")
            ax.axhline(limit_mm, color="k", lw=1.2, ls="--")
            ax.axhline(-limit_mm, color="k", lw=1.2, ls="--", label="sole (±zmp_limit)")
            ax.plot(plan["t"], 1e3 * plan["zmp"], color="C0", lw=2.5, label="plan")
            ax.plot(forward.t, 1e3 * forward.zmp, color="C1", lw=1.2, label="sim, feed-forward")
            ax.plot(paper.t, 1e3 * paper.zmp, color="C3", lw=1.0, label="sim, paper's law")
            ax.set_ylim(-3 * limit_mm, 3 * limit_mm)
            ax.set_title(f"{name}, {start} start", fontsize=10)
            ax.set_ylabel("ZMP ξ [mm]")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    figure.suptitle(f"ZMP over the paper's step (cf. paper Fig. 10), perturbed start = {OFFSET} "
                    f"(m, m/s); gains ω = 25 rad/s, ζ = 1; clipped to ±3 zmp_limit",
                    fontsize=9)
    figure.tight_layout(rect=(0, 0.03, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)


if __name__ == "__main__":
    main()
