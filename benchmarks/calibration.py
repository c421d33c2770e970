"""Cost of the calibration study: one evaluation, and a small study on 1 and on N workers.

    PYTHONPATH=. python benchmarks/calibration.py [--budget 8] [--workers 2] [--scheduler local]

Prints the wall time of one evaluation (the GA runs of the comparison for every seed of
``[study] seeds``, with the paper preset's values), then of a study of ``--budget``
evaluations serially and through ``open_executor(--workers, --scheduler)``, and their ratio.
The two studies must give the same distances (checked). On a shared machine the times are
upper bounds.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

# benchmarks/ga.py would shadow the ga package: drop this folder from the import path
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from compare.calibration import calibrate, evaluate_set, load_unknowns  # noqa: E402
from compare.settings import Study  # noqa: E402
from compare.workers import open_executor  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", default=None)
    args = parser.parse_args()

    unknowns = load_unknowns()
    seeds = tuple(unknowns.study["seeds"])
    study = Study.preset("paper")
    heights = study.comparison.heights
    values = {"pinion_radius": 0.04, "friction_smoothing": 1e-3, "friction": "paper",
              "friction_sign": "smooth", "y0_max": 0.25, "xd0_max": 6.0, "k_halfwidth": 0.4,
              "penalty": 1000.0, "population": 80}
    began = time.perf_counter()
    raw = evaluate_set(study, values, seeds, heights,
                       torque_change_cells=unknowns.torque_change_cells)
    one = time.perf_counter() - began
    runs = raw["energy"].size
    print(f"one evaluation (preset values, seeds {list(seeds)}, {runs} GA runs): {one:.2f} s "
          f"({one / runs:.3f} s per GA run)")

    began = time.perf_counter()
    serial = calibrate(args.budget)
    t_serial = time.perf_counter() - began
    with open_executor(args.workers, args.scheduler) as executor:
        began = time.perf_counter()
        wide = calibrate(args.budget, executor=executor)
        t_wide = time.perf_counter() - began
    assert np.array_equal(serial.distance, wide.distance), "the executor changed the result"
    where = args.scheduler or "local pool"
    print(f"study of {args.budget} evaluations: 1 worker {t_serial:.1f} s "
          f"({t_serial / args.budget:.2f} s each); {args.workers} workers ({where}) "
          f"{t_wide:.1f} s; speed-up {t_serial / t_wide:.2f}x; same distances: yes")


if __name__ == "__main__":
    main()
