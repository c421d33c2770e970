"""Reliability of ``ocp.solve`` over a grid of steps: converged, infeasible, failed, dense check.

Run: ``python benchmarks/reliability.py [--quick] [--workers 2] [--intervals N] [--verbose]``
from a checkout with ``PYTHONPATH=.`` (or after ``pip install .``). Solves L in {0.02, 0.045,
0.07, 0.095, 0.12} m x T in {0.4, 0.6, 0.8, 1.0, 1.2} s (``--quick``: every other one, 3 x 3)
for minimum CE (free), minimum TC (free) and CE at y = 0.100 m, with default options. Per
problem it counts steps rejected before solving (``ValueError``, unreachable), Ipopt's
``Solve_Succeeded`` (``converged``), infeasible and other failures, dense-check violations
(an entry of ``sol.constraint_max`` above ``dense_tolerance()``) among the converged, and
``success``; and the worst ``|x_zmp|`` where the ground pushes (``ÿ + g > 0.05 g``, 2001
samples) and the worst ``constraint_max``. The invariant: no solution has ``success=True`` with
a violated dense check; the exit status is 1 when one does.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import ocp
from ocp.solution import dense_tolerance

LENGTHS = (0.02, 0.045, 0.07, 0.095, 0.12)
DURATIONS = (0.4, 0.6, 0.8, 1.0, 1.2)
PROBLEMS = {
    "min CE (free)": {"cost": "energy"},
    "min TC (free)": {"cost": "torque_change"},
    "CE at y = 0.100 m": {"cost": "energy", "height": 0.100},
}
PUSHING = 0.05
"""The ZMP is measured where ``ÿ + g`` exceeds this fraction of g."""

COUNTS = ("solves", "rejected", "converged", "infeasible", "failed", "dense viol.", "success",
          "SUCCESS+VIOL.")


def solve_one(problem: str, length: float, duration: float, intervals: int | None) -> dict:
    """One solve, reduced to a picklable record (a Solution holds CasADi objects)."""
    record = {"problem": problem, "L": length, "T": duration, "status": "rejected",
              "success": False, "converged": False, "max_g": np.nan, "J_CE": np.nan,
              "zmp": np.nan, "wall": 0.0}
    robot = ocp.Robot.paper()
    options = dict(PROBLEMS[problem], **({} if intervals is None else {"intervals": intervals}))
    started = time.perf_counter()
    try:
        sol = ocp.solver.solve_with(ocp.Step(length, duration), robot, **options)
    except ValueError as error:
        return dict(record, status="rejected", message=str(error))
    except Exception as error:  # noqa: BLE001 - a crash is a failure of the solver, reported
        return dict(record, status=f"{type(error).__name__}: {error}"[:60],
                    wall=time.perf_counter() - started)
    wall = time.perf_counter() - started
    s = sol.sample(2001)
    pushing = s["ydd"] + robot.gravity > PUSHING * robot.gravity
    return dict(record, status=sol.status, success=bool(sol.success),
                converged=bool(getattr(sol, "converged", sol.status == "Solve_Succeeded")),
                constraint_max=np.asarray(sol.constraint_max, dtype=float),
                max_g=float(np.max(sol.constraint_max)), J_CE=float(sol.energy),
                zmp=float(np.abs(s["zmp"][pushing]).max()) if pushing.any() else np.nan,
                wall=wall)


def classify(record: dict, tolerance: float) -> dict[str, bool]:
    """The :data:`COUNTS` a record adds to (one ``True`` per count it falls in)."""
    rejected = record["status"] == "rejected"
    converged = record["converged"]
    infeasible = not rejected and not converged and "Infeasible" in record["status"]
    violated = not rejected and record["max_g"] > tolerance
    return {"solves": not rejected, "rejected": rejected, "converged": converged,
            "infeasible": infeasible, "failed": not (rejected or converged or infeasible),
            "dense viol.": converged and violated, "success": record["success"],
            "SUCCESS+VIOL.": record["success"] and violated}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 x 3 sub-grid")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--intervals", type=int, default=None, help="mesh intervals of ocp.solve")
    parser.add_argument("--verbose", action="store_true", help="one line per solve")
    args = parser.parse_args()
    lengths, durations = (LENGTHS[::2], DURATIONS[::2]) if args.quick else (LENGTHS, DURATIONS)
    jobs = [(problem, length, duration, args.intervals) for problem in PROBLEMS
            for length in lengths for duration in durations]
    tolerance = dense_tolerance()
    started = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            records = list(pool.map(solve_one, *zip(*jobs)))
    else:
        records = [solve_one(*job) for job in jobs]
    total = time.perf_counter() - started

    if args.verbose:
        print(f"{'problem':<18} {'L [m]':>6} {'T [s]':>5} {'status':<28} {'conv':>5} "
              f"{'success':>7} {'max g':>10} {'J_CE':>10} {'wall [s]':>8}")
        for r in records:
            print(f"{r['problem']:<18} {r['L']:6.3f} {r['T']:5.2f} {r['status'][:28]:<28} "
                  f"{r['converged']!s:>5} {r['success']!s:>7} {r['max_g']:10.2e} "
                  f"{r['J_CE']:10.4g} {r['wall']:8.2f}")
        print()
    print(f"{'problem':<18} " + " ".join(f"{name:>{max(len(name), 6)}}" for name in COUNTS)
          + f" {'max|zmp| mm':>11} {'worst g':>9} in")
    broken = 0
    for problem in PROBLEMS:
        mine = [r for r in records if r["problem"] == problem]
        flags = [classify(r, tolerance) for r in mine]
        counts = {name: sum(f[name] for f in flags) for name in COUNTS}
        broken += counts["SUCCESS+VIOL."]
        solved = [r for r in mine if r["status"] != "rejected"]
        zmp = max((r["zmp"] for r in solved if np.isfinite(r["zmp"])), default=np.nan)
        checked = [r for r in solved if "constraint_max" in r]
        worst = max(checked, key=lambda r: r["max_g"], default=None)
        where = "" if worst is None else ocp.CONSTRAINTS[int(np.argmax(worst["constraint_max"]))]
        print(f"{problem:<18} " + " ".join(f"{counts[name]:>{max(len(name), 6)}d}"
                                           for name in COUNTS)
              + f" {1e3 * zmp:11.3f} {np.nan if worst is None else worst['max_g']:9.2e} {where}")
    print(f"(dense tolerance {tolerance:g}; converged: Ipopt's Solve_Succeeded; dense viol. "
          f"counted among the converged; max|zmp| where ydd + g > {PUSHING:g} g, limit "
          f"{1e3 * ocp.Robot.paper().zmp_limit:g} mm)")
    print(f"total wall time {total:.1f} s for {len(jobs)} steps, {args.workers} worker(s)")
    if broken:
        print(f"INVARIANT BROKEN: {broken} solution(s) with success=True but the dense check "
              f"violated")
        return 1
    print("invariant holds: no success=True with a violated dense check")
    return 0


if __name__ == "__main__":
    sys.exit(main())
