"""Which unpublished values reproduce the paper? The calibration study.

The paper's observables (``data/observables.toml``: the two reductions, 100 mm as the cheapest
constant height, the order of the heights, the ranges of y in Fig. 9, the torque scale of
Fig. 8, convergence within 40 generations) are matched by searching the values it does not
publish (``data/calibration.toml``: pinion radius, ε, gene ranges, penalty, population,
friction argument and sign, how J_TC is computed, whether the plotted J holds the penalty).

**Distance.** Each observable ``i`` has a residual ``r_i = (ours − paper) / tolerance`` (or
``max(ours − paper, 0) / tolerance`` for a bound the paper states); the distance of a parameter
set is ``D = sqrt(Σ w_i r_i² / Σ w_i)``: ``D = 1`` is one tolerance off on average
(:func:`residuals`, :func:`distance`).

**Search.** One *evaluation* is the GA runs of the comparison (minimum CE, minimum TC and each
constant height) for every seed of ``[study] seeds``: 8 GA runs a seed, scored on the median over
the seeds (:func:`observed`; each seed's values are kept, :func:`per_seed`). The budget is
spent in two phases: a Latin hypercube over the continuous unknowns, the discrete combinations
(friction argument × sign) dealt to its points in turn, then CMA-ES (pycma) from the best design
point, over the continuous unknowns of its discrete combination. We chose the design first
because the question is global (*does any* set match?): the design's points show the whole
range of the two reductions (their Pareto front, :func:`pareto_front`), and the GA's noise
between seeds would mislead a local search started blind; CMA-ES then refines the best corner
with what is left. ``penalty_in_j`` changes only how the runs' J is reported, so both choices
are scored on every evaluation, and so is each way of computing J_TC (``torque_change_cells``:
one minimum-TC run each, the other runs shared): every evaluation has one distance per reading
(:data:`SCORED`), and its distance is the smallest.

**Resume and extend.** The points are a deterministic function of the settings and of the
results before them (the design from ``seed``; CMA-ES from its seed and the told distances), so
a run that finds its results file replays the stored evaluations instead of running them and
goes on from the first missing one: the same result as an uninterrupted run. A larger budget
on a finished (or unfinished) study extends it: the stored design is kept and CMA-ES runs on
for the new evaluations. The file is written atomically after each batch of evaluations, and at
a stop (Ctrl-C, SIGTERM under ``biped``) once more with every evaluation finished.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from ga.cmaes import pycma_seed
from ocp.checks import SEED_MAX, check_int, check_seed
from ga.settings import GENERATIONS_RANGE

from ..progress import Progress, Update, reporting
from ..settings import Study, check_study
from ..workers import SerialExecutor, check_executor, run_in_processes
from .problem import (PHASES, RAW_FIELDS, Observable, Unknowns, distance, evaluate_set,
                      load_observables, load_unknowns, observed, per_seed, residuals, run_names)
from .result import Calibration
from ..atomic import one_writer
from ..store import replaceable, written_by_us
from .store import is_calibration_file, load_calibration, save_calibration

# ---------------------------------------------------------------- the study


def stored_observables(settings: dict[str, Any]) -> tuple[Observable, ...]:
    """The observables a study was scored on (its stored paper values, tolerances, weights and
    kinds); units, descriptions and sources are taken from today's ``data/observables.toml``
    by name, for display only."""
    if "observables" not in settings:
        return load_observables()
    today = {o.name: o for o in load_observables()}
    observables = []
    for name, paper, tolerance, weight, kind in settings["observables"]:
        text = today.get(name)
        observables.append(Observable(str(name), float(paper), float(tolerance), float(weight),
                                      str(kind), text.unit if text else "",
                                      text.description if text else "",
                                      text.source if text else ""))
    return tuple(observables)


def latin_hypercube(count: int, dimensions: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` points in ``[0, 1]^dimensions``, one in each of ``count`` equal slices of
    every coordinate (McKay, Beckman, Conover 1979), at a random place inside its slice."""
    slices = np.stack([rng.permutation(count) for _ in range(dimensions)], axis=1)
    return (slices + rng.random((count, dimensions))) / count


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in every column (minimization), sorted by
    the first column."""
    points = np.asarray(points, dtype=float)
    keep = [i for i, p in enumerate(points)
            if not np.any(np.all(points <= p, axis=1) & np.any(points < p, axis=1))]
    return np.array(sorted(keep, key=lambda i: tuple(points[i])), dtype=int)


def _check_settings(budget: Any, seed: Any, seeds: Any, heights: Any, generations: Any,
                    batch: Any) -> None:
    check_int("budget", budget, 1, 100_000)
    check_seed("seed", seed)
    if not seeds or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not 0 <= s <= SEED_MAX
                        for s in seeds):
        raise ValueError(f"seeds = {seeds!r} is not allowed: a non-empty list of integers "
                         f"0 to {SEED_MAX}")
    if not any(abs(h - 0.1) < 1e-12 for h in heights):
        raise ValueError(f"heights = {list(heights)!r} is not allowed: must hold 0.1 m, the "
                         f"paper's comparison height")
    if len(heights) < 2:
        raise ValueError(f"heights = {list(heights)!r} is not allowed: at least 2 heights")
    if generations is not None:
        check_int("generations", generations, *GENERATIONS_RANGE)
    check_int("batch", batch, 1, 10_000)


def study_settings(budget: int, *, seed: int = 0, seeds: Sequence[int] | None = None,
                   heights: Sequence[float] | None = None, generations: int | None = None,
                   batch: int | None = None, study: Study,
                   unknowns: str = "calibration") -> dict[str, Any]:
    """The settings of a study (defaults from ``[study]`` and the study's heights), checked.

    ``study`` is the problem the unknowns change (a :class:`compare.settings.Study`); the
    settings record its name (``"preset"``) and its
    content's digest (``"preset_digest"``, :attr:`Study.content_digest`): a study resumes only
    on the same problem.

    Raises
    ------
    ValueError
        ``budget`` not in [1, 100000], a negative ``seed``, empty or negative ``seeds``,
        ``heights`` without 0.1 m or with fewer than 2, ``generations`` or ``batch`` below 1;
        the message names the parameter.
    """
    defaults = load_unknowns(unknowns).study
    seeds = [int(s) for s in defaults["seeds"]] if seeds is None else list(seeds)
    heights = (list(study.comparison.heights) if heights is None
               else [float(h) for h in heights])
    batch = int(defaults["batch"]) if batch is None else batch
    _check_settings(budget, seed, seeds, heights, generations, batch)
    design = max(1, min(budget, round(float(defaults["design_fraction"]) * budget)))
    space = load_unknowns(unknowns)
    return {"budget": int(budget), "seed": int(seed), "seeds": [int(s) for s in seeds],
            "heights": heights, "generations": 0 if generations is None else int(generations),
            "design_size": int(design), "batch": int(batch),
            "local_sigma": float(defaults["local_sigma"]), "preset": study.name,
            "unknowns": unknowns, "preset_digest": study.content_digest,
            # what the points and distances mean: a study resumes only on the same data files
            "ranges": [[u.name, u.low, u.high, u.scale, u.integer] for u in space.continuous],
            "choices": [[key, list(values)] for key, values in space.discrete.items()],
            "observables": [[o.name, o.paper, o.tolerance, o.weight, o.kind]
                            for o in load_observables()]}


class _Ledger:
    """The evaluations of a study so far, and the file they are written to."""

    def __init__(self, study: Study, settings: dict[str, Any], unknowns: Unknowns,
                 observables: tuple[Observable, ...], stored: Calibration | None,
                 out: Path | None, progress: Progress | None,
                 overwrite: bool = False) -> None:
        self.study = study
        self.settings, self.unknowns, self.observables = settings, unknowns, observables
        self.names = run_names(settings["heights"], unknowns.torque_change_cells)
        self.readings = unknowns.readings()
        self.rows: list[dict[str, Any]] = []
        self.stored = stored
        self.out, self.progress, self.overwrite = out, progress, overwrite
        self.wall_time = stored.wall_time if stored is not None else 0.0
        self.weights = np.array([o.weight for o in observables])

    @property
    def done(self) -> int:
        return len(self.rows)

    @property
    def left(self) -> int:
        return int(self.settings["budget"]) - self.done

    def score(self, raw: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        values = np.empty((len(self.readings), len(self.observables)))
        dist = np.empty(len(self.readings))
        for k, reading in enumerate(self.readings):
            obs = observed(raw, self.names, bool(reading.get("penalty_in_j", False)),
                           int(reading.get("torque_change_cells", 0)))
            values[k] = [obs[o.name] for o in self.observables]
            dist[k] = distance(residuals(obs, self.observables), self.weights)
        return values, dist

    def evaluate(self, points: np.ndarray, combos: Sequence[int] | np.ndarray, phase: int,
                 executor: Executor) -> np.ndarray:
        """Distances (the best reading) of a batch; stored rows are replayed, not run."""
        start = self.done
        fresh = []
        for k, (point, combo) in enumerate(zip(points, combos)):
            index = start + k
            if self.stored is not None and index < self.stored.evaluations:
                if not (np.array_equal(self.stored.unit[index], point)
                        and int(self.stored.combination[index]) == int(combo)):
                    raise ValueError(f"the replay of the results file diverged at evaluation "
                                     f"{index}: the study asks another point than the file "
                                     f"holds (a file of another study or code version)")
                raw = {name: self.stored.raw[name][index] for name in RAW_FIELDS}
                self._add(point, combo, phase, raw, replayed=True)
            else:
                fresh.append((point, combo))
        if fresh:
            jobs = [(self.study, self.unknowns.decode(point, combo),
                     tuple(self.settings["seeds"]), tuple(self.settings["heights"]),
                     self.settings["generations"] or None, self.unknowns.torque_change_cells)
                    for point, combo in fresh]
            began, before = time.perf_counter(), self.done
            try:
                for (point, combo), raw in zip(fresh, run_in_processes(evaluate_set, jobs, 1,
                                                                       executor)):
                    self._add(point, combo, phase, raw, replayed=False)
            except BaseException:        # Ctrl-C, SIGTERM: the batch's finished evaluations
                self.wall_time += time.perf_counter() - began                # are kept
                if self.done > before:
                    self.write()
                raise
            self.wall_time += time.perf_counter() - began
            self.write()   # one write per batch, and at a stop the evaluations finished
        return np.array([row["distance"].min() for row in self.rows[start:]])

    def _add(self, point: np.ndarray, combo: int, phase: int, raw: dict[str, np.ndarray],
             replayed: bool) -> None:
        values, dist = self.score(raw)
        self.rows.append({"unit": np.asarray(point, dtype=float), "combination": int(combo),
                          "phase": phase, "raw": raw, "observed": values, "distance": dist})
        if self.progress is not None and not replayed:
            self.progress(Update(self.done, int(self.settings["budget"]),
                                 best=float(dist.min())))

    def result(self) -> Calibration:
        n, d, r = self.done, len(self.unknowns.continuous), len(self.readings)
        shape = (len(self.settings["seeds"]), len(self.names))
        combos = self.unknowns.combinations()
        return Calibration(
            dict(self.settings), self.unknowns.names,
            tuple(", ".join(f"{k}={v}" for k, v in c.items()) for c in combos),
            tuple(o.name for o in self.observables), tuple(self.names),
            np.array([r["unit"] for r in self.rows]).reshape(n, d),
            np.array([r["combination"] for r in self.rows], dtype=int),
            np.array([r["phase"] for r in self.rows], dtype=int),
            {name: np.array([r["raw"][name] for r in self.rows]).reshape((n, *shape))
             for name in RAW_FIELDS},
            np.array([row["observed"] for row in self.rows]).reshape(n, r, len(self.observables)),
            np.array([row["distance"] for row in self.rows]).reshape(n, r), self.wall_time)

    def write(self) -> None:
        if self.out is not None:
            save_calibration(self.out, self.result(), overwrite=self.overwrite)


def _comparable(settings: dict[str, Any]) -> dict[str, Any]:
    """Settings as JSON would give them back (lists, not tuples), to compare a stored study."""
    return json.loads(json.dumps(settings))


EXTENSIBLE = ("budget", "design_size")
"""Settings a stored study may differ in and still be resumed: a larger budget extends it."""


def _resumed_settings(settings: dict[str, Any], stored: dict[str, Any], out: str | Path
                      ) -> dict[str, Any]:
    """The settings to go on with from a stored study: the same, or a larger budget with the
    stored design (an extension)."""
    mine, theirs = _comparable(settings), _comparable(stored)
    # what the data files mean before their digest, so that an error names what changed
    for key in sorted(mine, key=lambda k: k == "preset_digest"):
        if key in EXTENSIBLE or mine[key] == theirs.get(key):
            continue
        if key == "preset_digest":
            raise ValueError(f"out = {str(out)!r} holds a study of another preset "
                             f"{settings['preset']!r}: data/{settings['preset']}.toml (or its "
                             f"base) changed since the study ran; give another file")
        raise ValueError(f"out = {str(out)!r} holds a study with {key} = "
                         f"{theirs.get(key)!r}, not {mine[key]!r}: give another file "
                         f"or the same settings to resume it")
    if settings["budget"] < int(stored["budget"]):
        raise ValueError(f"budget = {settings['budget']} is not allowed: out = {str(out)!r} "
                         f"holds a study of budget {stored['budget']}; give {stored['budget']} "
                         f"to resume it or more to extend it")
    return {**settings, "design_size": int(stored["design_size"])}


def _study_or_paper(study: Study | None) -> Study:
    """``study``, or the paper's for ``None``; a ``ValueError`` for anything else."""
    return Study.preset("paper") if study is None else check_study("study", study, True)


def calibrate(budget: int, *, seed: int = 0, seeds: Sequence[int] | None = None,
              heights: Sequence[float] | None = None, generations: int | None = None,
              batch: int | None = None, executor: Executor | None = None,
              out: str | Path | None = None, study: Study | None = None,
              progress: Progress | bool | None = None,
              overwrite: bool = False) -> Calibration:
    """Search the unpublished values for the set closest to the paper's observables.

    Parameters
    ----------
    budget : int
        Evaluations (each the GA runs of the comparison for every seed), 1 to 100000.
    seed : int
        Seed of the design and of CMA-ES: same seed and budget, same study.
    seeds : sequence of int, optional
        GA seeds of each evaluation (default ``[study] seeds``, two).
    heights : sequence of float, optional
        Constant heights [m], holding 0.1 (default the study's ``comparison.heights``).
    generations : int, optional
        GA generations (default the study's ``ga.generations``, the paper's 50; fewer only for
        tests).
    batch : int, optional
        Design evaluations between two writes of ``out`` (default ``[study] batch``); CMA-ES
        writes after each of its generations. Does not change the result.
    executor : concurrent.futures.Executor, optional
        Where the evaluations run (:func:`compare.workers.open_executor`: a local pool or a
        Dask cluster); default in this process.
    out : path-like, optional
        Results file (HDF5, ``calibration/`` group), written atomically after each batch. If it
        holds a study with the same settings, the study resumes from it; with the same settings
        and a larger ``budget``, the study is extended in place: its design is kept and CMA-ES
        goes on with the evaluations added (an extension in steps equals one to the same
        budget). An extended study is not the study a fresh file of that budget gives: its
        design is the first budget's share (``design_size`` in its settings). Any other
        existing file is refused before any work (:func:`compare.store.replaceable`).
    study : Study, optional
        The problem the unknowns change and the GA's settings (a
        :class:`compare.settings.Study`); default ``Study.preset("paper")``.
    progress : callable, bool or None
        A callable gets an :class:`compare.progress.Update` (evaluations done of ``budget``,
        the smallest distance so far as ``best``) after each new evaluation; ``None`` (default) shows a bar of the evaluations when standard error is a
        terminal and nothing elsewhere, ``True`` always, ``False`` never.
    overwrite : bool
        ``out`` may be a regular file that is not a calibration study of this tool: the study
        starts afresh and replaces it at its first write.

    Returns
    -------
    Calibration

    Raises
    ------
    ValueError
        Bad settings (naming the parameter), or ``out`` holding a study with other settings
        (naming the first one that differs) or a larger budget.
    """
    study = _study_or_paper(study)
    settings = study_settings(budget, seed=seed, seeds=seeds, heights=heights,
                              generations=generations, batch=batch, study=study)
    check_executor(executor)
    with reporting(progress, "calibrate", unit="ev", best="distance") as progress:
        if out is not None:
            replaceable(out, overwrite, "out")
        with one_writer(out) if out is not None else contextlib.nullcontext():
            return _study(study, settings, executor, None if out is None else Path(out), progress,
                          overwrite)


def _study(study: Study, settings: dict[str, Any], executor: Executor | None, out: Path | None,
           progress: Progress, overwrite: bool) -> Calibration:
    """:func:`calibrate` after its checks: the resume from ``out``, the design, CMA-ES."""
    unknowns, observables = load_unknowns(), load_observables()
    stored = None
    if out is not None:
        overwrite = overwrite and not (written_by_us(out) and is_calibration_file(out))
        if out.exists() and not overwrite:
            stored = load_calibration(out)
            settings = _resumed_settings(settings, stored.settings, out)
    ledger = _Ledger(study, settings, unknowns, observables, stored, out, progress, overwrite)
    executor = executor if executor is not None else SerialExecutor()
    rng = np.random.default_rng(settings["seed"])
    dims, combos = len(unknowns.continuous), len(unknowns.combinations())
    design = latin_hypercube(settings["design_size"], dims, rng)
    dealt = rng.permutation(np.arange(settings["design_size"]) % combos)
    for begin in range(0, settings["design_size"], settings["batch"]):
        end = min(begin + settings["batch"], settings["design_size"])
        ledger.evaluate(design[begin:end], dealt[begin:end], 0, executor)
    if ledger.left > 0:
        _local_search(ledger, settings, dims, executor)
    return ledger.result()


def _local_search(ledger: _Ledger, settings: dict[str, Any], dims: int,
                  executor: Executor) -> None:
    """CMA-ES (pycma) from the best design point, in its discrete combination.

    pycma draws from numpy's global generator: CMA-ES gets a state of its own, swapped in around
    each of its calls, so what the evaluations between them draw (in this process) cannot change
    its points, and the caller's state is left as it was."""
    import cma  # a runtime dependency; imported where CMA-ES runs

    best = int(np.argmin([row["distance"].min() for row in ledger.rows]))
    start, combo = ledger.rows[best]["unit"], ledger.rows[best]["combination"]
    caller = np.random.get_state()
    try:
        strategy = cma.CMAEvolutionStrategy(
            np.clip(start, 0.01, 0.99), settings["local_sigma"],
            {"bounds": [0.0, 1.0], "seed": pycma_seed(settings["seed"]), "verbose": -9,
             "verb_log": 0, "verb_disp": 0})
        own = np.random.get_state()
        while ledger.left > 0:
            np.random.set_state(own)
            points = np.array(strategy.ask())
            own = np.random.get_state()
            np.random.set_state(caller)
            take = min(len(points), ledger.left)
            scores = ledger.evaluate(points[:take], [combo] * take, 1, executor)
            if take < len(points):
                break
            np.random.set_state(own)
            strategy.tell(list(points), scores.tolist())
            own = np.random.get_state()
            np.random.set_state(caller)
    finally:
        np.random.set_state(caller)


# ---------------------------------------------------------------- text


def table_text(study: Calibration, preset_values: dict[str, float] | None = None) -> str:
    """The observables table: paper, (optionally) our preset, and the best set found (the
    median over its seeds, and their range)."""
    observables = {o.name: o for o in stored_observables(study.settings)}
    index, reading = study.best()
    best = study.observed[index, reading]
    choice = study.reading(reading)
    spread = per_seed({name: values[index] for name, values in study.raw.items()},
                      study.run_names, bool(choice.get("penalty_in_j", False)),
                      int(choice.get("torque_change_cells", 0)))
    header = f"{'observable':<28} {'paper':>9}" + (f" {'preset':>9}" if preset_values else "") \
        + f" {'best set':>9} {'seeds from':>10} {'to':>9} {'residual':>9}   source"
    lines = [header]
    for k, name in enumerate(study.observable_names):
        item = observables[name]
        r = residuals({name: best[k]}, [item])[0]
        low, high = (float(np.min(spread[name])), float(np.max(spread[name]))) \
            if name in spread else (np.nan, np.nan)
        lines.append(f"{name:<28} {item.paper:9.4g}"
                     + (f" {preset_values[name]:9.4g}" if preset_values else "")
                     + f" {best[k]:9.4g} {low:10.4g} {high:9.4g} {r:+9.2f}   "
                     + item.source[:48])
    lines.append(f"distance {study.distance[index, reading]:.3f} (evaluation {index} of "
                 f"{study.evaluations}, {PHASES[study.phase[index]]} phase)")
    lines.append("best set: " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                           for k, v in study.parameters(index, reading).items()))
    return "\n".join(lines)


