"""One HDF5 file for every result, written atomically, and read back into the same objects.

Layout (documented in the README):

- root attributes ``format``, ``format_version``, ``created`` (ISO 8601), ``package_version``,
  ``casadi_version``, ``command``;
- ``robot/``, ``step/``: every field as an attribute (SI);
- ``runs/<method>/<name>/``: one trajectory result (``method`` ``ga`` or ``collocation``);
- ``comparison/`` (with ``comparison/<method>/``), ``crossval/<cost>/``, ``sensitivity/``.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import sys
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import casadi
import h5py
import numpy as np

import ga
import ocp

from .crossval import CrossValidation
from .reproduce import METHODS, Comparison, Reductions, Reproduction, Sensitivity, height_name

FORMAT = "prismatic-biped results"
FORMAT_VERSION = 1


class NotOurFile(ValueError):
    """The file is not a prismatic-biped results file (or not HDF5 at all)."""


def _version() -> str:
    try:
        return metadata.version("prismatic-biped")
    except metadata.PackageNotFoundError:  # a source checkout
        return "0+source"


def run_name(result: Any) -> str:
    """``energy``, ``torque_change`` or ``height_100mm`` ... from a result's cost and height."""
    if result.height is not None:
        return height_name(result.height)
    return result.cost


def method_of(result: Any) -> str:
    if isinstance(result, ocp.Solution):
        return "collocation"
    if isinstance(result, ga.Result):
        return "ga"
    raise ValueError(f"cannot store {type(result).__name__}: pass ocp.Solution, ga.Result, "
                     f"CrossValidation or Reproduction")


# ---------------------------------------------------------------- writing


def _attrs(group: h5py.Group, values: dict[str, Any]) -> None:
    for key, value in values.items():
        group.attrs[key] = np.nan if value is None else value


def _write_parameters(group: h5py.Group, robot: ocp.Robot, step: ocp.Step) -> None:
    _attrs(group.require_group("robot"), robot.as_dict())
    _attrs(group.require_group("step"), step.as_dict())


def _write_samples(group: h5py.Group, result: Any, samples: int) -> None:
    for key, values in result.sample(samples).items():
        dataset = group.create_dataset(key, data=values)
        dataset.attrs["units"] = ocp.SAMPLE_UNITS[key]


def _write_solution(group: h5py.Group, solution: ocp.Solution, samples: int) -> None:
    problem = solution.transcription
    _attrs(group, {
        "cost": solution.cost, "height": solution.height, "energy": solution.energy,
        "torque_change": solution.torque_change, "success": solution.success,
        "converged": solution.converged,
        "status": solution.status, "wall_time_s": solution.solve_time + solution.build_time,
        "solve_time_s": solution.solve_time, "build_time_s": solution.build_time,
        "iterations": solution.iterations, "scheme": problem.collocation.scheme,
        "degree": problem.collocation.degree, "intervals": problem.intervals,
        "constraint_points": problem.constraint_points,
        "ipopt_options": json.dumps(problem.ipopt_options),
        "periodic_vertical_velocity": solution.periodic_vertical_velocity,
    })
    _write_parameters(group, solution.robot, solution.step)
    _write_samples(group, solution, samples)
    group.create_dataset("mesh", data=problem.mesh).attrs["units"] = "1 (fraction of T)"
    for key in ("w", "lam_w", "lam_g"):
        group.create_dataset(key, data=getattr(solution, key))
    if solution.interval_error is not None:
        group.create_dataset("interval_error", data=solution.interval_error)
    if solution.constraint_max is not None:
        dense = group.create_dataset("constraint_max", data=solution.constraint_max)
        dense.attrs["names"] = list(ocp.CONSTRAINTS)
    stages = np.array([(s.friction_smoothing, s.iterations, s.solve_time) for s in solution.stages])
    table = group.create_dataset("stages", data=stages)
    table.attrs["columns"] = ["friction_smoothing", "iterations", "solve_time"]
    table.attrs["status"] = [s.status for s in solution.stages]


def _write_ga(group: h5py.Group, result: Any, samples: int) -> None:
    _attrs(group, {
        "cost": result.cost, "height": result.height, "energy": result.energy,
        "torque_change": result.torque_change, "success": result.success,
        "status": "feasible" if result.success else "constraints violated",
        "wall_time_s": result.wall_time, "value": result.value, "penalty": result.penalty,
        "evaluations": result.evaluations, "seed": result.seed, "exact_sign": result.exact_sign,
        "population_size": result.population.shape[0], "generations": result.history.shape[0],
    })
    _write_parameters(group, result.robot, result.step)
    _write_samples(group, result, samples)
    genes = group.create_dataset("genes", data=result.genes)
    genes.attrs["names"] = list(result.gene_names)
    genes.attrs["units"] = [ga.GENE_UNITS[name] for name in result.gene_names]
    history = group.create_dataset("history", data=result.history)
    history.attrs["columns"] = list(result.history_columns)
    group.create_dataset("constraint_max", data=result.constraint_max)
    group.create_dataset("population", data=result.population)
    group.create_dataset("population_costs", data=result.population_costs)
    for key in ("lower", "upper", "free"):
        group.create_dataset(f"bounds_{key}", data=getattr(result.bounds, key))


