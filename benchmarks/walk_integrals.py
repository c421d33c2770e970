"""Every reported J of a results file against the integral of its own walk.

Run: ``python benchmarks/walk_integrals.py results.h5`` from a checkout with ``PYTHONPATH=.``
(or after ``pip install .``), on a file of ``biped reproduce``.

For each run (both problems, collocation and GA) it prints the reported ``J_CE`` and ``J_TC``,
the integrals of the walk's own trajectory (``ocp.integrals.walk_integrals``: Gauss-Legendre,
64 points on each mesh interval of a collocation solution, whose exact-friction switches are
mesh nodes, or on 400 equal pieces of a GA walk; each walk with its own friction law) and
the relative gap ``reported / integral − 1``; a gap above ``INTEGRAL_TOLERANCE`` (1e-4) is
marked ``<``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)          # benchmarks/ga.py must not shadow the ga package

import compare  # noqa: E402
from ocp.integrals import INTEGRAL_TOLERANCE, walk_integrals  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", help="a results file of biped reproduce")
    args = parser.parse_args()
    results = compare.load(args.file)
    parts = [("the paper's problem", results.runs)]
    if results.consistent is not None:
        parts.append(("the physically consistent problem", results.consistent.runs))
    for title, runs in parts:
        print(f"\n{title}")
        print(f"{'run':<26} {'J_CE':>10} {'integral':>10} {'gap':>10}   "
              f"{'J_TC':>10} {'integral':>10} {'gap':>10}")
        for key in sorted(runs):
            walk = runs[key]
            energy, torque_change = walk_integrals(walk)
            cells = []
            for reported, integral in ((walk.energy, energy),
                                       (walk.torque_change, torque_change)):
                gap = reported / integral - 1
                mark = "<" if abs(gap) > INTEGRAL_TOLERANCE else " "
                cells.append(f"{reported:10.6g} {integral:10.6g} {gap:+10.2e}{mark}")
            print(f"{key[0] + '/' + key[1]:<26} " + "  ".join(cells))


if __name__ == "__main__":
    main()
