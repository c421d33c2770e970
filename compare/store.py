"""One HDF5 file for every result, written atomically, and read back into the same objects.

The file is built in memory and then written by :func:`compare.atomic.atomic_write_bytes`, so a
full disk or an interrupted run leaves an older file as it was and no temporary file behind.

Damage is detected, not loaded: the first 512 bytes (an HDF5 user block, which HDF5 readers skip)
hold the SHA-256 and size of the rest of the file, checked by :func:`load` before HDF5 parses
anything; every non-scalar dataset also carries a Fletcher-32 checksum and the HDF5 metadata
(object headers, attributes, indexes) their own (HDF5 1.10 object formats), which name the
damaged object. Text datasets are fixed-length UTF-8, so that they can be checksummed. Files
written before these checksums load as before.

What goes where is written once, as one :class:`Layout` per result class (``SOLUTION``,
``GA_RESULT``, ``REFINEMENT``, ``CROSSVAL``, ``COMPARISON``, ``SENSITIVITY``, ``REPRODUCTION``,
``RESULTS`` ...): for every field of the class (:func:`dataclasses.fields`), whether it is an
attribute, a dataset, a nested object or stored by its own rule. :func:`save` and :func:`load`
both walk these tables; scalars and arrays are converted by the field's annotation. The layout
(documented in docs/file-format.md):

- root attributes ``format``, ``format_version``, ``created`` (ISO 8601), ``package_version``,
  ``casadi_version``, ``command``;
- ``robot/``, ``step/``: every field as an attribute (SI);
- ``runs/<method>/<name>/``: one trajectory result (``method`` ``ga`` or ``collocation``);
- ``comparison/`` (with ``comparison/<method>/``), ``crossval/<cost>/``, ``sensitivity/``.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import io
import json
import math
import os
import posixpath
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping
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
from ocp.checks import check_int

from .atomic import atomic_write_bytes
from .crossval import CrossValidation
from .reproduction import (METHODS, Comparison, Reductions, RefinedComparison, Reproduction,
                           Sensitivity, comparison_preset, height_name)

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


class NotOurFile(ValueError):
    """The file is not a prismatic-biped results file (or not HDF5 at all), or it is damaged."""


class ResultsFileChanged(UserWarning):
    """The results file changed on disk since the run began (another process wrote it?)."""


class _NotGiven:
    def __repr__(self) -> str:
        return "<not given>"


_NOT_GIVEN = _NotGiven()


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
    consistent : Reproduction or None
        The reproduction on the consistent problem (``consistent/``), if the file has one.
    refined : RefinedComparison or None
        The GA's runs refined (``refined/``), if the file has them.
    """

    attributes: dict[str, Any]
    robot: ocp.Robot
    step: ocp.Step
    runs: dict[tuple[str, str], Any] = field(default_factory=dict)
    comparison: Comparison | None = None
    crossval: dict[str, CrossValidation] = field(default_factory=dict)
    sensitivity: Sensitivity | None = None
    consistent: Reproduction | None = None
    refined: RefinedComparison | None = None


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


# ---------------------------------------------------------------- read errors name the object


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


def _member(parent: h5py.Group, key: str, kind: type) -> Any:
    """``parent[key]``, which must be a ``kind`` (group or dataset), an error naming its path."""
    with _reading(_path(parent, key)):
        member = parent[key]
        if not isinstance(member, kind):
            raise TypeError(f"{member.name} is not a {kind.__name__.lower()}")
        return member


def _group(parent: h5py.Group, key: str) -> h5py.Group:
    """``parent[key]``, a group, an error naming its path."""
    return _member(parent, key, h5py.Group)


def _array(group: h5py.Group, key: str) -> Any:
    """The whole dataset ``group[key]`` (checksum verified by HDF5), an error naming its path."""
    dataset = _member(group, key, h5py.Dataset)
    with _reading(dataset.name):
        return dataset[()]


def _members(group: h5py.Group) -> list[tuple[str, h5py.Group]]:
    """The subgroups of ``group`` by name, an error naming the one that cannot be opened."""
    with _reading(group.name):
        names = list(group.keys())
    return [(name, _group(group, name)) for name in names]


# ---------------------------------------------------------------- the mapping


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _height(value: Any) -> float | None:
    value = float(value)
    return None if np.isnan(value) else value


SCALARS: dict[str, Callable[[Any], Any]] = {
    "bool": bool, "int": int, "float": float, "str": _text, "float | None": _height}
"""Field annotations stored as an attribute, and how a read value becomes one (``None`` is NaN)."""

ARRAYS: dict[str, Callable[[Any], Any]] = {
    "np.ndarray": lambda data: data, "np.ndarray | None": lambda data: data,
    "tuple[str, ...]": lambda data: tuple(_text(v) for v in data),
    "tuple[float, ...]": lambda data: tuple(float(v) for v in data)}
"""Field annotations stored as a dataset, and how the read data become one."""


def _convert(table: dict[str, Callable[[Any], Any]], annotation: str) -> Callable[[Any], Any]:
    try:
        return table[annotation]
    except KeyError:
        raise TypeError(f"no HDF5 conversion for a field annotated {annotation!r}: allowed "
                        f"{sorted(table)}") from None