def preset_observables(seeds: Sequence[int] = (0, 1), study: Study | None = None,
                       penalty_in_j: bool = False) -> dict[str, float]:
    """The observables of a study's own values (no search): the table's middle column.

    ``study`` is a :class:`compare.settings.Study` (default ``Study.preset("paper")``); its
    robot, friction sign, gene ranges, penalty, population and heights are the values."""
    study = _study_or_paper(study)
    robot, genes, config = study.problem.robot, study.ga.gene_ranges, study.ga
    values = {"pinion_radius": robot.pinion_radius,
              "friction_smoothing": robot.friction_smoothing, "friction": robot.friction,
              "friction_sign": study.problem.friction_sign,
              "y0_max": genes["y0"][1], "xd0_max": genes["xd0"][1],
              "k_halfwidth": genes["k1"][1] - 1.0, "penalty": config.penalty,
              "population": config.population}
    heights, cells = tuple(study.comparison.heights), config.quadrature.torque_change_cells
    raw = evaluate_set(study, values, tuple(seeds), heights, torque_change_cells=(cells,))
    return observed(raw, run_names(heights, (cells,)), penalty_in_j, cells)


__all__ = ["EXTENSIBLE", "calibrate", "latin_hypercube", "pareto_front", "preset_observables",
           "stored_observables", "study_settings", "table_text"]
