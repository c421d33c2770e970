"""The gait library: warm re-solves, sweep wall times (1, 2 workers, Dask), lookup, scaling.

Run: ``PYTHONPATH=. python benchmarks/library.py [--quick] [--no-dask] [--no-consistent]``
(``--resolve FILE``: only the warm re-solves of a saved library, with three sets of Ipopt options)
(or after ``pip install '.[distributed]'``). The machine may be shared: wall times are upper
bounds. Prints:

1. the default grid (11 x 9, both costs, paper preset) with 1 worker (in this process), 2
   local processes and a Dask LocalCluster of 2: wall time, points solved / failed, whether the
   three libraries are the same point by point;
2. the warm re-solve over that sweep (the solve on the library's mesh from a solved neighbour):
   median time and Ipopt iterations, against the seed's cold solve; and the whole job (with the
   dense repair) per point;
3. the lookup on held-out (L, T) (the centres of the grid's cells, at least 20): time per
   ``Library.trajectory`` call, the optimality gap ``J(lookup) / J(polish) − 1`` against a fresh
   ``ocp.solve`` started from the lookup (the local optimum next to it; ``J`` of the lookup by
   ``ocp.accuracy.independent_quadrature``), and against a fresh cold ``ocp.solve`` (which may end in
   another local optimum), the largest path constraint on 20001 samples (and which), the ZMP
   margin and the boundary conditions;
4. the scaling: measured time per point times 101 x 81 x 2 points, and with n workers;
5. the consistent preset (exact friction), minimum CE, on a 3 x 3 grid (``--consistent-grid``):
   time per point.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)   # this folder's ga.py would shadow the ga package

import numpy as np  # noqa: E402

import ocp
from compare import library as lib
from compare.crossval import margins
from compare.settings import Study
from compare.workers import open_executor


def _sweep(lengths, durations, costs, workers, scheduler=None, settings=None):
    started = time.perf_counter()
    with open_executor(workers, scheduler) as executor:
        result = lib.sweep(lengths, durations, costs, executor=executor, settings=settings)
    return result, time.perf_counter() - started


def _same(a: lib.Library, b: lib.Library) -> bool:
    for cost in a.sweeps:
        pa, pb = a.sweeps[cost].points, b.sweeps[cost].points
        if pa.keys() != pb.keys():
            return False
        for key in pa:
            if pa[key].status != pb[key].status:
                return False
            if pa[key].solution is not None and not np.array_equal(pa[key].solution.w,
                                                                  pb[key].solution.w):
                return False
    return True


def _counts(library: lib.Library) -> str:
    return "; ".join(f"{cost}: {c['solved']} solved, {c['failed']} failed"
                     for cost, c in library.counts().items())


def _resolve(path: str, costs: tuple[str, ...]) -> int:
    """Re-solve every warm point of a saved library from its stored neighbour's solution, on
    the same mesh, with each set of Ipopt options (the warm re-solve of the sweep, repeated)."""
    import dataclasses

    from compare.library import load_library
    from ocp.collocation import transcription

    library = load_library(path)
    print(f"{path}: settings {library.settings}")
    variants = (("the library's own", dict(library.settings.ipopt_options)),
                ("Ipopt's defaults", {}), ("LIBRARY_IPOPT", dict(lib.LIBRARY_IPOPT)))
    for cost in costs:
        sweep = library.sweeps[cost]
        warm = [p for p in sweep.points.values() if p.source != (-1, -1) and p.warm is not None]
        for label, options in variants * 2:
            times, iterations = [], []
            for point in warm:
                source = sweep.points[point.source].warm
                problem = source.transcription
                if dict(problem.ipopt_options) != options:     # the same start on that NLP
                    problem = transcription(problem.mesh, problem.collocation.scheme,
                                            problem.collocation.degree, problem.friction,
                                            problem.constraint_points, options,
                                            problem.constraints)
                    source = dataclasses.replace(source, transcription=problem)
                again = ocp.solve(ocp.Problem(library.robot, point.warm.step, cost, periodic_vertical_velocity=library.settings.periodic), ocp.DirectCollocation(degree=library.settings.degree, ipopt_options=options or None, dense_repair=0), initial_guess=source)
                times.append(again.solve_time + again.build_time)
                iterations.append(again.iterations)
            print(f"  {cost:<14} {label:<18} median {1e3 * statistics.median(times):6.1f} ms, "
                  f"mean {1e3 * statistics.mean(times):6.1f} ms; iterations median "
                  f"{statistics.median(iterations):.1f}, mean {statistics.mean(iterations):.2f} "
                  f"({len(warm)} points)", flush=True)
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a 4 x 3 grid instead of 11 x 9")
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--no-serial", action="store_true",
                        help="skip the serial sweep (speed-ups then against 2 processes' own)")
    parser.add_argument("--no-consistent", action="store_true")
    parser.add_argument("--no-lookup", action="store_true")
    parser.add_argument("--cost", choices=("energy", "torque_change", "both"), default="both")
    parser.add_argument("--out", help="write the first sweep's library to this HDF5 file")
    parser.add_argument("--resolve", metavar="FILE",
                        help="only re-solve the warm points of a saved library (biped library "
                             "--out FILE) from their stored neighbours, with the library's Ipopt "
                             "options, Ipopt's defaults and compare.library.LIBRARY_IPOPT, twice")
    parser.add_argument("--consistent-grid", nargs=2, default=("0.06:0.08:3", "0.7:0.9:3"),
                        metavar=("LENGTHS", "DURATIONS"),
                        help="grid of part 5 (default 0.06:0.08:3 0.7:0.9:3)")
    parser.add_argument("--consistent-repair", type=int, default=2,
                        help="dense_repair of part 5 (default 2)")
    args = parser.parse_args()
    if args.resolve:
        return _resolve(args.resolve, costs=("energy", "torque_change") if args.cost == "both"
                        else (args.cost,))
    lengths = "0.05:0.09:4" if args.quick else "0.02:0.12:11"
    durations = "0.7:0.9:3" if args.quick else "0.4:1.2:9"
    costs = ("energy", "torque_change") if args.cost == "both" else (args.cost,)
    print(f"grid lengths {lengths} m x durations {durations} s, costs {costs}, paper preset "
          f"(shared 2-core machine: wall times are upper bounds)")

    print("\n1. sweep wall time")
    runs = {}
    for label, workers, scheduler in (("1 worker (serial)", 1, None), ("2 processes", 2, None),
                                      ("Dask LocalCluster, 2", 2, "local")):
        if (scheduler and args.no_dask) or (workers == 1 and args.no_serial):
            continue
        result, wall = _sweep(lengths, durations, costs, workers, scheduler)
        runs[label] = (result, wall)
        print(f"  {label:<22} {wall:7.1f} s   {_counts(result)}", flush=True)
    first = next(iter(runs))
    serial, serial_wall = runs[first]
    if args.out:
        from compare.library import save_library

        print(f"  wrote {save_library(args.out, serial, command=' '.join(sys.argv))}")
    for label, (result, wall) in runs.items():
        print(f"  {label:<22} speed-up {serial_wall / wall:4.2f} against {first}, same library: "
              f"{_same(serial, result)}")
    if first != "1 worker (serial)":   # the serial time per point from the workers' own times
        serial_wall = sum(p.wall_time for s in serial.sweeps.values() for p in s.points.values())
        print(f"  (no serial run: the jobs' own wall times add up to {serial_wall:.1f} s, used "
              f"below as the serial time)")

    print("\n2. warm re-solve (on the library's mesh, from a solved neighbour) vs the cold seed")
    total_points = 0
    for cost, sweep in serial.sweeps.items():
        warm = [p for p in sweep.points.values() if p.source != (-1, -1) and p.warm is not None]
        seed = next(p for p in sweep.points.values() if p.source == (-1, -1) and p.attempts)
        times = [p.warm.solve_time + p.warm.build_time for p in warm]
        iterations = [p.warm.iterations for p in warm]
        jobs = [p.wall_time for p in sweep.points.values()]
        repaired = sum(p.solution is not p.warm for p in sweep.points.values())
        rounds = [len(p.solution.stages) - len(p.warm.stages) for p in sweep.points.values()
                  if p.solution is not None and p.solution is not p.warm]
        total_points += len(sweep.points)
        print(f"  {cost:<14} warm: median {1e3 * statistics.median(times):6.1f} ms "
              f"(Ipopt {1e3 * statistics.median([p.warm.solve_time for p in warm]):.1f} ms), "
              f"median {statistics.median(iterations):.0f} iterations over {len(warm)} points; "
              f"cold seed {seed.warm.solve_time + seed.warm.build_time:.2f} s, "
              f"{seed.warm.iterations} iterations")
        print(f"  {'':<14} whole job per point (warm solve + dense repair): median "
              f"{statistics.median(jobs):.3f} s, mean {statistics.mean(jobs):.3f} s; "
              f"{repaired} points needed the repair"
              + (f" ({serial.settings.repair}, rounds median {statistics.median(rounds):.0f}, "
                 f"max {max(rounds)})" if rounds else ""))
    from compare.library.store import library_image

    for label in ("first (samples every optimum)", "later (copies each point's groups)"):
        started = time.perf_counter()
        image = library_image(serial, None)
        print(f"  checkpoint image of {total_points} points, {label}: "
              f"{time.perf_counter() - started:.2f} s, {len(image) / 1e6:.1f} MB")

    print("\n3. lookup on held-out points (cell centres)")
    for cost in ({} if args.no_lookup else serial.sweeps):
        l_mid = (serial.lengths[:-1] + serial.lengths[1:]) / 2
        t_mid = (serial.durations[:-1] + serial.durations[1:]) / 2
        print(f"  {cost}: {'L [m]':>7} {'T [s]':>6} {'call [us]':>9} {'J lookup':>10} "
              f"{'J polish':>10} {'gap':>8} {'J cold':>10} {'vs cold':>8} {'max g':>9} "
              f"{'worst g':>13} {'ZMP mrg mm':>10} {'bc err':>8} polish / cold")
        gaps, calls, feasible, rows = [], [], 0, 0
        centres, holes = [], 0
        for length in l_mid:
            for duration in t_mid:
                try:
                    serial.trajectory(length, duration, cost)
                    centres.append((length, duration))
                except ValueError:       # a corner of the cell failed
                    holes += 1
        print(f"    {holes} of {l_mid.size * t_mid.size} cells have a failed corner (no lookup)")
        chosen = [centres[k] for k in
                  np.unique(np.linspace(0, len(centres) - 1, min(24, len(centres))).astype(int))]
        for length, duration in chosen:
            started = time.perf_counter()
            repeats = 200
            for _ in range(repeats):
                found = serial.trajectory(length, duration, cost)
            call = (time.perf_counter() - started) / repeats
            energy, torque_change = ocp.accuracy.independent_quadrature(found, 20001)
            j_lookup = energy if cost == "energy" else torque_change
            fresh = ocp.solve(ocp.Problem(serial.robot, ocp.Step(length, duration), cost))
            j_fresh = getattr(fresh, cost)
            polished = ocp.solve(ocp.Problem(serial.robot, ocp.Step(length, duration), cost), ocp.DirectCollocation(continuation=[serial.robot.friction_smoothing]), initial_guess=found)
            j_polished = getattr(polished, cost)
            t = np.linspace(0.0, duration, 20001)
            state, jerk = found.states_at(t)
            values = ocp.model.for_robot(serial.robot).evaluate(state, jerk, serial.robot)
            worst = float(values["constraints"].max())
            margin = margins(found.sample(2001), serial.robot)["zmp_margin"]
            bc = max(abs(state[0, 0] + length / 2), abs(state[0, -1] - length / 2),
                     abs(state[2, 0] - state[2, -1]), abs(state[1, 0] - state[1, -1]))
            gap = j_lookup / j_polished - 1
            gaps.append(gap)
            calls.append(call)
            rows += 1
            feasible += worst <= 1e-6
            which = ocp.CONSTRAINTS[int(np.argmax(values["constraints"].max(axis=1)))]
            print(f"    {length:7.3f} {duration:6.3f} {1e6 * call:9.1f} {j_lookup:10.5g} "
                  f"{j_polished:10.5g} {100 * gap:7.2f}% {j_fresh:10.5g} "
                  f"{100 * (j_lookup / j_fresh - 1):7.1f}% {worst:9.2g} {which:>13} "
                  f"{1e3 * margin:10.2f} {bc:8.1e} "
                  f"{'ok' if polished.success else 'FAILED'} / "
                  f"{'ok' if fresh.success else 'FAILED'}", flush=True)
        if rows:
            print(f"  {cost}: {rows} points, lookup median {1e6 * statistics.median(calls):.0f} "
                  f"us per call, gap median {100 * statistics.median(gaps):.2f} %, range "
                  f"{100 * min(gaps):.2f} .. {100 * max(gaps):.2f} %, {feasible}/{rows} with every "
                  f"path constraint <= 1e-6 on 20001 samples")

    print("\n4. scaling")
    points = sum(len(s.points) for s in serial.sweeps.values())
    per_point = serial_wall / points
    fine = 101 * 81 * 2
    print(f"  measured {per_point:.3f} s per point serially ({points} points in "
          f"{serial_wall:.1f} s); 101 x 81 x 2 = {fine} points: {fine * per_point / 3600:.2f} h "
          f"serially")
    for label, (_, wall) in runs.items():
        if label.startswith("1 "):
            continue
        speedup = serial_wall / wall
        if speedup <= 0:
            continue
        print(f"  {label}: measured speed-up {speedup:.2f} on 2 workers -> "
              f"{fine * per_point / speedup / 3600:.2f} h; with n workers of this speed and the "
              f"same efficiency ({speedup / 2:.0%}), {fine * per_point / 3600:.2f} h / "
              f"({speedup / 2:.2f} n)")

    if not args.no_consistent:
        grid = args.consistent_grid
        print(f"\n5. consistent preset (exact friction), minimum CE, grid {grid[0]} m x {grid[1]} "
              f"s, dense_repair {args.consistent_repair}, 1 worker")
        settings = lib.Settings.of(Study.preset("consistent"),
                                   dense_repair=args.consistent_repair)
        result, wall = _sweep(*grid, ("energy",), 1, settings=settings)
        sweep = result.sweeps["energy"]
        jobs = [p.wall_time for p in sweep.points.values()]
        warm = [p.wall_time for p in sweep.points.values() if p.source != (-1, -1)]
        print(f"  {wall:.1f} s for {len(jobs)} points ({_counts(result)}); per point median "
              f"{statistics.median(jobs):.2f} s, max {max(jobs):.2f} s; the warm points' median "
              f"{statistics.median(warm):.2f} s (a converged exact neighbour is re-solved on its "
              f"own NLP)")
        print("  J_CE:\n" + np.array2string(sweep.metric("energy"), precision=5))
    return 0


if __name__ == "__main__":
    sys.exit(main())