def _element(annotation: str) -> str:
    """``"dict[str, X]" -> "X"``."""
    if not (annotation.startswith("dict[str, ") and annotation.endswith("]")):
        raise TypeError(f"expected a field annotated dict[str, ...], not {annotation!r}")
    return annotation[len("dict[str, "):-1]


class Spec:
    """How one field is stored in a group under ``key`` (its HDF5 name)."""

    name: str | None = None
    """HDF5 name, when it is not the field's name."""

    def check(self, annotation: str) -> None:
        """``TypeError`` if a field with this annotation cannot be stored so."""

    def present(self, group: h5py.Group, key: str) -> bool:
        """Whether the file holds the field (a field with a default may be absent)."""
        with _reading(group.name):
            return key in group

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        raise NotImplementedError

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        raise NotImplementedError


@dataclass(frozen=True)
class Layout:
    """Where every field of one result class is stored in its group (see :func:`layout`).

    Attributes
    ----------
    cls : type
        The dataclass.
    specs : dict of str to Spec
        One per field, in field order.
    derived : callable, optional
        ``item -> {attribute: value}``: attributes for readers of the file (e.g. ``wall_time_s``),
        never read back.
    trajectory : bool
        The item has ``sample(n)``: its samples are stored as datasets too (attribute ``units``).
    """

    cls: type
    specs: dict[str, Spec]
    derived: Callable[[Any], dict[str, Any]] | None = None
    trajectory: bool = False


def layout(cls: type, *, rest: Spec | None = None, derived: Callable[[Any], dict[str, Any]] |
           None = None, trajectory: bool = False, **specs: Spec) -> Layout:
    """The :class:`Layout` of ``cls``: ``specs`` by field name, ``rest`` for the fields not named.

    Annotations are read as written (``"float | None"``, ``"np.ndarray"``): the project's
    modules use ``from __future__ import annotations``.

    Raises
    ------
    TypeError
        A field has no spec, a spec names no field, or a field's annotation cannot be stored as
        its spec says (checked when the module is imported, so a new field cannot be forgotten).
    """
    fields = dataclasses.fields(cls)
    unknown = set(specs) - {f.name for f in fields}
    if unknown:
        raise TypeError(f"{cls.__name__} has no field {sorted(unknown)}")
    table = {f.name: specs.get(f.name, rest) for f in fields}
    for f in fields:
        spec = table[f.name]
        if spec is None:
            raise TypeError(f"{cls.__name__}.{f.name} has no place in the results file")
        try:
            spec.check(f.type)
        except TypeError as error:
            raise TypeError(f"{cls.__name__}.{f.name}: {error}") from None
    return Layout(cls, table, derived, trajectory)


def _write(group: h5py.Group, item: Any, table: Layout, samples: int) -> None:
    """Store ``item`` in ``group`` by ``table`` (and its samples, for a trajectory)."""
    for name, spec in table.specs.items():
        spec.write(group, spec.name or name, getattr(item, name), samples)
    if table.derived is not None:
        _attrs(group, table.derived(item))
    if table.trajectory:
        for key, values in item.sample(samples).items():
            _dataset(group, key, values).attrs["units"] = ocp.SAMPLE_UNITS[key]


def _has_default(f: dataclasses.Field) -> bool:
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING


def _read(group: h5py.Group, table: Layout) -> Any:
    """The object stored in ``group`` by ``table``; a field with a default may be absent."""
    values = {}
    for f in dataclasses.fields(table.cls):
        spec = table.specs[f.name]
        key = spec.name or f.name
        if _has_default(f) and not spec.present(group, key):
            continue
        values[f.name] = spec.read(group, key, f.type)
    with _reading(group.name):
        return table.cls(**values)


def _attrs(group: h5py.Group, values: dict[str, Any]) -> None:
    for key, value in values.items():
        group.attrs[key] = np.nan if value is None else value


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


@dataclass(frozen=True)
class Attr(Spec):
    """An attribute of the group (``None`` stored as NaN).

    ``missing(group)`` gives the value for files written before the field was stored.
    """

    name: str | None = None
    missing: Callable[[h5py.Group], Any] | None = None

    def check(self, annotation: str) -> None:
        _convert(SCALARS, annotation)

    def present(self, group: h5py.Group, key: str) -> bool:
        with _reading(group.name):
            return key in group.attrs

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        _attrs(group, {key: value})

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with _reading(group.name):
            if self.missing is not None and key not in group.attrs:
                return self.missing(group)
            return _convert(SCALARS, annotation)(group.attrs[key])


@dataclass(frozen=True)
class Data(Spec):
    """A dataset of the group, with constant attributes ``attrs`` (units, names); ``None`` is
    not stored."""

    name: str | None = None
    attrs: Mapping[str, Any] = field(default_factory=dict)

    def check(self, annotation: str) -> None:
        _convert(ARRAYS, annotation)

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        if value is not None:
            _dataset(group, key, value).attrs.update(self.attrs)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        data = _array(group, key)
        with _reading(_path(group, key)):
            return _convert(ARRAYS, annotation)(data)