def _write_run(group: h5py.Group, result: Any, samples: int) -> None:
    if method_of(result) == "collocation":
        _write_solution(group, result, samples)
    else:
        _write_ga(group, result, samples)


def _write_comparison(group: h5py.Group, comparison: Comparison) -> None:
    _attrs(group, {"paper_reduction_vs_torque_change": comparison.paper_reduction_vs_torque_change,
                   "paper_reduction_vs_constant_height":
                       comparison.paper_reduction_vs_constant_height})
    group.create_dataset("names", data=list(comparison.names))
    for method in METHODS:
        sub = group.create_group(method)
        r = comparison.reductions[method]
        _attrs(sub, {"reduction_vs_torque_change": r.vs_torque_change,
                     "reduction_vs_constant_height": r.vs_constant_height,
                     "best_height": r.best_height})
        sub.create_dataset("energy", data=comparison.energy[method]).attrs["units"] = "N^2 m^2 s"
        sub.create_dataset("torque_change", data=comparison.torque_change[method]
                           ).attrs["units"] = "N^2 m^2/s"
        sub.create_dataset("success", data=comparison.success[method])


def _write_crossval(group: h5py.Group, report: CrossValidation, samples: int) -> None:
    _attrs(group, {"cost": report.cost, "order_ok": report.order_ok, "message": report.message})
    _attrs(group.create_group("values"), report.values)
    _attrs(group.create_group("gaps"), report.gaps)
    metrics = group.create_group("metrics")
    for name, values in report.metrics.items():
        _attrs(metrics.create_group(name), values)
    refinement = group.create_group("refinement")
    r = report.refinement
    _attrs(refinement, {"cost": r.cost, "objective": r.objective,
                        "start_objective": r.start_objective, "energy": r.energy,
                        "torque_change": r.torque_change, "nlp_objective": r.nlp_objective,
                        "status": r.status, "success": r.success, "iterations": r.iterations,
                        "rounds": r.rounds, "solve_time_s": r.solve_time})
    refinement.create_dataset("genes", data=r.genes).attrs["names"] = list(ga.GENE_NAMES)
    refinement.create_dataset("constraint_max", data=r.constraint_max)
    _write_run(group.create_group("ga"), report.ga_result, samples)
    _write_run(group.create_group("free"), report.free, samples)


def _write_sensitivity(group: h5py.Group, study: Sensitivity) -> None:
    group.create_dataset("labels", data=list(study.labels))
    group.create_dataset("friction", data=list(study.friction))
    group.create_dataset("pinion_radius", data=np.array(study.pinion_radius)).attrs["units"] = "m"
    group.create_dataset("gene_ranges", data=list(study.gene_ranges))
    for method in METHODS:
        sub = group.create_group(method)
        sub.create_dataset("reduction_vs_torque_change",
                           data=study.reduction_vs_torque_change[method])
        sub.create_dataset("reduction_vs_constant_height",
                           data=study.reduction_vs_constant_height[method])
        sub.create_dataset("best_height", data=list(study.best_height[method]))


