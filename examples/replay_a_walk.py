"""Replay a walk in closed loop: the ZMP law tracks the 100 mm constant-height step.

    python examples/replay_a_walk.py [--push 0.005]

The collocation plans the paper's step at a constant hip height of 100 mm; the closed-loop
simulator (the ZMP controller on the same model, docs/model.md §6) then tracks it from the plan's
own start and from a start pushed forward by ``--push`` metres, with the paper's law (eqs. 8-9,
no reference acceleration) and with the law plus the plan's accelerations as feed-forward. It
prints the largest tracking error of the hip, the smallest distance from the ZMP to the sole's
edge (negative: the ZMP left the sole), and whether the foot stayed flat on the floor. Then,
with MuJoCo installed (``pip install '.[mujoco]'``), the same plan replayed in that physics
engine (docs/model.md §13): a foot that can tip, slip and lift, the plan's torques with PD on
top.
"""

import argparse

import numpy as np

import ocp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--push", type=float, default=0.005,
                        help="the hip's start ahead of the plan's [m]")
    args = parser.parse_args()

    problem = ocp.Problem.paper(cost="energy", height=0.1)
    plan = ocp.solve(problem)
    print(f"plan: constant height {plan.height} m, J_CE = {plan.energy:.6f} N^2 m^2 s, "
          f"success = {plan.success}")
    for law, feed_forward in (("paper's law", False), ("feed-forward", True)):
        for start, offset in (("plan's start", None),
                              (f"pushed {1000 * args.push:g} mm", (args.push, 0.0, 0.0, 0.0))):
            replay = ocp.simulate(plan, feed_forward=feed_forward, initial_offset=offset)
            margin = problem.robot.zmp_limit - np.nanmax(np.abs(replay.zmp))
            flat = replay.lost_contact_at is None and replay.left_sole_at is None
            print(f"{law:>12}, {start:>14}: tracking error {1000 * replay.max_tracking_error:7.3f}"
                  f" mm, ZMP {1000 * margin:7.2f} mm inside the sole, foot flat = {flat}")
    try:
        from ocp.mujoco_replay import replay
        engine = replay(plan)
    except ImportError as error:
        print(f"MuJoCo: not installed ({error})")
        return
    print(f"MuJoCo: passes = {engine.passed}, hip {1000 * engine.max_hip_error:.3f} mm off the "
          f"plan, foot pitch {1000 * engine.max_pitch:.3f} mrad, slip {1000 * engine.max_slip:.4f}"
          f" mm, energy {engine.energy / engine.plan_energy:.4f} of J_CE")


if __name__ == "__main__":
    main()
