"""Two results files of ``biped reproduce`` agree run for run: J to a relative tolerance, the same
success flags, the same tables.

Usage::

    python benchmarks/same_results.py BEFORE.h5 AFTER.h5 [--rtol 1e-6]

Compares every run (both problems: the paper's and the consistent one), the cross-validations'
values, the comparison's reductions, the refined rows and the sensitivity study's reductions;
prints each quantity that differs beyond ``rtol`` and a last line ``same`` or ``N differences``.
Exit status 0 when they agree.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)   # this folder's ga.py would shadow the ga package

import numpy as np  # noqa: E402

import compare  # noqa: E402


def _numbers(prefix: str, value: Any) -> dict[str, Any]:
    """The numbers and flags of a result, flattened by dotted name (arrays and nested
    dataclasses included; trajectories, timings and solver internals left out)."""
    skip = {"wall_time", "solve_time", "build_time", "w", "lam_w", "lam_g", "transcription",
            "population", "population_costs", "history", "stages", "iterations", "evaluations",
            "interval_error", "local_optima", "robot", "step", "bounds", "terms"}
    found: dict[str, Any] = {}
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            if f.name not in skip:
                found.update(_numbers(f"{prefix}.{f.name}", getattr(value, f.name)))
    elif isinstance(value, dict):
        for key, item in value.items():
            found.update(_numbers(f"{prefix}[{key!r}]", item))
    elif isinstance(value, (bool, np.bool_, str)) or value is None:
        found[prefix] = value
    elif isinstance(value, (int, float, np.floating, np.integer)):
        found[prefix] = float(value)
    elif isinstance(value, (np.ndarray, list, tuple)):
        array = np.asarray(value, dtype=object)
        if array.dtype != object or all(isinstance(v, (int, float)) for v in array.ravel()):
            found[prefix] = np.asarray(value, dtype=float)
    return found


def _of(results: Any) -> dict[str, Any]:
    found: dict[str, Any] = {}
    for part in ("runs", "comparison", "crossval", "refined", "sensitivity"):
        found.update(_numbers(part, getattr(results, part)))
    if results.consistent is not None:
        for part in ("runs", "comparison", "crossval", "refined"):
            found.update(_numbers(f"consistent.{part}", getattr(results.consistent, part)))
    return found


def _differs(a: Any, b: Any, rtol: float) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return a.shape != b.shape or not np.allclose(a, b, rtol=rtol, atol=rtol * 1e-3,
                                                     equal_nan=True)
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return False
        return not math.isclose(a, b, rel_tol=rtol, abs_tol=rtol * 1e-3)
    return a != b


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--rtol", type=float, default=1e-6)
    args = parser.parse_args()
    before, after = _of(compare.load(args.before)), _of(compare.load(args.after))
    differences = 0
    for name in sorted(set(before) | set(after)):
        if name not in before or name not in after:
            print(f"only in {'after' if name not in before else 'before'}: {name}")
            differences += 1
        elif _differs(before[name], after[name], args.rtol):
            print(f"{name}: {before[name]!r} -> {after[name]!r}")
            differences += 1
    print(f"compared {len(set(before) & set(after))} quantities: "
          + ("same" if not differences else f"{differences} differences"))
    return 0 if not differences else 1


if __name__ == "__main__":
    sys.exit(main())
