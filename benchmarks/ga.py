"""Benchmark of the paper's GA: wall time, fitness throughput, spread over seeds, refinement, and
the peers (pymoo's GA, CMA-ES) at equal evaluations on the same fitness.

Run from the repository root::

    python benchmarks/ga.py                    # everything
    python benchmarks/ga.py --site DIR         # DIR holds pymoo (a benchmark-only dependency:
                                               # pip install --target DIR pymoo)
    python benchmarks/ga.py --no-refine --seeds 10

Prints plain text; nothing is written (the compile-time figure compiles into a temporary cache).
The machine may be shared: wall times are upper bounds.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ga  # noqa: E402
import ocp  # noqa: E402
from ga import compiled as compilation  # noqa: E402
from ga.kernel import kernel  # noqa: E402

PAPER_RANGES = ga.GASettings.preset("paper").gene_ranges
"""The paper's ``[genes]``."""



def paper_run_time(step: ocp.Step, robot: ocp.Robot, repeats: int) -> None:
    started = time.perf_counter()
    first = ga.optimize(ocp.Problem(robot, step, "energy"), seed=0)
    cold = time.perf_counter() - started
    times, processor = [], []
    for _ in range(repeats):
        cpu = time.process_time()
        times.append(ga.optimize(ocp.Problem(robot, step, "energy"), seed=0).wall_time)
        processor.append(time.process_time() - cpu)
    print(f"paper run (80 x 50, CE, seed 0): first in this process {cold:.3f} s (kernel built, "
          f"compiled library loaded), then median {statistics.median(times):.3f} s wall over "
          f"{repeats} (min {min(times):.3f}), median {statistics.median(processor):.3f} s CPU of "
          f"this process (ga.optimize whole, dense check included); {first.evaluations} "
          f"evaluations; J_CE = {first.energy:.5f}")


def compile_time(robot: ocp.Robot) -> None:
    """Compile the paper's kernel into an empty temporary cache, then load it from there."""
    function = kernel(robot.friction, False, False, 10, 64)
    if compilation.compiler() is None:
        print("compile: no C compiler found: the fitness runs in CasADi's VM")
        return
    saved = os.environ.get(compilation.CACHE_VARIABLE)
    with tempfile.TemporaryDirectory() as directory:
        os.environ[compilation.CACHE_VARIABLE] = directory
        try:
            started = time.perf_counter()
            compiled = compilation.compiled(function)
            cold = time.perf_counter() - started
            compilation._load.cache_clear()
            started = time.perf_counter()
            compilation.compiled(function)
            warm = time.perf_counter() - started
        finally:
            if saved is None:
                del os.environ[compilation.CACHE_VARIABLE]
            else:
                os.environ[compilation.CACHE_VARIABLE] = saved
            compilation._load.cache_clear()
    _, code = compilation.library_path(function, Path(tempfile.gettempdir()),
                                       compilation.compiler())
    print(f"compile of the paper's kernel ({len(code):,} bytes of C, "
          f"{' '.join(compilation.FLAGS)}): {cold:.2f} s cold cache, {warm:.3f} s from the cache "
          f"(C generation, hash, load); {'compiled' if compiled.is_a('External') else 'VM'}")


def throughput(step: ocp.Step, robot: ocp.Robot, size: int) -> None:
    bounds = ga.GeneBounds.from_ranges(PAPER_RANGES, step)
    genes = bounds.lower + np.random.default_rng(0).random((size, 8)) * (bounds.upper - bounds.lower)
    config = ocp.parameters.load_preset()["ga"]
    fitness = ga.fitness.Fitness.from_config(step, robot, "energy", config)
    points = fitness.grid(ga.genes.polynomials(genes[:1], step))[0].shape[1]
    rates = {}
    for label, compile_ in (("compiled", True), ("CasADi VM", False)):
        for batch in (size, 20):
            fitness.evaluate(genes[:batch], compile_)                   # build and map once
            started = time.perf_counter()
            for begin in range(0, size, batch):
                fitness.evaluate(genes[begin:begin + batch], compile_)
            elapsed = time.perf_counter() - started
            rates[label, batch] = size / elapsed
    print(f"fitness throughput ({points} quadrature points per individual), individuals/s:")
    for label in ("compiled", "CasADi VM"):
        print(f"  {label:<10} one batch of {size:,}: {rates[label, size]:>9,.0f}   batches of 20 "
              f"(a GA generation's size): {rates[label, 20]:>9,.0f}")
    print(f"  compiled / VM: {rates['compiled', size] / rates['CasADi VM', size]:.1f}x "
          f"(one batch), {rates['compiled', 20] / rates['CasADi VM', 20]:.1f}x (batches of 20)")


