"""A small gait library and its lookup: the walk at a step between the grid's points.

    python examples/library_lookup.py [--out library.h5]

Minimum torque change over 3 step lengths x 3 durations (the paper's problem), then the walk
at L = 0.065 m, T = 0.75 s looked up from the library (in well under a millisecond) against
the same step solved directly.
"""

import argparse
import time

import compare.library as library
import ocp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="also keep the library in this HDF5 file")
    args = parser.parse_args()

    gait = library.sweep((0.06, 0.07, 3), (0.7, 0.8, 3), ("torque_change",), out=args.out,
                         progress=False)
    print(f"library: {gait.counts()['torque_change']['solved']} of 9 points solved")
    gait.trajectory(0.065, 0.75)                  # the first call builds the lookup's table
    started = time.perf_counter()
    walk = gait.trajectory(0.065, 0.75)
    looked_up = time.perf_counter() - started
    direct = ocp.solve(ocp.Problem.paper(cost="torque_change").replace(step=ocp.Step(0.065, 0.75)))
    state, _ = walk.states_at([0.0, 0.375, 0.75])
    solved, _ = direct.states_at([0.0, 0.375, 0.75])
    print(f"lookup in {1e3 * looked_up:.2f} ms; its hip height at t = 0, T/2, T: "
          + ", ".join(f"{v:.4f}" for v in state[1]) + " m")
    print("solved directly:                      "
          + ", ".join(f"{v:.4f}" for v in solved[1]) + " m")


if __name__ == "__main__":
    main()
