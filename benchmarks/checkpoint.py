"""What one checkpoint of a gait library costs against the points already stored.

Run: ``python benchmarks/checkpoint.py [--points 100 1000 10000]`` from a checkout with
``PYTHONPATH=.`` (or after ``pip install .``).

A sweep writes its whole file at its first checkpoint and at its end
(``compare.library.save_library``: every point's groups, kept as in-memory HDF5 images and
copied, then the checksum of the file and an atomic rename); the checkpoints between append
the points finished since to the file's journal (``compare.library.store.append_journal``).
Here a library of ``P`` solved points (the paper's minimum TC at one step, its ``Point`` copied
into every cell of a square-ish grid, each copy its own object so that each has its own image as
in a sweep) is saved twice into a temporary folder (the first save builds the images, the
second is the cost of a whole write), then one more point is appended to its journal (a
checkpoint's cost now). It prints the times and the file's size.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)   # this folder's ga.py would shadow the ga package

import compare.library as library  # noqa: E402
from compare.library.store import append_journal  # noqa: E402


def grid(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Lengths and durations of a grid of at least ``points`` cells, as square as it can be."""
    rows = int(math.sqrt(points))
    columns = math.ceil(points / rows)
    return np.linspace(0.02, 0.12, rows), np.linspace(0.4, 1.2, columns)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, nargs="+", default=[100, 1000, 10000])
    args = parser.parse_args()
    print(f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    seed = library.sweep((0.06, 0.07, 2), (0.7, 0.8, 2), ("torque_change",), progress=False)
    point = next(iter(seed.sweeps["torque_change"].points.values()))
    print(f"{'points':>7} {'first save s':>12} {'whole write s':>13} {'journal s':>9} {'MB':>7}")
    for count in args.points:
        lengths, durations = grid(count)
        cells = [(i, j) for i in range(lengths.size) for j in range(durations.size)][:count]
        points = {cell: dataclasses.replace(point) for cell in cells}
        sweep = library.Sweep("torque_change", lengths, durations, points)
        big = dataclasses.replace(seed, lengths=lengths, durations=durations,
                                  sweeps={"torque_change": sweep})
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "library.h5"
            started = time.perf_counter()
            library.save_library(path, big)
            first = time.perf_counter() - started
            started = time.perf_counter()
            library.save_library(path, big)
            again = time.perf_counter() - started
            size = path.stat().st_size / 1e6
            started = time.perf_counter()
            append_journal(path, big, {"torque_change": {cells[-1]: dataclasses.replace(point)}})
            journal = time.perf_counter() - started
        print(f"{count:7d} {first:12.2f} {again:13.2f} {journal:9.3f} {size:7.1f}")


if __name__ == "__main__":
    main()