def seeds(step: ocp.Step, robot: ocp.Robot, count: int, refine: bool) -> None:
    rows = []
    print(f"{'seed':>4} {'best J_CE':>10} {'gen<=1%':>7} {'evals':>5} {'max|zmp| mm':>11} "
          f"{'success':>7}" + (f" {'refined J':>10} {'GA above':>8} {'Ipopt status':>27} "
                               f"{'time s':>6}" if refine else ""))
    settings = ga.GASettings.preset("paper")
    for seed in range(count):
        result = ga.optimize(ocp.Problem(robot, step, "energy"), settings, seed=seed)
        zmp = np.max(np.abs(result.sample(2001)["zmp"])) * 1e3
        line = (f"{seed:>4} {result.energy:>10.5f} {result.converged_generation():>7} "
                f"{result.evaluations:>5} {zmp:>11.2f} {str(result.success):>7}")
        row = [result.energy, result.converged_generation()]
        if refine:
            local = ga.refine_genes(result, settings)
            line += (f" {local.objective:>10.5f} {result.energy / local.objective - 1:>8.1%} "
                     f"{local.status:>27} {local.solve_time:>6.1f}")
            row.append(local.objective)
        print(line)
        rows.append(row)
    values = np.array(rows)
    best = values[:, 0]
    print(f"best J_CE over {count} seeds: min {best.min():.5f}, max {best.max():.5f}, "
          f"mean {best.mean():.5f}, std {best.std(ddof=1):.5f} "
          f"(spread (max-min)/min = {(best.max() - best.min()) / best.min():.1%}); "
          f"within 1 % of final by generation: median {int(np.median(values[:, 1]))}, "
          f"max {int(values[:, 1].max())}")
    if refine:
        print(f"refined J_CE: min {values[:, 2].min():.5f}, max {values[:, 2].max():.5f}; "
              f"GA best above its refined local optimum by "
              f"{np.median(best / values[:, 2] - 1):.1%} (median)")


def _pymoo(step: ocp.Step, robot: ocp.Robot):
    """A function ``(seed, evaluations) -> (best cost, wall s)`` running pymoo's GA, or None."""
    try:
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.problem import Problem as PymooProblem
        from pymoo.optimize import minimize
    except ImportError:
        return None, None
    import pymoo

    config = ocp.parameters.load_preset()["ga"]
    bounds = ga.GeneBounds.from_ranges(PAPER_RANGES, step)
    problem = ga.problem.Problem(bounds, ga.fitness.Fitness.from_config(step, robot, "energy", config))

    class Biped(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=8, n_obj=1, xl=bounds.lower, xu=bounds.upper)

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = problem.costs(x)

    def run(seed: int, evaluations: int) -> tuple[float, float]:
        started = time.perf_counter()
        result = minimize(Biped(), GA(pop_size=int(config["population"]),
                                      eliminate_duplicates=True),
                          ("n_evals", evaluations), seed=seed, verbose=False)
        return float(result.F[0]), time.perf_counter() - started

    return run, pymoo.__version__


def peers(step: ocp.Step, robot: ocp.Robot, count: int) -> None:
    """Ours, pymoo's GA and CMA-ES at the GA run's evaluations, one process after another."""
    import cma

    pymoo_run, pymoo_version = _pymoo(step, robot)
    rows: dict[str, list[tuple[float, float]]] = {"ours": [], "pymoo": [], "cmaes": []}
    budgets = []
    for seed in range(count):
        mine = ga.optimize(ocp.Problem(robot, step, "energy"), seed=seed)
        budgets.append(mine.evaluations)
        rows["ours"].append((mine.value, mine.wall_time))
        if pymoo_run is not None:
            rows["pymoo"].append(pymoo_run(seed, mine.evaluations))
        peer = ga.optimize_cmaes(ocp.Problem(robot, step, "energy"), evaluations=mine.evaluations, seed=seed, population=16)
        rows["cmaes"].append((peer.value, peer.wall_time))
    names = {"ours": "ours (the paper's GA)",
             "pymoo": f"pymoo {pymoo_version} GA (defaults, pop 80)",
             "cmaes": f"CMA-ES (pycma {cma.__version__}, popsize 16)"}
    unit = statistics.median(w for _, w in rows["pymoo"]) if rows["pymoo"] else None
    print(f"peers on the same fitness (penalty included), {count} seeds, each at the GA run's "
          f"evaluations (median {int(statistics.median(budgets))}, "
          f"{min(budgets)}-{max(budgets)}), one run after another:")
    print(f"  {'optimizer':<38} {'median best J_CE':>16} {'min':>8} {'max':>8} "
          f"{'median wall s':>13} {'wall / pymoo':>12}")
    for key, name in names.items():
        if not rows[key]:
            print(f"  {name:<38} not installed (pip install --target DIR pymoo; --site DIR)")
            continue
        values = [v for v, _ in rows[key]]
        wall = statistics.median(w for _, w in rows[key])
        ratio = f"{wall / unit:.2f}" if unit else "-"
        print(f"  {name:<38} {statistics.median(values):>16.4f} {min(values):>8.4f} "
              f"{max(values):>8.4f} {wall:>13.3f} {ratio:>12}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--population", type=int, default=10_000)
    parser.add_argument("--no-refine", action="store_true")
    parser.add_argument("--site", default=None, help="extra site directory holding pymoo")
    arguments = parser.parse_args()
    if arguments.site:
        sys.path.append(arguments.site)
    step, robot = ocp.Step.paper(), ocp.Robot.paper()
    print(f"robot: friction {robot.friction!r}, eps {robot.friction_smoothing} m/s; "
          f"step L = {step.length} m, T = {step.duration} s")
    paper_run_time(step, robot, arguments.repeats)
    compile_time(robot)
    throughput(step, robot, arguments.population)
    peers(step, robot, arguments.seeds)
    seeds(step, robot, arguments.seeds, not arguments.no_refine)


if __name__ == "__main__":
    main()
