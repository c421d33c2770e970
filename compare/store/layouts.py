"""The layout of every result class in a results file, and :func:`save` and :func:`load`.

What goes where is written once, as one :class:`~compare.store.mapping.Layout` per result class
(``SOLUTION``, ``GA_RESULT``, ``REFINEMENT``, ``CROSSVAL``, ``COMPARISON``, ``SENSITIVITY``,
``REPRODUCTION``, ``RESULTS`` ...). :func:`save` and :func:`load` both walk these tables. The
layout (documented in docs/file-format.md):

- root attributes ``format``, ``format_version``, ``created`` (ISO 8601), ``package_version``,
  ``casadi_version``, ``command``;
- ``robot/``, ``step/``: every field as an attribute (SI);
- ``runs/<method>/<name>/``: one trajectory result (``method`` ``ga`` or ``collocation``);
- ``comparison/`` (with ``comparison/<method>/``), ``crossval/<cost>/``, ``sensitivity/``.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

import ga
import ocp
from ocp.checks import check_int
from ocp.resting import resting_share

from ..atomic import atomic_write_bytes
from ..crossval import CrossValidation
from ..reproduction import (METHODS, Comparison, Reductions, RefinedComparison, Reproduction,
                            Sensitivity, height_name)
from .image import (FORMAT, FORMAT_VERSION, Fingerprint, NotOurFile, ResultsFileChanged,
                    fingerprint, new_image, open_image, replaceable, verified_image)
from .legacy import OLDER_VERSIONS, layout_for
from .mapping import (Attr, Damaged, Data, Each, Floats, Group, Inline, Layout, Skip, Spec, Table,
                      Values, as_text, element_of, layout, member_path, read_array, read_item,
                      reading, subgroup, subgroups, write_attrs, write_dataset, write_item)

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


# ---------------------------------------------------------------- the result classes' own specs


@dataclass(frozen=True)
class ByMethod(Values):
    """A ``dict`` over :data:`METHODS`: each value stored by ``spec`` in the subgroup
    ``<method>/``."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        for method in METHODS:
            self.spec.write(group.require_group(method), key, value[method], samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        return {method: self.spec.read(subgroup(group, method), key, element_of(annotation))
                for method in METHODS}


@dataclass(frozen=True)
class Transcription(Spec):
    """The NLP of a :class:`ocp.Solution`: attributes ``scheme``, ``degree``, ``intervals``,
    ``constraint_points``, ``ipopt_options`` (JSON) and the dataset ``mesh``; read back as the
    cached :func:`ocp.collocation.transcription` of that shape and the run's friction argument, the run's
    ``robot/`` read by ``robot``."""

    robot: Layout

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        write_attrs(group, {"scheme": value.collocation.scheme, "degree": value.collocation.degree,
                       "intervals": value.intervals, "constraint_points": value.constraint_points,
                       "ipopt_options": json.dumps(value.ipopt_options)})
        write_dataset(group, "mesh", value.mesh).attrs["units"] = "1 (fraction of T)"
        if value.phases is not None:   # exact friction: the sign and the mesh nodes per phase
            write_dataset(group, "phase_signs", np.array(value.phases.signs, dtype=np.int64))
            write_dataset(group, "phase_nodes", np.array(value.phases.nodes, dtype=np.int64))

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        mesh = read_array(group, "mesh")
        robot = read_item(subgroup(group, "robot"), self.robot)
        phases = None
        if "phase_signs" in group:
            phases = ocp.collocation.Phases(
                tuple(int(v) for v in read_array(group, "phase_signs")),
                tuple(int(v) for v in read_array(group, "phase_nodes")))
        with reading(group.name):
            a = group.attrs
            return ocp.collocation.transcription(mesh, as_text(a["scheme"]), int(a["degree"]), robot.friction,
                                     int(a["constraint_points"]),
                                     json.loads(as_text(a["ipopt_options"])),
                                     ocp.model.imposed_constraints(robot), phases)

    def nested(self, change: Callable[[Layout], Layout]) -> Spec:
        return Transcription(change(self.robot))


class GeneNames(Spec):
    """``ga.Result.gene_names``: the attributes ``names`` and ``units`` of the dataset ``genes``."""

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        genes = group["genes"]
        genes.attrs["names"] = list(value)
        genes.attrs["units"] = [ga.GENE_UNITS[name] for name in value]

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with reading(member_path(group, "genes")):
            return tuple(as_text(name) for name in group["genes"].attrs["names"])


@dataclass(frozen=True)
class Runs(Spec):
    """``dict`` of ``(method, name)`` to result: ``runs/<method>/<name>/`` by the method's layout
    in ``layouts`` (:data:`RUN_LAYOUTS`)."""

    layouts: Mapping[str, Layout]

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        runs = group.require_group(key)
        for (method, name), result in value.items():
            if method_of(result) != method:
                raise ValueError(f"runs[({method!r}, {name!r})] is a {type(result).__name__}: "
                                 f"method {method_of(result)!r}")
            Group(self.layouts[method]).write(runs.require_group(method), name, result, samples)

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        runs = {}
        for method, methods in subgroups(subgroup(group, key)):
            with reading(methods.name):
                table = self.layouts[method]
            for name, run in subgroups(methods):
                runs[(method, name)] = read_item(run, table)
        return runs

    def nested(self, change: Callable[[Layout], Layout]) -> Spec:
        return Runs({method: change(table) for method, table in self.layouts.items()})


class RootAttributes(Spec):
    """The root attributes of a file as read (written by :func:`save` itself)."""

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with reading("/"):
            return {k: (as_text(v) if isinstance(v, (bytes, str)) else v)
                    for k, v in group.attrs.items()}


# ---------------------------------------------------------------- the layout of every class


ATTR, DATA = Attr(), Data()

ROBOT = layout(ocp.Robot, rest=ATTR)
"""``robot/``."""
STEP = layout(ocp.Step, rest=ATTR)


@dataclass(frozen=True)
class Name(Attr):
    """A name as a text attribute: a problem's cost (a file holds no :class:`ocp.Integrand`:
    :func:`save` refuses a run with the problem's own terms) or its friction sign."""

    def check(self, annotation: str) -> None:
        pass

    def present(self, group: h5py.Group, key: str) -> bool:
        """There, or given by ``missing`` from what the group holds (not the field's default)."""
        return self.missing is not None or super().present(group, key)

    def write(self, group: h5py.Group, key: str, value: Any, samples: int) -> None:
        write_attrs(group, {key: value if isinstance(value, str) else value.name})

    def read(self, group: h5py.Group, key: str, annotation: str) -> Any:
        with reading(group.name):
            if self.missing is not None and key not in group.attrs:
                return self.missing(group)
            return as_text(group.attrs[key])


def problem_layout(sign: Callable[[h5py.Group], str]) -> Layout:
    """The :class:`ocp.Problem` of a run, in the run's group: ``robot/``, ``step/``, the
    attributes ``cost``, ``height``, ``periodic_vertical_velocity`` and ``friction_sign``
    (``sign(group)`` where a file has none, from what the run itself holds). The one way a file's
    run gives back its problem."""
    return layout(ocp.Problem, robot=Group(ROBOT), step=Group(STEP), cost=Name(),
                  height=ATTR, periodic_vertical_velocity=ATTR, friction_sign=Name(missing=sign),
                  constraints=Skip())

def _friction_record(solution: ocp.Solution) -> dict[str, Any]:
    """The friction law of a collocation run and, where its joint rests, what its friction at
    rest saves (:func:`ocp.resting.resting_share`): attributes for the reader, not read back."""
    share = resting_share(solution)
    record = {"friction_law": ocp.problem.friction_law(solution.robot, solution.friction_sign),
              "rest_fraction": share.rest_fraction}
    if share.rest_fraction > 0:      # else the same walk, the same J_CE: nothing to price
        record.update(rest_share_of_energy=share.share,
                      energy_without_rest_friction=share.energy_without_rest_friction)
    return record


SOLUTION = layout(
    ocp.Solution, rest=ATTR, trajectory=True, solve_time=Attr("solve_time_s"),
    build_time=Attr("build_time_s"), stages=Table(ocp.solution.Stage),
    problem=Inline(problem_layout(lambda group: "exact" if "phase_signs" in group else "smooth")),
    transcription=Transcription(ROBOT), w=DATA, lam_w=DATA,
    lam_g=DATA, interval_error=DATA, constraint_max=Data(attrs={"names": list(ocp.CONSTRAINTS)}),
    direction_max=Attr("friction_direction_max"), local_optima=Table(ocp.solution.LocalOptimum),
    start=Attr(missing=lambda group: "not recorded"),
    integral_gap=Data(attrs={"names": list(ocp.integrals.GAP_NAMES)}),
    derived=lambda s: {"wall_time_s": s.solve_time + s.build_time, **_friction_record(s)})
"""``runs/collocation/<name>/``."""

GA_RESULT = layout(
    ga.Result, rest=ATTR, trajectory=True, genes=DATA, gene_names=GeneNames(),
    history=Data(attrs={"columns": list(ga.Result.history_columns)}), wall_time=Attr("wall_time_s"),
    constraint_max=DATA,
    problem=Inline(problem_layout(
        lambda group: "exact" if bool(group.attrs.get("exact_sign", False)) else "smooth")),
    bounds=Inline(layout(ga.GeneBounds, lower=Data("bounds_lower"), upper=Data("bounds_upper"),
                         free=Data("bounds_free"))),
    population=DATA, population_costs=DATA,
    derived=lambda r: {"exact_sign": r.exact_sign,
                       "status": "feasible" if r.success else "constraints violated",
                       "population_size": r.population.shape[0],
                       "generations": r.history.shape[0]})
"""``runs/ga/<name>/`` (``optimizer`` ``"ga"``, the paper's GA, or ``"cmaes"``, CMA-ES on the same
genes)."""

RUN_LAYOUTS = {"ga": GA_RESULT, "collocation": SOLUTION}
"""The layout of ``runs/<method>/``."""

REFINEMENT = layout(ga.GeneRefinement, rest=ATTR, genes=Data(attrs={"names": list(ga.GENE_NAMES)}),
                    constraint_max=DATA, solve_time=Attr("solve_time_s"))
"""``refinement/`` of a cross-validation."""

CROSSVAL = layout(CrossValidation, rest=ATTR, values=Floats(), gaps=Floats(),
                  metrics=Each(Floats()), refinement=Group(REFINEMENT),
                  ga_result=Group(GA_RESULT, "ga"), free=Group(SOLUTION),
                  cmaes=Group(GA_RESULT))
"""``crossval/<cost>/``; a cross-validation without CMA-ES has no ``cmaes/`` (read as ``None``,
and no ``cmaes`` entry in ``values``, ``gaps``, ``metrics``)."""

COMPARISON = layout(
    Comparison, rest=ATTR, names=DATA,
    energy=ByMethod(Data(attrs={"units": "N^2 m^2 s"})),
    torque_change=ByMethod(Data(attrs={"units": "N^2 m^2/s"})), success=ByMethod(DATA),
    reductions=ByMethod(Inline(layout(
        Reductions, vs_torque_change=Attr("reduction_vs_torque_change"),
        vs_constant_height=Attr("reduction_vs_constant_height"), best_height=ATTR))))
"""``comparison/``, one subgroup per method."""

REFINED = layout(RefinedComparison, rest=ATTR, names=DATA,
                 energy=Data(attrs={"units": "N^2 m^2 s"}), success=DATA,
                 torque_change_energy=Attr("torque_change_energy"),
                 reductions=Inline(layout(
                     Reductions, vs_torque_change=Attr("reduction_vs_torque_change"),
                     vs_constant_height=Attr("reduction_vs_constant_height"), best_height=ATTR)))
"""``refined/``: the GA's runs refined by ``ga.refine_genes`` and their reductions (a reproduction
without them has none: read ``None``)."""

SENSITIVITY = layout(Sensitivity, rest=ByMethod(DATA), labels=DATA, friction=DATA,
                     pinion_radius=Data(attrs={"units": "m"}), gene_ranges=DATA)
"""``sensitivity/``, one subgroup per method."""

CONSISTENT = layout(Reproduction, robot=Group(ROBOT), step=Group(STEP), runs=Runs(RUN_LAYOUTS),
                    comparison=Group(COMPARISON), crossval=Each(Group(CROSSVAL)),
                    sensitivity=Group(SENSITIVITY), wall_time=Attr("wall_time_s"),
                    consistent=Skip(), refined=Group(REFINED))
"""``consistent/``: the reproduction on the consistent problem, with its own robot and step."""

REPRODUCTION = layout(Reproduction, robot=Skip(), step=Skip(), runs=Runs(RUN_LAYOUTS),
                      comparison=Group(COMPARISON), crossval=Each(Group(CROSSVAL)),
                      sensitivity=Group(SENSITIVITY), wall_time=Attr("wall_time_s"),
                      consistent=Group(CONSISTENT), refined=Group(REFINED))
"""The root of a file holding a reproduction."""

RESULTS = layout(Results, attributes=RootAttributes(), robot=Group(ROBOT), step=Group(STEP),
                 runs=REPRODUCTION.specs["runs"], comparison=REPRODUCTION.specs["comparison"],
                 crossval=REPRODUCTION.specs["crossval"],
                 sensitivity=REPRODUCTION.specs["sensitivity"],
                 consistent=REPRODUCTION.specs["consistent"], refined=REPRODUCTION.specs["refined"])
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
        terms = (item.transcription.terms if isinstance(item, ocp.Solution)
                 else item.terms if isinstance(item, ga.Result) else None)
        if terms:
            raise ValueError(f"save: cannot store items[{index}], a run of a problem with its "
                             f"own cost or path constraints (ocp.terms: {terms.constraint_names}"
                             f"{', cost ' + repr(terms.cost.name) if terms.cost else ''}): a "
                             f"results file cannot hold the functions; save its samples "
                             f"(result.sample(n)) instead")


def _file_image(items: tuple[Any, ...], command: str | None, samples: int) -> bytes:
    """The complete HDF5 file of ``items``, built in memory (no disk is touched)."""
    first = items[0].free if isinstance(items[0], CrossValidation) else items[0]

    def build(handle: h5py.File) -> None:
        write_item(handle.create_group("robot"), first.robot, ROBOT, samples)
        write_item(handle.create_group("step"), first.step, STEP, samples)
        handle.create_group("runs")
        for item in items:
            if isinstance(item, Reproduction):
                write_item(handle, item, REPRODUCTION, samples)
            elif isinstance(item, CrossValidation):
                Group(CROSSVAL).write(handle.require_group("crossval"), item.cost, item, samples)
            else:
                Runs(RUN_LAYOUTS).write(handle, "runs", {(method_of(item), run_name(item)): item},
                                        samples)

    return new_image(command, build)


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
         unchanged_since: Fingerprint | None | _NotGiven = _NOT_GIVEN,
         overwrite: bool = False) -> Path:
    """Write results to one HDF5 file, atomically.

    The file is built in memory, then written under a temporary name in the same folder, synced
    and renamed onto ``path``: a failed or interrupted write leaves no file, no partial file and
    no temporary file, and an older file at ``path`` as it was. Temporary files of writers that
    were killed (``.NAME.<pid>...tmp``, their process gone) are removed.

    Parameters
    ----------
    path : path-like
        Target file: new, or a results file this tool wrote (replaced); a regular file of
        anything else only with ``overwrite`` (:func:`compare.store.replaceable`).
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
    overwrite : bool
        Replace an existing regular file that this tool did not write. A symbolic link, a
        folder, a FIFO or a device is never replaced.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ValueError
        No item, an item of another type (naming its position and type), ``samples`` out of
        range, or no such folder; ``path`` not ours to replace
        (:class:`compare.atomic.NotOursToReplace`, a ``ValueError``); nothing is written then.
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
    target = replaceable(path, overwrite)
    image = _file_image(items, command, samples)
    check = None if isinstance(unchanged_since, _NotGiven) else _change_check(target,
                                                                               unchanged_since)
    return atomic_write_bytes(target, image, before_replace=check)


# ---------------------------------------------------------------- reading a file


READ_VERSIONS = (*OLDER_VERSIONS, FORMAT_VERSION)
"""The format versions :func:`load` reads (the older ones by :mod:`compare.store.legacy`)."""


def format_version(source: Path, handle: h5py.File) -> int:
    """The format version of the open results file ``handle`` (of ``source``), one of
    :data:`READ_VERSIONS`.

    Raises
    ------
    NotOurFile
        Not a prismatic-biped results file, or of a format version this version does not read.
    """
    with reading("/"):
        format_name, version = handle.attrs.get("format", ""), handle.attrs.get("format_version")
    if as_text(format_name) != FORMAT:
        raise NotOurFile(f"{str(source)!r} is not a prismatic-biped results file "
                         f"(no format attribute {FORMAT!r})")
    if isinstance(version, (bytes, str)) or not isinstance(version, (int, np.integer)):
        raise NotOurFile(f"{str(source)!r} has format_version {version!r} of type "
                         f"{type(version).__name__}: an integer is written (this version of "
                         f"prismatic-biped reads {' and '.join(map(str, READ_VERSIONS))})")
    if version not in READ_VERSIONS:
        raise NotOurFile(f"{str(source)!r} has format_version {as_text(version)}: this version of "
                         f"prismatic-biped reads {' and '.join(map(str, READ_VERSIONS))}")
    return int(version)


def read_results(source: Path, handle: h5py.File) -> Results:
    """The results in the open file ``handle`` (of ``source``), by the layouts of its format
    version."""
    return read_item(handle, layout_for(RESULTS, format_version(source, handle)))


def load(path: str | os.PathLike) -> Results:
    """Read a file written by :func:`save` back into result objects.

    The file is read once into memory; its SHA-256 is checked before HDF5 parses it, and HDF5
    checks the checksums of the metadata and data it reads (a file without them, as a version-1
    file written before them or one rewritten by another program, loads unchecked). Files of
    format version 1 are read as :mod:`compare.store.legacy` says.

    Raises
    ------
    FileNotFoundError
        No such file.
    PermissionError
        The file cannot be read.
    NotOurFile
        A folder; or the file is not HDF5, not a prismatic-biped results file, of a format
        version other than :data:`READ_VERSIONS`, or damaged or incomplete (a failed checksum, an
        unreadable or missing object): the message names the file and, where known, the HDF5
        path of the damaged object.
    """
    source, image = verified_image(path)
    handle = open_image(source, image)
    try:
        with handle:
            return read_results(source, handle)
    except Damaged as damage:
        raise NotOurFile(f"{str(source)!r} is damaged or incomplete: cannot read {damage.where} "
                         f"({type(damage.error).__name__}: {damage.error})") from None
