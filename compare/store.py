"""One HDF5 file for every result, written atomically, and read back into the same objects.

The file is built in memory and then written by :func:`compare.atomic.atomic_write_bytes`, so a
full disk or an interrupted run leaves an older file as it was and no temporary file behind.

Damage is detected, not loaded: the first 512 bytes (an HDF5 user block, which HDF5 readers skip)
hold the SHA-256 and size of the rest of the file, checked by :func:`load` before HDF5 parses
anything; every non-scalar dataset also carries a Fletcher-32 checksum and the HDF5 metadata
(object headers, attributes, indexes) their own (HDF5 1.10 object formats), which name the
damaged object. Text datasets are fixed-length UTF-8, so that they can be checksummed. Files
written before these checksums load as before.

Layout (documented in the README):

- root attributes ``format``, ``format_version``, ``created`` (ISO 8601), ``package_version``,
  ``casadi_version``, ``command``;
- ``robot/``, ``step/``: every field as an attribute (SI);
- ``runs/<method>/<name>/``: one trajectory result (``method`` ``ga`` or ``collocation``);
- ``comparison/`` (with ``comparison/<method>/``), ``crossval/<cost>/``, ``sensitivity/``.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import io
import json
import os
import posixpath
import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import casadi
import h5py
import numpy as np

import ga
import ocp

from .atomic import atomic_write_bytes
from .crossval import CrossValidation
from .reproduction import METHODS, Comparison, Reductions, Reproduction, Sensitivity, height_name

FORMAT = "prismatic-biped results"
FORMAT_VERSION = 1


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
"""The first 8 bytes of an HDF5 file (without a user block)."""

LIBVER = ("v110", "v110")
"""HDF5 object formats written: those of HDF5 1.10, whose metadata carry checksums."""

USERBLOCK_SIZE = 512
"""Bytes before the HDF5 data, holding the checksum header (an HDF5 "user block")."""

CHECKSUM_MAGIC = b"prismatic-biped results\n"
"""First line of the checksum header: then ``sha256 <hex>`` and ``size <bytes>`` of the rest."""

Fingerprint = tuple[int, int, int, int]
"""``(st_dev, st_ino, st_size, st_mtime_ns)`` of a file, from :func:`fingerprint`."""

_IPOPT_SUCCESS = "Solve_Succeeded"
"""Ipopt's status of a converged solve (``Solution.converged`` of files that did not store it)."""

STORABLE = (Reproduction, CrossValidation, ocp.Solution, ga.Result)
"""The types :func:`save` stores."""


class NotOurFile(ValueError):
    """The file is not a prismatic-biped results file (or not HDF5 at all), or it is damaged."""


class ResultsFileChanged(UserWarning):
    """The results file changed on disk since the run began (another process wrote it?)."""


class _NotGiven:
    def __repr__(self) -> str:
        return "<not given>"


_NOT_GIVEN = _NotGiven()