def save(path: str | os.PathLike, *items: Any, command: str | None = None,
         samples: int = 2001) -> Path:
    """Write results to one HDF5 file, atomically.

    The file is written under a temporary name in the same folder and renamed at the end, so an
    interrupted write leaves no file (and no partial file) under ``path``.

    Parameters
    ----------
    path : path-like
        Target file (overwritten if it exists).
    *items : Reproduction, CrossValidation, ocp.Solution or ga.Result
        What to store; runs are named by method, cost and height.
    command : str, optional
        Stored as the ``command`` attribute; default the running command line.
    samples : int
        Number of samples of each trajectory's datasets.

    Returns
    -------
    Path
        The written file.
    """
    if not items:
        raise ValueError("save needs at least one result to store")
    target = Path(path)
    if not target.parent.exists():
        raise ValueError(f"path = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    first = items[0]
    temporary = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        with h5py.File(temporary, "w") as handle:
            _attrs(handle, {"format": FORMAT, "format_version": FORMAT_VERSION,
                            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
                            "package_version": _version(), "casadi_version": casadi.__version__,
                            "command": command if command is not None else " ".join(sys.argv)})
            robot = first.robot if not isinstance(first, CrossValidation) else first.free.robot
            step = first.step if not isinstance(first, CrossValidation) else first.free.step
            _write_parameters(handle, robot, step)
            runs = handle.create_group("runs")
            for item in items:
                if isinstance(item, Reproduction):
                    for (method, name), result in item.runs.items():
                        _write_run(runs.require_group(method).create_group(name), result, samples)
                    _write_comparison(handle.create_group("comparison"), item.comparison)
                    for cost, report in item.crossval.items():
                        _write_crossval(handle.require_group("crossval").create_group(cost),
                                        report, samples)
                    if item.sensitivity is not None:
                        _write_sensitivity(handle.create_group("sensitivity"), item.sensitivity)
                    handle.attrs["wall_time_s"] = item.wall_time
                elif isinstance(item, CrossValidation):
                    _write_crossval(handle.require_group("crossval").create_group(item.cost),
                                    item, samples)
                else:
                    group = runs.require_group(method_of(item))
                    _write_run(group.create_group(run_name(item)), item, samples)
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return target


# ---------------------------------------------------------------- reading


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _height(value: Any) -> float | None:
    value = float(value)
    return None if np.isnan(value) else value


def _read_parameters(group: h5py.Group) -> tuple[ocp.Robot, ocp.Step]:
    robot = {k: (_text(v) if k == "friction" else float(v)) for k, v in group["robot"].attrs.items()}
    step = {k: float(v) for k, v in group["step"].attrs.items()}
    return ocp.Robot(**robot), ocp.Step(**step)


def _read_solution(group: h5py.Group) -> ocp.Solution:
    a = group.attrs
    robot, step = _read_parameters(group)
    problem = ocp.transcription(group["mesh"][()], _text(a["scheme"]), int(a["degree"]),
                                robot.friction, int(a["constraint_points"]),
                                json.loads(_text(a["ipopt_options"])))
    table = group["stages"]
    stages = tuple(ocp.Stage(float(row[0]), _text(status), int(row[1]), float(row[2]))
                   for row, status in zip(table[()], table.attrs["status"]))
    return ocp.Solution(
        success=bool(a["success"]), status=_text(a["status"]),
        converged=bool(a["converged"]) if "converged" in a else _text(a["status"]) == "Solve_Succeeded",
        energy=float(a["energy"]),
        torque_change=float(a["torque_change"]), cost=_text(a["cost"]),
        height=_height(a["height"]),
        periodic_vertical_velocity=bool(a["periodic_vertical_velocity"]),
        iterations=int(a["iterations"]), solve_time=float(a["solve_time_s"]),
        build_time=float(a["build_time_s"]), stages=stages, robot=robot, step=step,
        transcription=problem, w=group["w"][()], lam_w=group["lam_w"][()],
        lam_g=group["lam_g"][()],
        interval_error=group["interval_error"][()] if "interval_error" in group else None,
        constraint_max=group["constraint_max"][()] if "constraint_max" in group else None)


def _read_ga(group: h5py.Group) -> Any:
    a = group.attrs
    robot, step = _read_parameters(group)
    bounds = ga.GeneBounds(group["bounds_lower"][()], group["bounds_upper"][()],
                           group["bounds_free"][()])
    return ga.Result(
        genes=group["genes"][()], gene_names=tuple(_text(n) for n in group["genes"].attrs["names"]),
        cost=_text(a["cost"]), value=float(a["value"]), energy=float(a["energy"]),
        torque_change=float(a["torque_change"]), penalty=float(a["penalty"]),
        history=group["history"][()], evaluations=int(a["evaluations"]),
        wall_time=float(a["wall_time_s"]), success=bool(a["success"]),
        constraint_max=group["constraint_max"][()], height=_height(a["height"]), robot=robot,
        step=step, seed=int(a["seed"]), exact_sign=bool(a["exact_sign"]), bounds=bounds,
        population=group["population"][()], population_costs=group["population_costs"][()])


def _read_run(group: h5py.Group) -> Any:
    return _read_solution(group) if "mesh" in group else _read_ga(group)


def _read_comparison(group: h5py.Group) -> Comparison:
    names = tuple(_text(n) for n in group["names"][()])
    energy, torque, success, reductions = {}, {}, {}, {}
    for method in METHODS:
        sub = group[method]
        energy[method] = sub["energy"][()]
        torque[method] = sub["torque_change"][()]
        success[method] = sub["success"][()].astype(bool)
        reductions[method] = Reductions(float(sub.attrs["reduction_vs_torque_change"]),
                                        float(sub.attrs["reduction_vs_constant_height"]),
                                        _text(sub.attrs["best_height"]))
    return Comparison(names, energy, torque, success, reductions,
                      float(group.attrs["paper_reduction_vs_torque_change"]),
                      float(group.attrs["paper_reduction_vs_constant_height"]))


def _read_crossval(group: h5py.Group) -> CrossValidation:
    r = group["refinement"]
    ra = r.attrs
    refinement = ga.GeneRefinement(
        genes=r["genes"][()], cost=_text(ra["cost"]), objective=float(ra["objective"]),
        start_objective=float(ra["start_objective"]), energy=float(ra["energy"]),
        torque_change=float(ra["torque_change"]), nlp_objective=float(ra["nlp_objective"]),
        status=_text(ra["status"]), success=bool(ra["success"]), iterations=int(ra["iterations"]),
        rounds=int(ra["rounds"]), constraint_max=r["constraint_max"][()],
        solve_time=float(ra["solve_time_s"]))
    return CrossValidation(
        cost=_text(group.attrs["cost"]),
        values={k: float(v) for k, v in group["values"].attrs.items()},
        gaps={k: float(v) for k, v in group["gaps"].attrs.items()},
        metrics={name: {k: float(v) for k, v in sub.attrs.items()}
                 for name, sub in group["metrics"].items()},
        order_ok=bool(group.attrs["order_ok"]), message=_text(group.attrs["message"]),
        ga_result=_read_ga(group["ga"]), refinement=refinement,
        free=_read_solution(group["free"]))


def _read_sensitivity(group: h5py.Group) -> Sensitivity:
    return Sensitivity(
        labels=tuple(_text(v) for v in group["labels"][()]),
        friction=tuple(_text(v) for v in group["friction"][()]),
        pinion_radius=tuple(float(v) for v in group["pinion_radius"][()]),
        gene_ranges=tuple(_text(v) for v in group["gene_ranges"][()]),
        reduction_vs_torque_change={m: group[m]["reduction_vs_torque_change"][()]
                                    for m in METHODS},
        reduction_vs_constant_height={m: group[m]["reduction_vs_constant_height"][()]
                                      for m in METHODS},
        best_height={m: tuple(_text(v) for v in group[m]["best_height"][()]) for m in METHODS})


@dataclass(frozen=True, eq=False)
class Results:
    """The contents of a results file, as the objects that were saved.

    Attributes
    ----------
    attributes : dict
        Root attributes (``created``, ``package_version``, ``casadi_version``, ``command`` ...).
    robot, step : ocp.Robot, ocp.Step
    runs : dict of (method, name) to ocp.Solution or ga.Result
    comparison : Comparison or None
    crossval : dict of str to CrossValidation
    sensitivity : Sensitivity or None
    """

    attributes: dict[str, Any]
    robot: ocp.Robot
    step: ocp.Step
    runs: dict[tuple[str, str], Any] = field(default_factory=dict)
    comparison: Comparison | None = None
    crossval: dict[str, CrossValidation] = field(default_factory=dict)
    sensitivity: Sensitivity | None = None


def load(path: str | os.PathLike) -> Results:
    """Read a file written by :func:`save` back into result objects.

    Raises
    ------
    FileNotFoundError
        No such file.
    NotOurFile
        The file is not HDF5, or not a prismatic-biped results file.
    """
    source = Path(path)
    if not source.is_file():
        raise FileNotFoundError(f"no results file {str(source)!r}")
    try:
        handle = h5py.File(source, "r")
    except OSError as error:
        raise NotOurFile(f"{str(source)!r} is not an HDF5 file ({error})") from None
    with handle:
        if _text(handle.attrs.get("format", "")) != FORMAT:
            raise NotOurFile(f"{str(source)!r} is not a prismatic-biped results file "
                             f"(no format attribute {FORMAT!r})")
        version = handle.attrs.get("format_version")
        if version != FORMAT_VERSION:
            raise NotOurFile(f"{str(source)!r} has format_version {_text(version)}: this version of "
                             f"prismatic-biped reads {FORMAT_VERSION}")
        try:
            attributes = {k: (_text(v) if isinstance(v, (bytes, str)) else v)
                          for k, v in handle.attrs.items()}
            robot, step = _read_parameters(handle)
            runs = {(method, name): _read_run(group) for method, methods in handle["runs"].items()
                    for name, group in methods.items()}
            comparison = (_read_comparison(handle["comparison"]) if "comparison" in handle
                          else None)
            crossval = ({cost: _read_crossval(group) for cost, group in handle["crossval"].items()}
                        if "crossval" in handle else {})
            study = _read_sensitivity(handle["sensitivity"]) if "sensitivity" in handle else None
        except (KeyError, TypeError) as error:  # our format attribute, but not our layout
            raise NotOurFile(f"{str(source)!r} is damaged or incomplete: {error}") from None
    return Results(attributes, robot, step, runs, comparison, crossval, study)
