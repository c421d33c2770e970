"""Seeded runs under several OpenBLAS kernels: are they the same bit for bit?

numpy picks an OpenBLAS kernel for the CPU it runs on; ``OPENBLAS_CORETYPE`` forces one, so one
machine can stand in for several CPUs. This script runs the same seeded GA runs (and, with
``--ipopt``, one collocation solve) in a fresh process per kernel and prints, per kernel, the
exact values (``repr``) and a SHA-256 of the final populations. A line ``identical`` means every
kernel gave the same bits.

Run from the repository root (a one-off check, never part of the tests or CI)::

    python benchmarks/determinism.py
    python benchmarks/determinism.py --kernels Sandybridge Haswell Zen Prescott --ipopt

A kernel the CPU cannot run (``SkylakeX`` without AVX-512) crashes its process; it is reported
and left out.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KERNELS = ("Sandybridge", "Haswell", "Zen", "Prescott")
RUNS = (("paper", "energy", 0), ("paper", "torque_change", 1), ("consistent", "energy", 0),
        ("consistent", "torque_change", 0))

CHILD = r"""
import hashlib, json, sys
import numpy as np
import ga, ocp
runs, ipopt = json.loads(sys.argv[1]), sys.argv[2] == "1"
out = {}
for preset, cost, seed in runs:
    result = ga.optimize(ocp.Problem.preset(preset, cost=cost), ga.GASettings.preset(preset),
                         seed=seed)
    digest = hashlib.sha256(np.ascontiguousarray(result.population).tobytes()
                            + np.ascontiguousarray(result.population_costs).tobytes())
    out[f"ga {preset} {cost} seed {seed}"] = [repr(result.value), repr(result.energy),
                                              digest.hexdigest()[:16]]
if ipopt:
    solution = ocp.solve(ocp.Problem.paper(height=0.125))
    out["ocp.solve paper energy 0.125 m"] = [repr(solution.energy), repr(float(solution.w[7])), str(solution.success)]
print(json.dumps(out))
"""


def run_kernel(kernel: str, ipopt: bool) -> dict[str, list[str]] | str:
    """The child's values under one ``OPENBLAS_CORETYPE``, or the reason it gave none."""
    environment = dict(os.environ, OPENBLAS_CORETYPE=kernel)
    completed = subprocess.run([sys.executable, "-c", CHILD, json.dumps(RUNS), str(int(ipopt))],
                               cwd=ROOT, env=environment, capture_output=True, text=True)
    if completed.returncode != 0:
        return f"exit {completed.returncode}: {completed.stderr.strip().splitlines()[-1:]}"
    return json.loads(completed.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kernels", nargs="+", default=list(KERNELS))
    parser.add_argument("--ipopt", action="store_true", help="also one Ipopt solve")
    arguments = parser.parse_args()
    results = {}
    for kernel in arguments.kernels:
        results[kernel] = run_kernel(kernel, arguments.ipopt)
        if isinstance(results[kernel], str):
            print(f"{kernel:12s} left out: {results[kernel]}")
    ran = {k: v for k, v in results.items() if not isinstance(v, str)}
    if not ran:
        raise SystemExit("no kernel ran")
    names = next(iter(ran.values())).keys()
    for name in names:
        print(name)
        values = {kernel: tuple(result[name]) for kernel, result in ran.items()}
        for kernel, value in values.items():
            print(f"  {kernel:12s} {'  '.join(value)}")
        print("  identical" if len(set(values.values())) == 1 else "  DIFFERENT")
    print(f"{len(ran)} kernels ran; numpy {_version('numpy')}, casadi {_version('casadi')}")


def _version(name: str) -> str:
    from importlib.metadata import version
    return version(name)


if __name__ == "__main__":
    main()
