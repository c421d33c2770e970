"""Where the time of a job goes: build, Ipopt, GA, refinement, I/O, figures, as a table.

Each measured function is wrapped for the run; its time is *exclusive* (minus the time of the
measured functions it calls), so the rows add up to the job's wall time. Work that runs in
other processes (the sensitivity study, the refined rows of the consistent table, the consistent
part beside the paper's) is a row of the wall time this process waits for it; ``--workers 1``
runs everything in this process, for the split of all of it.

    python benchmarks/profile.py                      # biped reproduce, without figures' folder
    python benchmarks/profile.py --workers 1          # the same, all in this process
    python benchmarks/profile.py --job library        # a 3 x 3 paper library, both costs
    python benchmarks/profile.py --job consistent     # biped solve --consistent (minimum CE)
    python benchmarks/profile.py --job reproduce --no-consistent --no-sensitivity

Run it alone on the machine for figures to compare; it prints the machine's load beside them.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MPLBACKEND", "Agg")

ROWS = [  # (module, function, row): the innermost measured call owns its time
    ("ocp.ipopt", "build", "NLP build (casadi.nlpsol: Ipopt setup, derivative graphs)"),
    ("ocp.ipopt", "run", "Ipopt iterations (ocp.ipopt.run)"),
    ("ocp.solver", "solve", "ocp.solve besides build and Ipopt (transcription, dense check, repairs)"),
    ("ga.kernel", "kernel", "GA kernel graph (ga.kernel.kernel)"),
    ("ga.compiled", "_compile", "GA kernel C compile (gcc)"),
    ("ga.api", "optimize", "GA runs besides the kernel (ga.optimize)"),
    ("ga.cmaes", "optimize_cmaes", "CMA-ES runs (ga.optimize_cmaes)"),
    ("ga.gene_refinement", "refine_genes", "GA refinement besides its NLP (ga.refine_genes)"),
    ("compare.crossval", "crossvalidate", "cross-validation besides its solves"),
    ("compare.reproduction", "sensitivity", "sensitivity study (worker processes, wall)"),
    ("compare.reproduction", "refined_comparison",
     "refined GA rows (worker processes, the wait after the cross-validation)"),
    ("compare.workers", "Beside.result", "consistent part (the process beside, its wait)"),
    ("compare.store", "save", "results file (compare.save)"),
    ("compare.library.store", "save_library", "library file (checkpoints and the end)"),
    ("compare.figures", "make_figures", "figures (compare.figures.make_figures)"),
]


class Ledger:
    """Exclusive time and calls per row; a stack of the open measured calls."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.iterations = 0
        self._stack: list[list[float]] = []          # [start, time of measured children]

    def wrap(self, row: str, function: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(function)
        def measured(*args: Any, **kwargs: Any) -> Any:
            self._stack.append([time.perf_counter(), 0.0])
            try:
                result = function(*args, **kwargs)
            finally:
                start, children = self._stack.pop()
                spent = time.perf_counter() - start
                self.seconds[row] += spent - children
                self.calls[row] += 1
                if self._stack:
                    self._stack[-1][1] += spent
            if row.startswith("Ipopt"):
                self.iterations += int(result[1].get("iter_count", 0))
            return result
        return measured


def install(ledger: Ledger) -> None:
    """Wrap every function of :data:`ROWS` where the code looks it up (module attributes), and
    the names other modules imported from it."""
    for module_name, name, row in ROWS:
        module = importlib.import_module(module_name)
        if "." in name:                                   # a method: wrapped on its class
            owner, method = name.split(".")
            setattr(getattr(module, owner), method,
                    ledger.wrap(row, getattr(getattr(module, owner), method)))
            continue
        original = getattr(module, name)
        wrapped = ledger.wrap(row, original)
        for other in list(sys.modules.values()):
            if getattr(other, "__name__", "").split(".")[0] in {"ocp", "ga", "compare"} \
                    and getattr(other, name, None) is original:
                setattr(other, name, wrapped)


def run_job(job: str, args: argparse.Namespace, folder: Path) -> None:
    import compare
    import ocp

    if job == "reproduce":
        import compare.figures

        import os

        from compare.workers import open_executor

        consistent = compare.Study.preset("consistent") if args.consistent else None
        with open_executor(args.workers or os.cpu_count() or 1) as executor:
            everything = compare.reproduce(with_sensitivity=args.sensitivity,
                                           consistent=consistent, executor=executor)
        compare.save(folder / "results.h5", everything)
        compare.figures.make_figures(everything, folder / "figures")
    elif job == "library":
        import compare.library

        compare.library.sweep(np.linspace(0.06, 0.08, 3), np.linspace(0.7, 0.9, 3),
                              ("energy", "torque_change"),
                              out=folder / "library.h5")
    elif job == "consistent":
        from ocp.parameters import problem_settings

        robot, step = ocp.Robot.preset("consistent"), ocp.Step.preset("consistent")
        problem = problem_settings("consistent")
        solution = ocp.solve(ocp.Problem(robot, step, "energy", periodic_vertical_velocity=problem["periodic_vertical_velocity"], friction_sign=problem["friction_sign"]))
        compare.save(folder / "consistent.h5", solution)
    else:
        raise SystemExit(f"unknown job {job!r}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--job", choices=["reproduce", "library", "consistent"],
                        default="reproduce")
    parser.add_argument("--no-sensitivity", dest="sensitivity", action="store_false")
    parser.add_argument("--no-consistent", dest="consistent", action="store_false")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes of reproduce (default one per core; 1: all here)")
    args = parser.parse_args()
    import compare.figures  # noqa: F401  (imported before install: its names get wrapped)
    import compare.library  # noqa: F401
    import ga  # noqa: F401
    import ocp  # noqa: F401

    ledger = Ledger()
    install(ledger)
    load = os.getloadavg()[0]
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        run_job(args.job, args, Path(folder))
    wall = time.perf_counter() - started
    rest = wall - sum(ledger.seconds.values())
    print(f"job {args.job}: {wall:.1f} s wall (load {load:.2f} at the start, "
          f"{os.getloadavg()[0]:.2f} at the end), {os.cpu_count()} CPUs; "
          f"{ledger.iterations} Ipopt iterations in this process")
    print(f"{'part':<74} {'calls':>6} {'seconds':>9} {'share':>7}")
    for row, seconds in sorted(ledger.seconds.items(), key=lambda item: -item[1]):
        print(f"{row:<74} {ledger.calls[row]:>6} {seconds:>9.2f} {seconds / wall:>7.1%}")
    print(f"{'everything else (the comparison logic, sampling, imports)':<74} {'':>6} "
          f"{rest:>9.2f} {rest / wall:>7.1%}")


if __name__ == "__main__":
    main()