def fingerprint(path: str | os.PathLike) -> Fingerprint | None:
    """Identify the current content of a file without reading it, to detect a later rewrite.

    Parameters
    ----------
    path : path-like
        Any file.

    Returns
    -------
    tuple of int or None
        ``(st_dev, st_ino, st_size, st_mtime_ns)``, or ``None`` when there is no such file. A
        replaced file (new inode) or a file written in place (new size or time) gives another
        fingerprint.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return None
    return (info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns)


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


def _dataset(group: h5py.Group, name: str, data: Any) -> h5py.Dataset:
    """Create dataset ``name`` from ``data`` with a Fletcher-32 checksum (chunked storage).

    Text becomes fixed-length UTF-8 strings (variable-length strings cannot be filtered, so
    could not be checksummed); scalars cannot be chunked and are stored without a checksum.
    """
    values = np.asarray(data)
    if values.dtype.kind == "U":
        encoded = [text.encode("utf-8") for text in values.ravel().tolist()]
        text_type = h5py.string_dtype("utf-8", max([1, *map(len, encoded)]))
        values = np.array(encoded, dtype=text_type).reshape(values.shape)
    if values.ndim == 0:
        return group.create_dataset(name, data=values)
    return group.create_dataset(name, data=values, fletcher32=True)


def _attrs(group: h5py.Group, values: dict[str, Any]) -> None:
    for key, value in values.items():
        group.attrs[key] = np.nan if value is None else value


def _write_parameters(group: h5py.Group, robot: ocp.Robot, step: ocp.Step) -> None:
    _attrs(group.require_group("robot"), robot.as_dict())
    _attrs(group.require_group("step"), step.as_dict())


def _write_samples(group: h5py.Group, result: Any, samples: int) -> None:
    for key, values in result.sample(samples).items():
        dataset = _dataset(group, key, values)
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
    _dataset(group, "mesh", problem.mesh).attrs["units"] = "1 (fraction of T)"
    for key in ("w", "lam_w", "lam_g"):
        _dataset(group, key, getattr(solution, key))
    if solution.interval_error is not None:
        _dataset(group, "interval_error", solution.interval_error)
    if solution.constraint_max is not None:
        dense = _dataset(group, "constraint_max", solution.constraint_max)
        dense.attrs["names"] = list(ocp.CONSTRAINTS)
    stages = np.array([(s.friction_smoothing, s.iterations, s.solve_time) for s in solution.stages])
    table = _dataset(group, "stages", stages)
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
    genes = _dataset(group, "genes", result.genes)
    genes.attrs["names"] = list(result.gene_names)
    genes.attrs["units"] = [ga.GENE_UNITS[name] for name in result.gene_names]
    history = _dataset(group, "history", result.history)
    history.attrs["columns"] = list(result.history_columns)
    _dataset(group, "constraint_max", result.constraint_max)
    _dataset(group, "population", result.population)
    _dataset(group, "population_costs", result.population_costs)
    for key in ("lower", "upper", "free"):
        _dataset(group, f"bounds_{key}", getattr(result.bounds, key))


def _write_run(group: h5py.Group, result: Any, samples: int) -> None:
    if method_of(result) == "collocation":
        _write_solution(group, result, samples)
    else:
        _write_ga(group, result, samples)


def _write_comparison(group: h5py.Group, comparison: Comparison) -> None:
    _attrs(group, {"paper_reduction_vs_torque_change": comparison.paper_reduction_vs_torque_change,
                   "paper_reduction_vs_constant_height":
                       comparison.paper_reduction_vs_constant_height})
    _dataset(group, "names", list(comparison.names))
    for method in METHODS:
        sub = group.create_group(method)
        r = comparison.reductions[method]
        _attrs(sub, {"reduction_vs_torque_change": r.vs_torque_change,
                     "reduction_vs_constant_height": r.vs_constant_height,
                     "best_height": r.best_height})
        _dataset(sub, "energy", comparison.energy[method]).attrs["units"] = "N^2 m^2 s"
        _dataset(sub, "torque_change", comparison.torque_change[method]
                 ).attrs["units"] = "N^2 m^2/s"
        _dataset(sub, "success", comparison.success[method])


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
    _dataset(refinement, "genes", r.genes).attrs["names"] = list(ga.GENE_NAMES)
    _dataset(refinement, "constraint_max", r.constraint_max)
    _write_run(group.create_group("ga"), report.ga_result, samples)
    _write_run(group.create_group("free"), report.free, samples)


def _write_sensitivity(group: h5py.Group, study: Sensitivity) -> None:
    _dataset(group, "labels", list(study.labels))
    _dataset(group, "friction", list(study.friction))
    _dataset(group, "pinion_radius", np.array(study.pinion_radius)).attrs["units"] = "m"
    _dataset(group, "gene_ranges", list(study.gene_ranges))
    for method in METHODS:
        sub = group.create_group(method)
        _dataset(sub, "reduction_vs_torque_change", study.reduction_vs_torque_change[method])
        _dataset(sub, "reduction_vs_constant_height",
                 study.reduction_vs_constant_height[method])
        _dataset(sub, "best_height", list(study.best_height[method]))


def _check_items(items: tuple[Any, ...]) -> None:
    """``ValueError`` naming the first item that :func:`save` cannot store (nothing written)."""
    if not items:
        raise ValueError("save needs at least one result to store")
    for index, item in enumerate(items):
        if not isinstance(item, STORABLE):
            kind = type(item).__name__
            raise ValueError(f"save: cannot store {kind} (argument {index + 2}, items[{index}]):"
                             f" pass ocp.Solution, ga.Result, CrossValidation or Reproduction")


def _file_image(items: tuple[Any, ...], command: str | None, samples: int) -> bytes:
    """The complete HDF5 file of ``items``, built in memory (no disk is touched)."""
    first = items[0]
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", libver=LIBVER, userblock_size=USERBLOCK_SIZE) as handle:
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
    image = bytearray(buffer.getbuffer())
    image[:USERBLOCK_SIZE] = _checksum_header(memoryview(image)[USERBLOCK_SIZE:])
    return bytes(image)


def _checksum_header(body: bytes | memoryview) -> bytes:
    """The user block: :data:`CHECKSUM_MAGIC`, the SHA-256 and the size of ``body``."""
    text = CHECKSUM_MAGIC + (f"sha256 {hashlib.sha256(body).hexdigest()}\n"
                             f"size {len(body)}\n").encode("ascii")
    return text.ljust(USERBLOCK_SIZE, b"\0")


def _change_check(target: Path, expected: Fingerprint | None) -> Callable[[], None]:
    """A check, run just before the rename, that warns when ``target`` is not as it was."""
    def check() -> None:
        now = fingerprint(target)
        if now == expected:
            return
        if expected is None:
            what = "appeared"
        elif now is None:
            what = "was removed"
        else:
            what = "changed"
        # stacklevel: check <- atomic_write_bytes <- save <- the caller of save
        warnings.warn(ResultsFileChanged(
            f"results file {str(target)!r} {what} since this run began (another process wrote "
            f"it?): overwriting it with this run's results"), stacklevel=4)
    return check


def save(path: str | os.PathLike, *items: Any, command: str | None = None,
         samples: int = 2001,
         unchanged_since: Fingerprint | None | _NotGiven = _NOT_GIVEN) -> Path:
    """Write results to one HDF5 file, atomically.

    The file is built in memory, then written under a temporary name in the same folder, synced
    and renamed onto ``path``: a failed or interrupted write leaves no file, no partial file and
    no temporary file, and an older file at ``path`` as it was. Temporary files of writers that
    were killed (``.NAME.<pid>...tmp``, their process gone) are removed.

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
    unchanged_since : tuple or None, optional
        ``fingerprint(path)`` taken when the run began (``None``: there was no file). If the
        target's fingerprint differs just before the rename, the file is still written and a
        :class:`ResultsFileChanged` warning says so. Default: no check.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ValueError
        No item, an item of another type (naming its position and type), or no such folder;
        nothing is written then.
    OSError
        The file cannot be written (full disk, permissions ...), the message naming it. No
        temporary file is left and an older file at ``path`` is unchanged.

    Warns
    -----
    ResultsFileChanged
        ``unchanged_since`` is given and the target changed meanwhile. Where warnings are
        errors (``-W error``), the warning is raised instead and nothing is written.
    """
    _check_items(items)
    target = Path(path)
    if not target.parent.exists():
        raise ValueError(f"path = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    image = _file_image(items, command, samples)
    check = None if isinstance(unchanged_since, _NotGiven) else _change_check(target,
                                                                               unchanged_since)
    return atomic_write_bytes(target, image, before_replace=check)


# ---------------------------------------------------------------- reading


READ_ERRORS: tuple[type[BaseException], ...] = (OSError, KeyError, TypeError, ValueError,
                                                IndexError, RuntimeError)
"""What h5py (and building the objects from damaged values) raises on a damaged file."""


class _Damaged(Exception):
    """Reading the object at HDF5 path ``where`` failed with ``error`` (becomes NotOurFile)."""

    def __init__(self, where: str, error: BaseException) -> None:
        super().__init__(where, error)
        self.where = where
        self.error = error


@contextmanager
def _reading(where: str) -> Iterator[None]:
    """Turn a read error into :class:`_Damaged` naming ``where``, unless a deeper one did."""
    try:
        yield
    except _Damaged:
        raise
    except READ_ERRORS as error:
        raise _Damaged(where, error) from error


def _path(group: h5py.Group, key: str) -> str:
    return posixpath.join(group.name or "/", key)


def _group(parent: h5py.Group, key: str) -> h5py.Group:
    """``parent[key]``, a group, an error naming its path."""
    with _reading(_path(parent, key)):
        group = parent[key]
        if not isinstance(group, h5py.Group):
            raise TypeError(f"{group.name} is not a group")
        return group


def _array(group: h5py.Group, key: str) -> Any:
    """The whole dataset ``group[key]`` (checksum verified by HDF5), an error naming its path."""
    with _reading(_path(group, key)):
        dataset = group[key]
        if not isinstance(dataset, h5py.Dataset):
            raise TypeError(f"{dataset.name} is not a dataset")
        return dataset[()]


def _members(group: h5py.Group) -> list[tuple[str, h5py.Group]]:
    """The subgroups of ``group`` by name, an error naming the one that cannot be opened."""
    with _reading(group.name):
        names = list(group.keys())
    return [(name, _group(group, name)) for name in names]


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _height(value: Any) -> float | None:
    value = float(value)
    return None if np.isnan(value) else value


def _read_parameters(group: h5py.Group) -> tuple[ocp.Robot, ocp.Step]:
    robot_group, step_group = _group(group, "robot"), _group(group, "step")
    with _reading(robot_group.name):
        robot = ocp.Robot(**{k: (_text(v) if k == "friction" else float(v))
                             for k, v in robot_group.attrs.items()})
    with _reading(step_group.name):
        step = ocp.Step(**{k: float(v) for k, v in step_group.attrs.items()})
    return robot, step


def _read_solution(group: h5py.Group) -> ocp.Solution:
    robot, step = _read_parameters(group)
    mesh, w, lam_w, lam_g = (_array(group, key) for key in ("mesh", "w", "lam_w", "lam_g"))
    rows = _array(group, "stages")
    with _reading(group.name):
        interval_error = _array(group, "interval_error") if "interval_error" in group else None
        constraint_max = _array(group, "constraint_max") if "constraint_max" in group else None
    with _reading(_path(group, "stages")):
        stages = tuple(ocp.Stage(float(row[0]), _text(status), int(row[1]), float(row[2]))
                       for row, status in zip(rows, group["stages"].attrs["status"], strict=True))
    with _reading(group.name):
        a = group.attrs
        problem = ocp.transcription(mesh, _text(a["scheme"]), int(a["degree"]), robot.friction,
                                    int(a["constraint_points"]),
                                    json.loads(_text(a["ipopt_options"])))
        return ocp.Solution(
            success=bool(a["success"]), status=_text(a["status"]),
            # files written before ``converged`` was stored: it is Ipopt's success status
            converged=(bool(a["converged"]) if "converged" in a
                       else _text(a["status"]) == _IPOPT_SUCCESS),
            energy=float(a["energy"]),
            torque_change=float(a["torque_change"]), cost=_text(a["cost"]),
            height=_height(a["height"]),
            periodic_vertical_velocity=bool(a["periodic_vertical_velocity"]),
            iterations=int(a["iterations"]), solve_time=float(a["solve_time_s"]),
            build_time=float(a["build_time_s"]), stages=stages, robot=robot, step=step,
            transcription=problem, w=w, lam_w=lam_w, lam_g=lam_g,
            interval_error=interval_error, constraint_max=constraint_max)


def _read_ga(group: h5py.Group) -> Any:
    robot, step = _read_parameters(group)
    data = {key: _array(group, key) for key in (
        "bounds_lower", "bounds_upper", "bounds_free", "genes", "history", "constraint_max",
        "population", "population_costs")}
    with _reading(_path(group, "genes")):
        gene_names = tuple(_text(n) for n in group["genes"].attrs["names"])
    with _reading(group.name):
        a = group.attrs
        bounds = ga.GeneBounds(data["bounds_lower"], data["bounds_upper"], data["bounds_free"])
        return ga.Result(
            genes=data["genes"], gene_names=gene_names, cost=_text(a["cost"]),
            value=float(a["value"]), energy=float(a["energy"]),
            torque_change=float(a["torque_change"]), penalty=float(a["penalty"]),
            history=data["history"], evaluations=int(a["evaluations"]),
            wall_time=float(a["wall_time_s"]), success=bool(a["success"]),
            constraint_max=data["constraint_max"], height=_height(a["height"]), robot=robot,
            step=step, seed=int(a["seed"]), exact_sign=bool(a["exact_sign"]), bounds=bounds,
            population=data["population"], population_costs=data["population_costs"])


def _read_run(group: h5py.Group) -> Any:
    with _reading(group.name):
        collocation = "mesh" in group
    return _read_solution(group) if collocation else _read_ga(group)


def _read_comparison(group: h5py.Group) -> Comparison:
    names = tuple(_text(n) for n in _array(group, "names"))
    energy, torque, success, reductions = {}, {}, {}, {}
    for method in METHODS:
        sub = _group(group, method)
        energy[method] = _array(sub, "energy")
        torque[method] = _array(sub, "torque_change")
        success[method] = _array(sub, "success").astype(bool)
        with _reading(sub.name):
            reductions[method] = Reductions(float(sub.attrs["reduction_vs_torque_change"]),
                                            float(sub.attrs["reduction_vs_constant_height"]),
                                            _text(sub.attrs["best_height"]))
    with _reading(group.name):
        return Comparison(names, energy, torque, success, reductions,
                          float(group.attrs["paper_reduction_vs_torque_change"]),
                          float(group.attrs["paper_reduction_vs_constant_height"]))


def _float_attrs(group: h5py.Group) -> dict[str, float]:
    with _reading(group.name):
        return {k: float(v) for k, v in group.attrs.items()}


def _read_crossval(group: h5py.Group) -> CrossValidation:
    r = _group(group, "refinement")
    genes, constraint_max = _array(r, "genes"), _array(r, "constraint_max")
    with _reading(r.name):
        ra = r.attrs
        refinement = ga.GeneRefinement(
            genes=genes, cost=_text(ra["cost"]), objective=float(ra["objective"]),
            start_objective=float(ra["start_objective"]), energy=float(ra["energy"]),
            torque_change=float(ra["torque_change"]), nlp_objective=float(ra["nlp_objective"]),
            status=_text(ra["status"]), success=bool(ra["success"]),
            iterations=int(ra["iterations"]), rounds=int(ra["rounds"]),
            constraint_max=constraint_max, solve_time=float(ra["solve_time_s"]))
    values, gaps = _float_attrs(_group(group, "values")), _float_attrs(_group(group, "gaps"))
    metrics = {name: _float_attrs(sub) for name, sub in _members(_group(group, "metrics"))}
    ga_result, free = _read_ga(_group(group, "ga")), _read_solution(_group(group, "free"))
    with _reading(group.name):
        return CrossValidation(
            cost=_text(group.attrs["cost"]), values=values, gaps=gaps, metrics=metrics,
            order_ok=bool(group.attrs["order_ok"]), message=_text(group.attrs["message"]),
            ga_result=ga_result, refinement=refinement, free=free)


def _read_sensitivity(group: h5py.Group) -> Sensitivity:
    by_method = {m: _group(group, m) for m in METHODS}
    with _reading(group.name):
        return Sensitivity(
            labels=tuple(_text(v) for v in _array(group, "labels")),
            friction=tuple(_text(v) for v in _array(group, "friction")),
            pinion_radius=tuple(float(v) for v in _array(group, "pinion_radius")),
            gene_ranges=tuple(_text(v) for v in _array(group, "gene_ranges")),
            reduction_vs_torque_change={m: _array(sub, "reduction_vs_torque_change")
                                        for m, sub in by_method.items()},
            reduction_vs_constant_height={m: _array(sub, "reduction_vs_constant_height")
                                          for m, sub in by_method.items()},
            best_height={m: tuple(_text(v) for v in _array(sub, "best_height"))
                         for m, sub in by_method.items()})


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


def _locate_damage(image: bytes) -> str | None:
    """HDF5 path of the first object that fails to open or whose data fail their checksum.

    Only object headers and dataset data are read (all checksummed in files written by
    :func:`save`), never an attribute or variable-length data, whose parsing can go astray on
    damaged bytes.
    """
    def walk(group: h5py.Group) -> str | None:
        try:
            names = sorted(group.keys())
        except READ_ERRORS:
            return group.name
        for name in names:
            path = _path(group, name)
            try:
                child = group[name]
                if isinstance(child, h5py.Dataset):
                    child[()]
                    continue
            except READ_ERRORS:
                return path
            if isinstance(child, h5py.Group):
                found = walk(child)
                if found is not None:
                    return found
        return None

    try:
        with h5py.File(io.BytesIO(image), "r") as handle:
            return walk(handle)
    except READ_ERRORS:
        return None


def _verify(source: Path, image: bytes) -> None:
    """Check the SHA-256 and size of the user block; :class:`NotOurFile` if they do not match.

    Files without the checksum header (written before it, or by another program) pass.
    """
    if not image.startswith(CHECKSUM_MAGIC):
        return
    fields = dict(line.split(b" ", 1) for line in
                  image[len(CHECKSUM_MAGIC):USERBLOCK_SIZE].rstrip(b"\0").splitlines()
                  if b" " in line)
    expected, size = fields.get(b"sha256", b"").decode("ascii", "replace"), fields.get(b"size")
    if len(expected) != 64 or size is None or not size.isdigit():
        raise NotOurFile(f"{str(source)!r} is damaged: its checksum header (the first "
                         f"{USERBLOCK_SIZE} bytes) cannot be read")
    body = memoryview(image)[USERBLOCK_SIZE:]
    if len(body) != int(size):
        raise NotOurFile(f"{str(source)!r} is damaged: it has {len(image)} bytes, written with "
                         f"{USERBLOCK_SIZE + int(size)} (truncated or appended to)")
    if hashlib.sha256(body).hexdigest() != expected:
        where = _locate_damage(image)
        detail = f"; the first damaged object is {where}" if where else ""
        raise NotOurFile(f"{str(source)!r} is damaged: its content does not match the SHA-256 "
                         f"written with it (changed or corrupted since it was written){detail}")


def _open(source: Path, image: bytes) -> h5py.File:
    """Open the bytes ``image`` of ``source``; :class:`NotOurFile` if they are not HDF5."""
    try:
        return h5py.File(io.BytesIO(image), "r")
    except READ_ERRORS as error:
        if HDF5_SIGNATURE in (image[:8], image[USERBLOCK_SIZE:USERBLOCK_SIZE + 8]):
            raise NotOurFile(f"{str(source)!r} is a damaged HDF5 file ({error})") from None
        raise NotOurFile(f"{str(source)!r} is not an HDF5 file ({error})") from None


def _read_file(source: Path, handle: h5py.File) -> Results:
    with _reading("/"):
        format_name, version = handle.attrs.get("format", ""), handle.attrs.get("format_version")
    if _text(format_name) != FORMAT:
        raise NotOurFile(f"{str(source)!r} is not a prismatic-biped results file "
                         f"(no format attribute {FORMAT!r})")
    if version != FORMAT_VERSION:
        raise NotOurFile(f"{str(source)!r} has format_version {_text(version)}: this version of "
                         f"prismatic-biped reads {FORMAT_VERSION}")
    with _reading("/"):
        attributes = {k: (_text(v) if isinstance(v, (bytes, str)) else v)
                      for k, v in handle.attrs.items()}
    robot, step = _read_parameters(handle)
    runs = {(method, name): _read_run(group) for method, methods in _members(_group(handle, "runs"))
            for name, group in _members(methods)}
    with _reading("/"):
        present = {key for key in ("comparison", "crossval", "sensitivity") if key in handle}
    comparison = _read_comparison(_group(handle, "comparison")) if "comparison" in present else None
    crossval = ({cost: _read_crossval(group)
                 for cost, group in _members(_group(handle, "crossval"))}
                if "crossval" in present else {})
    study = (_read_sensitivity(_group(handle, "sensitivity")) if "sensitivity" in present
             else None)
    return Results(attributes, robot, step, runs, comparison, crossval, study)


def load(path: str | os.PathLike) -> Results:
    """Read a file written by :func:`save` back into result objects.

    The file is read once into memory; its SHA-256 is checked before HDF5 parses it, and HDF5
    checks the checksums of the metadata and data it reads (files written before checksums were
    added load as before).

    Raises
    ------
    FileNotFoundError
        No such file.
    PermissionError
        The file cannot be read.
    NotOurFile
        The file is not HDF5, not a prismatic-biped results file, of another format version, or
        damaged or incomplete (a failed checksum, an unreadable or missing object): the message
        names the file and, where known, the HDF5 path of the damaged object.
    """
    source = Path(path)
    if not source.is_file():
        raise FileNotFoundError(f"no results file {str(source)!r}")
    image = source.read_bytes()  # a PermissionError is not "not ours"
    _verify(source, image)
    handle = _open(source, image)
    try:
        with handle:
            return _read_file(source, handle)
    except _Damaged as damage:
        raise NotOurFile(f"{str(source)!r} is damaged or incomplete: cannot read {damage.where} "
                         f"({type(damage.error).__name__}: {damage.error})") from None