@dataclass(frozen=True)
class Group(Spec):
    """A nested object in a subgroup, stored by its own layout (``None`` is not stored)."""

    table: Layout
    name: str | None = None

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        if value is not None:
            _write(group.create_group(key), value, self.table, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        return _read(_group(group, key), self.table)


@dataclass(frozen=True)
class Inline(Spec):
    """A nested object whose fields are stored in this same group, by its own layout."""

    table: Layout

    def present(self, group: h5py.Group, key: str) -> bool:
        return True

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        _write(group, value, self.table, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        return _read(group, self.table)


@dataclass(frozen=True)
class _Values(Spec):
    """A ``dict`` of str to values, each stored by ``spec``."""

    spec: Spec

    def check(self, annotation: str) -> None:
        self.spec.check(_element(annotation))


@dataclass(frozen=True)
class ByMethod(_Values):
    """A ``dict`` over :data:`METHODS`: each value stored by ``spec`` in the subgroup
    ``<method>/``."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        for method in METHODS:
            self.spec.write(group.require_group(method), key, value[method], samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        return {method: self.spec.read(_group(group, method), key, _element(annotation))
                for method in METHODS}


@dataclass(frozen=True)
class Floats(Spec):
    """A ``dict`` of str to float, as the attributes of a subgroup."""

    def check(self, annotation: str) -> None:
        if annotation != "dict[str, float]":
            raise TypeError(f"expected dict[str, float], not {annotation!r}")

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        _attrs(group.create_group(key), value)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        sub = _group(group, key)
        with _reading(sub.name):
            return {k: float(v) for k, v in sub.attrs.items()}


@dataclass(frozen=True)
class Each(_Values):
    """A ``dict`` of str to values stored by ``spec``, one entry per key, in a subgroup."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        sub = group.require_group(key)
        for name, item in value.items():
            self.spec.write(sub, name, item, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        sub = _group(group, key)
        with _reading(sub.name):
            names = list(sub.keys())
        return {name: self.spec.read(sub, name, _element(annotation)) for name in names}


@dataclass(frozen=True)
class Table(Spec):
    """A tuple of one dataclass as one dataset: its numeric fields the columns (attribute
    ``columns``), each text field an attribute with one entry per row."""

    cls: type

    def _columns(self) -> tuple[list[dataclasses.Field], list[dataclasses.Field]]:
        fields = dataclasses.fields(self.cls)
        return ([f for f in fields if f.type != "str"], [f for f in fields if f.type == "str"])

    def check(self, annotation: str) -> None:
        for f in dataclasses.fields(self.cls):
            _convert(SCALARS, f.type)

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        numbers, texts = self._columns()
        dataset = _dataset(group, key, np.array([[getattr(row, f.name) for f in numbers]
                                                 for row in value]))
        dataset.attrs["columns"] = [f.name for f in numbers]
        for f in texts:
            dataset.attrs[f.name] = [getattr(row, f.name) for row in value]

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        numbers, texts = self._columns()
        data = _array(group, key)
        with _reading(_path(group, key)):
            rows = [{f.name: SCALARS[f.type](v) for f, v in zip(numbers, row, strict=True)}
                    for row in data]
            for f in texts:
                for row, v in zip(rows, group[key].attrs[f.name], strict=True):
                    row[f.name] = _text(v)
            return tuple(self.cls(**row) for row in rows)


class Skip(Spec):
    """Not stored with the object (the file's ``robot/`` and ``step/`` are the first item's)."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        pass


class Transcription(Spec):
    """The NLP of a :class:`ocp.Solution`: attributes ``scheme``, ``degree``, ``intervals``,
    ``constraint_points``, ``ipopt_options`` (JSON) and the dataset ``mesh``; read back as the
    cached :func:`ocp.transcription` of that shape and the run's friction argument."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        _attrs(group, {"scheme": value.collocation.scheme, "degree": value.collocation.degree,
                       "intervals": value.intervals, "constraint_points": value.constraint_points,
                       "ipopt_options": json.dumps(value.ipopt_options)})
        _dataset(group, "mesh", value.mesh).attrs["units"] = "1 (fraction of T)"
        if value.phases is not None:   # exact friction: the sign and the mesh nodes per phase
            _dataset(group, "phase_signs", np.array(value.phases.signs, dtype=np.int64))
            _dataset(group, "phase_nodes", np.array(value.phases.nodes, dtype=np.int64))

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        mesh = _array(group, "mesh")
        robot = _read(_group(group, "robot"), ROBOT)
        phases = None
        if "phase_signs" in group:
            phases = ocp.collocation.Phases(
                tuple(int(v) for v in _array(group, "phase_signs")),
                tuple(int(v) for v in _array(group, "phase_nodes")))
        with _reading(group.name):
            a = group.attrs
            return ocp.transcription(mesh, _text(a["scheme"]), int(a["degree"]), robot.friction,
                                     int(a["constraint_points"]),
                                     json.loads(_text(a["ipopt_options"])),
                                     ocp.imposed_constraints(robot), phases)


class GeneNames(Spec):
    """``ga.Result.gene_names``: the attributes ``names`` and ``units`` of the dataset ``genes``."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        genes = group["genes"]
        genes.attrs["names"] = list(value)
        genes.attrs["units"] = [ga.GENE_UNITS[name] for name in value]

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with _reading(_path(group, "genes")):
            return tuple(_text(name) for name in group["genes"].attrs["names"])


class Runs(Spec):
    """``dict`` of ``(method, name)`` to result: ``runs/<method>/<name>/`` by the method's layout
    (:data:`RUN_LAYOUTS`)."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        runs = group.require_group(key)
        for (method, name), result in value.items():
            if method_of(result) != method:
                raise ValueError(f"runs[({method!r}, {name!r})] is a {type(result).__name__}: "
                                 f"method {method_of(result)!r}")
            Group(RUN_LAYOUTS[method]).write(runs.require_group(method), name, result, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        runs = {}
        for method, methods in _members(_group(group, key)):
            with _reading(methods.name):
                table = RUN_LAYOUTS[method]
            for name, run in _members(methods):
                runs[(method, name)] = _read(run, table)
        return runs


class RootAttributes(Spec):
    """The root attributes of a file as read (written by :func:`save` itself)."""

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with _reading("/"):
            return {k: (_text(v) if isinstance(v, (bytes, str)) else v)
                    for k, v in group.attrs.items()}


# ---------------------------------------------------------------- the layout of every class


ATTR, DATA = Attr(), Data()

ROBOT = layout(ocp.Robot, rest=ATTR, contact_margin=Attr(missing=lambda group: 0.0),
               ankle_torque_max=Attr(missing=lambda group: math.inf),
               prismatic_torque_max=Attr(missing=lambda group: math.inf))
"""``robot/``; files written before the ground-force margin and the actuator limits existed
solved the paper's problem, which has neither (0 and ``inf``)."""
STEP = layout(ocp.Step, rest=ATTR)

SOLUTION = layout(
    ocp.Solution, rest=ATTR, trajectory=True,
    converged=Attr(missing=lambda group: _text(group.attrs["status"]) == _IPOPT_SUCCESS),
    solve_time=Attr("solve_time_s"), build_time=Attr("build_time_s"), stages=Table(ocp.Stage),
    robot=Group(ROBOT), step=Group(STEP), transcription=Transcription(), w=DATA, lam_w=DATA,
    lam_g=DATA, interval_error=DATA, constraint_max=Data(attrs={"names": list(ocp.CONSTRAINTS)}),
    direction_max=Attr("friction_direction_max"), local_optima=Table(ocp.solution.LocalOptimum),
    derived=lambda s: {"wall_time_s": s.solve_time + s.build_time})
"""``runs/collocation/<name>/``; files without ``converged`` take Ipopt's success status."""

GA_RESULT = layout(
    ga.Result, rest=ATTR, trajectory=True, genes=DATA, gene_names=GeneNames(),
    history=Data(attrs={"columns": list(ga.Result.history_columns)}), wall_time=Attr("wall_time_s"),
    constraint_max=DATA, robot=Group(ROBOT), step=Group(STEP),
    bounds=Inline(layout(ga.GeneBounds, lower=Data("bounds_lower"), upper=Data("bounds_upper"),
                         free=Data("bounds_free"))),
    population=DATA, population_costs=DATA,
    periodic_vertical_velocity=Attr(missing=lambda group: False),
    optimizer=Attr(missing=lambda group: "ga"),
    derived=lambda r: {"status": "feasible" if r.success else "constraints violated",
                       "population_size": r.population.shape[0],
                       "generations": r.history.shape[0]})
"""``runs/ga/<name>/``; files without ``preset`` were written from the paper's, files without
``periodic_vertical_velocity`` by the GA that had only the cubic ``y`` (``False``), files
without ``optimizer`` hold the paper's GA (``"ga"``; ``"cmaes"`` is CMA-ES on the same genes)."""

RUN_LAYOUTS = {"ga": GA_RESULT, "collocation": SOLUTION}
"""The layout of ``runs/<method>/``."""

REFINEMENT = layout(ga.GeneRefinement, rest=ATTR, genes=Data(attrs={"names": list(ga.GENE_NAMES)}),
                    constraint_max=DATA, solve_time=Attr("solve_time_s"),
                    exact_sign=Attr(missing=lambda group: False),
                    periodic_vertical_velocity=Attr(missing=lambda group: False))
"""``refinement/`` of a cross-validation; files without ``exact_sign`` and
``periodic_vertical_velocity`` come from the refinement that had neither (``False``)."""

CROSSVAL = layout(CrossValidation, rest=ATTR, values=Floats(), gaps=Floats(),
                  metrics=Each(Floats()), refinement=Group(REFINEMENT),
                  ga_result=Group(GA_RESULT, "ga"), free=Group(SOLUTION),
                  cmaes=Group(GA_RESULT))
"""``crossval/<cost>/``; files written before CMA-ES was added have no ``cmaes/`` (read as
``None``, and no ``cmaes`` entry in ``values``, ``gaps``, ``metrics``)."""

COMPARISON = layout(
    Comparison, rest=ATTR, names=DATA,
    paper_best_height=Attr(missing=lambda group: float(
        comparison_preset("paper")["paper_best_height"])),
    energy=ByMethod(Data(attrs={"units": "N^2 m^2 s"})),
    torque_change=ByMethod(Data(attrs={"units": "N^2 m^2/s"})), success=ByMethod(DATA),
    reductions=ByMethod(Inline(layout(
        Reductions, vs_torque_change=Attr("reduction_vs_torque_change"),
        vs_constant_height=Attr("reduction_vs_constant_height"), best_height=ATTR))))
"""``comparison/``, one subgroup per method; files without ``paper_best_height`` were shown
with the paper preset's."""

REFINED = layout(RefinedComparison, rest=ATTR, names=DATA,
                 energy=Data(attrs={"units": "N^2 m^2 s"}), success=DATA,
                 torque_change_energy=Attr("torque_change_energy"),
                 reductions=Inline(layout(
                     Reductions, vs_torque_change=Attr("reduction_vs_torque_change"),
                     vs_constant_height=Attr("reduction_vs_constant_height"), best_height=ATTR)))
"""``refined/``: the GA's runs refined by ``ga.refine`` and their reductions (files without it
read ``None``)."""

SENSITIVITY = layout(Sensitivity, rest=ByMethod(DATA), labels=DATA, friction=DATA,
                     pinion_radius=Data(attrs={"units": "m"}), gene_ranges=DATA)
"""``sensitivity/``, one subgroup per method."""

CONSISTENT = layout(Reproduction, robot=Group(ROBOT), step=Group(STEP), runs=Runs(),
                    comparison=Group(COMPARISON), crossval=Each(Group(CROSSVAL)),
                    sensitivity=Group(SENSITIVITY), wall_time=Attr("wall_time_s"),
                    consistent=Skip(), refined=Group(REFINED))
"""``consistent/``: the reproduction on the consistent problem, with its own robot and step."""

REPRODUCTION = layout(Reproduction, robot=Skip(), step=Skip(), runs=Runs(),
                      comparison=Group(COMPARISON), crossval=Each(Group(CROSSVAL)),
                      sensitivity=Group(SENSITIVITY), wall_time=Attr("wall_time_s"),
                      consistent=Group(CONSISTENT), refined=Group(REFINED))
"""The root of a file holding a reproduction."""

RESULTS = layout(Results, attributes=RootAttributes(), robot=Group(ROBOT), step=Group(STEP),
                 **{name: REPRODUCTION.specs[name]
                    for name in ("runs", "comparison", "crossval", "sensitivity", "consistent",
                                 "refined")})
"""The root of any file, as :func:`load` reads it."""

STORABLE = (Reproduction, CrossValidation, ocp.Solution, ga.Result)
"""The types :func:`save` stores."""


def run_name(result: Any) -> str:
    """``energy``, ``torque_change`` or ``height_100mm`` ... from a result's cost and height."""
    if result.height is not None:
        return height_name(result.height)
    return result.cost


def method_of(result: Any) -> str:
    """``"ga"`` or ``"collocation"``: the ``runs/`` subgroup of a trajectory result."""
    for method, table in RUN_LAYOUTS.items():
        if isinstance(result, table.cls):
            return method
    raise ValueError(f"cannot store {type(result).__name__}: pass ocp.Solution, ga.Result, "
                     f"CrossValidation or Reproduction")


# ---------------------------------------------------------------- writing


def _check_items(items: tuple[Any, ...]) -> None:
    """``ValueError`` naming the first item that :func:`save` cannot store (nothing written)."""
    if not items:
        raise ValueError("save needs at least one result to store")
    for index, item in enumerate(items):
        if not isinstance(item, STORABLE):
            kind = type(item).__name__
            raise ValueError(f"save: cannot store {kind} (argument {index + 2}, items[{index}]):"
                             f" pass ocp.Solution, ga.Result, CrossValidation or Reproduction")


def new_image(command: str | None, build: Callable[[h5py.File], None]) -> bytes:
    """A complete results file built in memory: the root attributes, ``build(handle)``, the
    checksum user block (no disk is touched; every ``save*`` writes such an image atomically)."""
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", libver=LIBVER, userblock_size=USERBLOCK_SIZE) as handle:
        _attrs(handle, {"format": FORMAT, "format_version": FORMAT_VERSION,
                        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
                        "package_version": _version(), "casadi_version": casadi.__version__,
                        "command": command if command is not None else " ".join(sys.argv)})
        build(handle)
    image = bytearray(buffer.getbuffer())
    image[:USERBLOCK_SIZE] = _checksum_header(memoryview(image)[USERBLOCK_SIZE:])
    return bytes(image)


def target_in_existing_folder(path: str | os.PathLike) -> Path:
    """``path`` as a ``Path``; ``ValueError`` naming it when its folder does not exist (nothing
    is written)."""
    target = Path(path)
    if not target.parent.exists():
        raise ValueError(f"path = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    return target


def has_group(path: str | os.PathLike, name: str) -> bool:
    """Whether ``path`` is an HDF5 file with a top-level group ``name`` (``False`` if not HDF5;
    no checksum check)."""
    try:
        with h5py.File(path, "r") as handle:
            return name in handle
    except READ_ERRORS:  # not HDF5, or damaged: the loader names the damage
        return False


def _file_image(items: tuple[Any, ...], command: str | None, samples: int) -> bytes:
    """The complete HDF5 file of ``items``, built in memory (no disk is touched)."""
    first = items[0].free if isinstance(items[0], CrossValidation) else items[0]

    def build(handle: h5py.File) -> None:
        _write(handle.create_group("robot"), first.robot, ROBOT, samples)
        _write(handle.create_group("step"), first.step, STEP, samples)
        handle.create_group("runs")
        for item in items:
            if isinstance(item, Reproduction):
                _write(handle, item, REPRODUCTION, samples)
            elif isinstance(item, CrossValidation):
                Group(CROSSVAL).write(handle.require_group("crossval"), item.cost, item, samples)
            else:
                Runs().write(handle, "runs", {(method_of(item), run_name(item)): item}, samples)

    return new_image(command, build)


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
        Number of samples of each trajectory's datasets (at least 2).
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
        No item, an item of another type (naming its position and type), ``samples`` out of
        range, or no such folder; nothing is written then.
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
    samples = check_int("samples", samples, 2)
    target = target_in_existing_folder(path)
    image = _file_image(items, command, samples)
    check = None if isinstance(unchanged_since, _NotGiven) else _change_check(target,
                                                                               unchanged_since)
    return atomic_write_bytes(target, image, before_replace=check)


# ---------------------------------------------------------------- reading a file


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

    Files without a user block (written before the checksum header, or by another program)
    pass. A file whose HDF5 data begin after a user block is one of ours: if its header does not
    begin with :data:`CHECKSUM_MAGIC`, the header is damaged, and the file is refused.
    """
    if not image.startswith(CHECKSUM_MAGIC):
        if image[USERBLOCK_SIZE:USERBLOCK_SIZE + 8] == HDF5_SIGNATURE:
            raise NotOurFile(f"{str(source)!r} is damaged: its checksum header (the first "
                             f"{USERBLOCK_SIZE} bytes) does not begin as written")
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


def verified_image(path: str | os.PathLike) -> tuple[Path, bytes]:
    """The bytes of the results file at ``path``, its checksum header verified (:func:`_verify`).

    Returns
    -------
    source : Path
        ``path``, to name the file in errors.
    image : bytes
        The whole file.

    Raises
    ------
    FileNotFoundError
        No such file.
    NotOurFile
        ``path`` is a folder, or the checksum does not match.
    PermissionError
        The file cannot be read (a permission error is not "not ours").
    """
    source = Path(path)
    if source.is_dir():
        raise NotOurFile(f"{str(source)!r} is a folder, not a results file")
    if not source.is_file():
        raise FileNotFoundError(f"no results file {str(source)!r}")
    image = source.read_bytes()
    _verify(source, image)
    return source, image


def open_image(source: Path, image: bytes) -> h5py.File:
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
    return _read(handle, RESULTS)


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
        A folder; or the file is not HDF5, not a prismatic-biped results file, of another format
        version, or damaged or incomplete (a failed checksum, an unreadable or missing object):
        the message names the file and, where known, the HDF5 path of the damaged object.
    """
    source, image = verified_image(path)
    handle = open_image(source, image)
    try:
        with handle:
            return _read_file(source, handle)
    except _Damaged as damage:
        raise NotOurFile(f"{str(source)!r} is damaged or incomplete: cannot read {damage.where} "
                         f"({type(damage.error).__name__}: {damage.error})") from None


# ---------------------------------------------------------------- the gait library (library/)
#
# A file written by save_library holds the root attributes, robot/ and step/ (the seed's) like
# any results file, and the group library/ (layout in docs/file-format.md):
#
#   library/   attrs preset, intervals, degree, dense_repair, repair, ipopt_options (JSON),
#                    costs, wall_time_s; datasets lengths [m], durations [s]; robot/
#   library/<cost>/  per point (shape (nL, nT)): status ("solved", "failed", "" not yet),
#                    message, attempts, source (nL, nT, 2), wall_time_s, warm_iterations,
#                    warm_solve_time_s and compare.library.METRICS (NaN where not solved);
#                    points/<i>_<j>/ the optimum (runs/collocation layout, 101 samples);
#                    warm/<i>_<j>/ the solve on the library's mesh where the repair refined it;
#                    retry/<i>_<j>/ an unfinished point that failed an attempt (attrs
#                    candidate, tries, spent_s; last/ its last attempt: attrs status, message,
#                    source, attempts, wall_time_s; points/0/ and warm/0/ as above)

LIBRARY_SAMPLES = 101
"""Samples stored with each optimum of a library (its trajectory is its ``w``)."""

_POINT_IMAGES: Any = None
"""Each library point's groups as once written (``weakref.WeakKeyDictionary`` of Point to an
in-memory HDF5 file): a checkpoint copies them instead of sampling every optimum again."""


def _point_image(point: Any) -> h5py.File:
    """``point``'s ``solution`` and (if another) ``warm`` groups in an in-memory HDF5 file,
    written on first use and kept while the point lives (a Point is immutable)."""
    global _POINT_IMAGES
    if _POINT_IMAGES is None:
        import weakref

        _POINT_IMAGES = weakref.WeakKeyDictionary()
    image = _POINT_IMAGES.get(point)
    if image is None:
        image = h5py.File(io.BytesIO(), "w", libver=LIBVER)
        if point.solution is not None:
            _write(image.create_group("solution"), point.solution, SOLUTION, LIBRARY_SAMPLES)
        if point.warm is not None and point.warm is not point.solution:
            _write(image.create_group("warm"), point.warm, SOLUTION, LIBRARY_SAMPLES)
        _POINT_IMAGES[point] = image
    return image


def _copy_point(point: Any, points: h5py.Group, warm: h5py.Group, name: str) -> None:
    """Copy ``point``'s groups (:func:`_point_image`) to ``points/name`` and ``warm/name``."""
    image = _point_image(point)
    for key, target in (("solution", points), ("warm", warm)):
        if key in image:
            image.copy(image[key], target, name=name)


def library_image(library: Any, command: str | None) -> bytes:
    """The complete HDF5 file of a gait library, built in memory (no disk is touched)."""
    from .library.points import FAILED, METRICS, point_metrics

    # the root /step is the grid's first point, whichever points are solved (and in which order)
    step = ocp.Step(float(library.lengths[0]), float(library.durations[0]))
    shape = (library.lengths.size, library.durations.size)

    def build(handle: h5py.File) -> None:
        _write(handle.create_group("robot"), library.robot, ROBOT, 2)
        _write(handle.create_group("step"), step, STEP, 2)
        handle.create_group("runs")
        group = handle.create_group("library")
        settings = library.settings
        _attrs(group, {"preset": settings.preset, "intervals": settings.intervals,
                       "degree": settings.degree, "dense_repair": settings.dense_repair,
                       "repair": settings.repair,
                       "ipopt_options": json.dumps(dict(settings.ipopt_options)),
                       "costs": json.dumps(list(library.sweeps)),
                       "wall_time_s": library.wall_time})
        _dataset(group, "lengths", library.lengths).attrs["units"] = "m"
        _dataset(group, "durations", library.durations).attrs["units"] = "s"
        _write(group.create_group("robot"), library.robot, ROBOT, 2)
        for cost, sweep in library.sweeps.items():
            sub = group.create_group(cost)
            status = np.full(shape, "", dtype=object)
            message = np.full(shape, "", dtype=object)
            attempts = np.zeros(shape, dtype=np.int64)
            source = np.full(shape + (2,), -1, dtype=np.int64)
            numbers = {name: np.full(shape, np.nan) for name in
                       ("wall_time_s", "warm_iterations", "warm_solve_time_s", *METRICS)}
            points, warm = sub.create_group("points"), sub.create_group("warm")
            for (i, j), point in sorted(sweep.points.items()):
                status[i, j], message[i, j] = point.status, point.message
                attempts[i, j], source[i, j] = point.attempts, point.source
                numbers["wall_time_s"][i, j] = point.wall_time
                name = f"{i}_{j}"
                if point.warm is not None:
                    numbers["warm_iterations"][i, j] = point.warm.iterations
                    numbers["warm_solve_time_s"][i, j] = point.warm.solve_time
                _copy_point(point, points, warm, name)
                if point.solution is not None and point.status != FAILED:
                    for key, value in point_metrics(point.solution).items():
                        numbers[key][i, j] = value
            retry = sub.create_group("retry")
            for (i, j), waiting in sorted(sweep.pending.items()):
                entry = retry.create_group(f"{i}_{j}")
                _attrs(entry, {"candidate": waiting.candidate, "tries": waiting.tries,
                               "spent_s": waiting.spent})
                if waiting.last is not None:
                    _write_point(entry.create_group("last"), waiting.last)
            _dataset(sub, "status", status.astype(str))
            _dataset(sub, "message", message.astype(str))
            _dataset(sub, "attempts", attempts)
            _dataset(sub, "source", source)
            for key, values in numbers.items():
                _dataset(sub, key, values)

    return new_image(command, build)


def _write_point(group: h5py.Group, point: Any) -> None:
    """One :class:`compare.library.Point` in its own group (a retry's last attempt)."""
    _attrs(group, {"status": point.status, "message": point.message,
                   "source": np.asarray(point.source, dtype=np.int64),
                   "attempts": point.attempts, "wall_time_s": point.wall_time})
    _copy_point(point, group.create_group("points"), group.create_group("warm"), "0")


def _read_point(group: h5py.Group) -> Any:
    from .library.points import Point

    with _reading(group.name):
        a = group.attrs
        status, message = _text(a["status"]), _text(a["message"])
        source = tuple(int(v) for v in np.asarray(a["source"]))
        attempts, wall_time = int(a["attempts"]), float(a["wall_time_s"])
        has_solution, has_warm = "0" in group["points"], "0" in group["warm"]
    solution = _read(_group(_group(group, "points"), "0"), SOLUTION) if has_solution else None
    warm = _read(_group(_group(group, "warm"), "0"), SOLUTION) if has_warm else solution
    return Point(status, message, source, attempts, solution, warm, wall_time)


def _read_retries(sub: h5py.Group) -> dict[tuple[int, int], Any]:
    from .library.points import Retry

    with _reading(sub.name):
        if "retry" not in sub:        # written before the retry state was kept
            return {}
    pending = {}
    for name, entry in _members(_group(sub, "retry")):
        with _reading(entry.name):
            i, j = (int(v) for v in name.split("_"))
            a = entry.attrs
            candidate, tries, spent = int(a["candidate"]), int(a["tries"]), float(a["spent_s"])
            has_last = "last" in entry
        last = _read_point(_group(entry, "last")) if has_last else None
        pending[(i, j)] = Retry(candidate, tries, spent, last)
    return pending


def save_library(path: str | os.PathLike, library: Any, command: str | None = None) -> Path:
    """Write a :class:`compare.library.Library` to one HDF5 file, atomically (as :func:`save`).

    Raises
    ------
    ValueError
        No such folder (nothing written).
    OSError
        The file cannot be written; an older file at ``path`` is unchanged.
    """
    return atomic_write_bytes(target_in_existing_folder(path), library_image(library, command))


def is_library(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a results file holding a ``library/`` group (``False`` if not HDF5)."""
    return has_group(path, "library")


def load_library(path: str | os.PathLike) -> Any:
    """Read a library written by :func:`save_library` (checksums verified as by :func:`load`).

    Raises
    ------
    FileNotFoundError, PermissionError
    NotOurFile
        A folder, not a results file, damaged, or without a ``library/`` group.
    """
    from .library.points import Library, Point, Settings, Sweep

    source, image = verified_image(path)
    handle = open_image(source, image)
    try:
        with handle:
            _read_file(source, handle)  # the format checks
            if "library" not in handle:
                raise NotOurFile(f"{str(source)!r} holds no gait library (no library/ group)")
            group = _group(handle, "library")
            with _reading(group.name):
                a = group.attrs
                settings = Settings(_text(a["preset"]), int(a["intervals"]), int(a["degree"]),
                                    int(a["dense_repair"]), json.loads(_text(a["ipopt_options"])),
                                    # files written before the graded repair bisected
                                    _text(a["repair"]) if "repair" in a else "bisect")
                costs = json.loads(_text(a["costs"]))
                wall_time = float(a["wall_time_s"])
            lengths, durations = _array(group, "lengths"), _array(group, "durations")
            robot = _read(_group(group, "robot"), ROBOT)
            sweeps = {}
            for cost in costs:
                sub = _group(group, cost)
                status, message = _array(sub, "status"), _array(sub, "message")
                attempts, where, spent = (_array(sub, "attempts"), _array(sub, "source"),
                                          _array(sub, "wall_time_s"))
                points_group, warm_group = _group(sub, "points"), _group(sub, "warm")
                points = {}
                for i in range(lengths.size):
                    for j in range(durations.size):
                        state = _text(status[i, j])
                        if not state:
                            continue
                        name = f"{i}_{j}"
                        with _reading(points_group.name):
                            has_solution, has_warm = name in points_group, name in warm_group
                        solution = _read(_group(points_group, name), SOLUTION) \
                            if has_solution else None
                        warm = _read(_group(warm_group, name), SOLUTION) if has_warm \
                            else solution
                        points[(i, j)] = Point(state, _text(message[i, j]),
                                               (int(where[i, j, 0]), int(where[i, j, 1])),
                                               int(attempts[i, j]), solution, warm,
                                               float(spent[i, j]))
                sweeps[cost] = Sweep(cost, lengths, durations, points, _read_retries(sub))
            return Library(robot, settings, lengths, durations, sweeps, wall_time)
    except _Damaged as damage:
        raise NotOurFile(f"{str(source)!r} is damaged or incomplete: cannot read {damage.where} "
                         f"({type(damage.error).__name__}: {damage.error})") from None


def resume_library(path: str | os.PathLike, library: Any) -> Any:
    """``library`` (empty, as a sweep begins) with the finished points of the file at ``path``.

    Raises
    ------
    ValueError
        The file holds a library of another grid, robot, settings or costs (naming what differs).
    NotOurFile
        Not a library file, or damaged.
    """
    stored = load_library(path)
    differences = [name for name, same in (
        ("lengths", np.array_equal(stored.lengths, library.lengths)),
        ("durations", np.array_equal(stored.durations, library.durations)),
        ("robot", stored.robot == library.robot),
        ("settings", stored.settings == library.settings),
        ("costs", list(stored.sweeps) == list(library.sweeps))) if not same]
    if differences:
        raise ValueError(f"out = {str(path)!r} holds another library (its "
                         f"{', '.join(differences)} differ): resume with the same arguments, "
                         f"or write to another file")
    return stored
