"""The gait library's file: a results file holding the group ``library/``, written atomically
(:func:`save_library`: a sweep's first checkpoint and its end), its journal (the checkpoints
between, :func:`append_journal`, whose cost does not grow with the points stored), read back
with its journal (:func:`load_library`, :func:`resume_library`).

A file written by :func:`save_library` holds the root attributes, ``robot/`` and ``step/`` (the
grid's first point) like any results file (:mod:`compare.store`), and the group ``library/``
(layout in docs/file-format.md)::

    library/   attrs preset, intervals, degree, dense_repair, repair, ipopt_options (JSON),
                     costs, wall_time_s; datasets lengths [m], durations [s]; robot/
    library/<cost>/  per point (shape (nL, nT)): status ("solved", "failed", "" not yet),
                     message, attempts, source (nL, nT, 2), wall_time_s, warm_iterations,
                     warm_solve_time_s and compare.library.METRICS (NaN where not solved);
                     points/<i>_<j>/ the optimum (runs/collocation layout, 101 samples);
                     warm/<i>_<j>/ the solve on the library's mesh where the repair refined it;
                     retry/<i>_<j>/ an unfinished point that failed an attempt (attrs
                     candidate, tries, spent_s; last/ its last attempt: attrs status, message,
                     source, attempts, wall_time_s; points/0/ and warm/0/ as above)
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

import ocp

from ..atomic import atomic_write_bytes
from ..store.image import (FORMAT_VERSION, LIBVER, NotOurFile, has_group, new_image, open_image,
                           replaceable, verified_image)
from ..store.layouts import (ROBOT, SOLUTION, STEP, format_version, problem_layout,
                             read_results)
from ..store.legacy import has_retries, layout_for, library_attribute
from ..store.mapping import (Damaged, Layout, as_text, member_path, read_array, read_item,
                             reading, subgroup, subgroups, write_attrs, write_dataset,
                             write_item)
from .points import FAILED, METRICS, Library, Point, Retry, Settings, Sweep, point_metrics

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
            write_item(image.create_group("solution"), point.solution, SOLUTION, LIBRARY_SAMPLES)
        if point.warm is not None and point.warm is not point.solution:
            write_item(image.create_group("warm"), point.warm, SOLUTION, LIBRARY_SAMPLES)
        _POINT_IMAGES[point] = image
    return image


def _copy_point(point: Any, points: h5py.Group, warm: h5py.Group, name: str) -> None:
    """Copy ``point``'s groups (:func:`_point_image`) to ``points/name`` and ``warm/name``."""
    image = _point_image(point)
    for key, target in (("solution", points), ("warm", warm)):
        if key in image:
            image.copy(image[key], target, name=name)


LIBRARY_PROBLEM = problem_layout(lambda group: "smooth")
"""``library/problem/``: the sweep's problem (:attr:`Settings.problem`: its robot, the seed's
step, periodicity and friction sign; each point sets its own step and cost)."""


def _problem(group: h5py.Group, name: str, version: int) -> ocp.Problem:
    """The sweep's problem of ``library/`` in a file of format ``version``: ``library/problem/``,
    or, in a file written before it was stored, the preset ``name``'s problem with the file's
    robot (``library/robot/``)."""
    if "problem" in group:
        return read_item(subgroup(group, "problem"), layout_for(LIBRARY_PROBLEM, version))
    robot = read_item(subgroup(group, "robot"), layout_for(ROBOT, version))
    return ocp.Problem.preset(name).replace(robot=robot)


def library_image(library: Any, command: str | None) -> bytes:
    """The complete HDF5 file of a gait library, built in memory (no disk is touched)."""
    # the root /step is the grid's first point, whichever points are solved (and in which order)
    step = ocp.Step(float(library.lengths[0]), float(library.durations[0]))
    shape = (library.lengths.size, library.durations.size)

    def build(handle: h5py.File) -> None:
        write_item(handle.create_group("robot"), library.robot, ROBOT, 2)
        write_item(handle.create_group("step"), step, STEP, 2)
        handle.create_group("runs")
        group = handle.create_group("library")
        settings = library.settings
        write_attrs(group, {"preset": settings.name, "intervals": settings.intervals,
                       "degree": settings.degree, "dense_repair": settings.dense_repair,
                       "repair": settings.repair,
                       "ipopt_options": json.dumps(dict(settings.ipopt_options)),
                       "costs": json.dumps(list(library.sweeps)),
                       "wall_time_s": library.wall_time})
        write_dataset(group, "lengths", library.lengths).attrs["units"] = "m"
        write_dataset(group, "durations", library.durations).attrs["units"] = "s"
        write_item(group.create_group("problem"), settings.problem, LIBRARY_PROBLEM, 2)
        write_item(group.create_group("robot"), library.robot, ROBOT, 2)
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
            _write_retries(sub, sweep.pending)
            write_dataset(sub, "status", status.astype(str))
            write_dataset(sub, "message", message.astype(str))
            write_dataset(sub, "attempts", attempts)
            write_dataset(sub, "source", source)
            for key, values in numbers.items():
                write_dataset(sub, key, values)

    return new_image(command, build)


def _write_retries(sub: h5py.Group, pending: dict[tuple[int, int], Any]) -> None:
    """``sub/retry/<i>_<j>/``: the points waiting for another attempt (their :class:`Retry`)."""
    retry = sub.create_group("retry")
    for (i, j), waiting in sorted(pending.items()):
        entry = retry.create_group(f"{i}_{j}")
        write_attrs(entry, {"candidate": waiting.candidate, "tries": waiting.tries,
                            "spent_s": waiting.spent})
        if waiting.last is not None:
            _write_point(entry.create_group("last"), waiting.last)


def _write_point(group: h5py.Group, point: Any) -> None:
    """One :class:`compare.library.Point` in its own group (a retry's last attempt)."""
    write_attrs(group, {"status": point.status, "message": point.message,
                   "source": np.asarray(point.source, dtype=np.int64),
                   "attempts": point.attempts, "wall_time_s": point.wall_time})
    _copy_point(point, group.create_group("points"), group.create_group("warm"), "0")


def _read_point(group: h5py.Group, solutions: Layout) -> Any:
    """The :class:`compare.library.Point` in ``group`` (a retry's last attempt), its solves read
    by ``solutions`` (the file's version of ``SOLUTION``)."""
    with reading(group.name):
        a = group.attrs
        status, message = as_text(a["status"]), as_text(a["message"])
        source_row, source_column = (int(v) for v in np.asarray(a["source"]))
        attempts, wall_time = int(a["attempts"]), float(a["wall_time_s"])
        has_solution, has_warm = "0" in group["points"], "0" in group["warm"]
    solution = read_item(subgroup(subgroup(group, "points"), "0"), solutions) \
        if has_solution else None
    warm = read_item(subgroup(subgroup(group, "warm"), "0"), solutions) if has_warm else solution
    return Point(status, message, (source_row, source_column), attempts, solution, warm,
                 wall_time)


def _read_retries(sub: h5py.Group, version: int) -> dict[tuple[int, int], Any]:
    """The points of the sweep in ``sub`` that wait for another attempt, in a file of format
    ``version``."""
    with reading(sub.name):
        if not has_retries(sub, version):
            return {}
    pending = {}
    for name, entry in subgroups(subgroup(sub, "retry")):
        with reading(entry.name):
            i, j = (int(v) for v in name.split("_"))
            a = entry.attrs
            candidate, tries, spent = int(a["candidate"]), int(a["tries"]), float(a["spent_s"])
            has_last = "last" in entry
        last = _read_point(subgroup(entry, "last"), layout_for(SOLUTION, version)) \
            if has_last else None
        pending[(i, j)] = Retry(candidate, tries, spent, last)
    return pending


def save_library(path: str | os.PathLike, library: Any, command: str | None = None,
                 overwrite: bool = False) -> Path:
    """Write a :class:`compare.library.Library` to one HDF5 file, atomically (as
    :func:`compare.save`, which replaces only a file of ours unless ``overwrite``).

    Raises
    ------
    ValueError
        No such folder, or ``path`` not ours to replace (nothing written).
    OSError
        The file cannot be written; an older file at ``path`` is unchanged.
    """
    return atomic_write_bytes(replaceable(path, overwrite), library_image(library, command),
                              checkpoint=True)


def is_library(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a results file holding a ``library/`` group (``False`` if not HDF5)."""
    return has_group(path, "library")


def load_library(path: str | os.PathLike) -> Any:
    """Read a library written by :func:`save_library` (checksums verified as by
    :func:`compare.load`; a file of format version 1 as :mod:`compare.store.legacy` says), with
    the points of its journal (:func:`append_journal`, a running or stopped sweep's checkpoints
    since the file was last written whole) added in order.

    Raises
    ------
    FileNotFoundError, PermissionError
    NotOurFile
        A folder, not a results file, damaged, or without a ``library/`` group; or a damaged
        journal entry (named).
    """
    source, image = verified_image(path)
    handle = open_image(source, image)
    try:
        with handle:
            version = format_version(source, handle)
            read_results(source, handle)  # the root groups of any results file
            if "library" not in handle:
                raise NotOurFile(f"{str(source)!r} holds no gait library (no library/ group)")
            group = subgroup(handle, "library")
            with reading(group.name):
                a = group.attrs
                name = as_text(a["preset"])    # the file's label of provenance
                settings = Settings(name, int(a["intervals"]), int(a["degree"]),
                                    int(a["dense_repair"]),
                                    json.loads(as_text(a["ipopt_options"])),
                                    as_text(library_attribute(a, "repair", version)),
                                    _problem(group, name, version))
                costs = json.loads(as_text(a["costs"]))
                wall_time = float(a["wall_time_s"])
            lengths, durations = read_array(group, "lengths"), read_array(group, "durations")
            robot = read_item(subgroup(group, "robot"), layout_for(ROBOT, version))
            solutions = layout_for(SOLUTION, version)
            sweeps = {}
            for cost in costs:
                sub = subgroup(group, cost)
                status, message = read_array(sub, "status"), read_array(sub, "message")
                attempts, where, spent = (read_array(sub, "attempts"), read_array(sub, "source"),
                                          read_array(sub, "wall_time_s"))
                points_group, warm_group = subgroup(sub, "points"), subgroup(sub, "warm")
                points = {}
                for i in range(lengths.size):
                    for j in range(durations.size):
                        state = as_text(status[i, j])
                        if not state:
                            continue
                        name = f"{i}_{j}"
                        with reading(points_group.name):
                            has_solution, has_warm = name in points_group, name in warm_group
                        solution = read_item(subgroup(points_group, name), solutions) \
                            if has_solution else None
                        warm = read_item(subgroup(warm_group, name), solutions) if has_warm \
                            else solution
                        points[(i, j)] = Point(state, as_text(message[i, j]),
                                               (int(where[i, j, 0]), int(where[i, j, 1])),
                                               int(attempts[i, j]), solution, warm,
                                               float(spent[i, j]))
                _check_tables(sub, points, (lengths.size, durations.size))
                sweeps[cost] = Sweep(cost, lengths, durations, points, _read_retries(sub, version))
            stored = Library(robot, settings, lengths, durations, sweeps, wall_time)
    except Damaged as damage:
        raise NotOurFile(f"{str(source)!r} is damaged or incomplete: cannot read {damage.where} "
                         f"({type(damage.error).__name__}: {damage.error})") from None
    return _replay_journal(source, stored)


TABLES = ("wall_time_s", "warm_iterations", "warm_solve_time_s", *METRICS)
"""The per-point tables of each cost's group, shape (lengths, durations), NaN where no point."""


def _check_tables(sub: h5py.Group, points: dict[tuple[int, int], Any],
                  shape: tuple[int, int]) -> None:
    """Every documented table of a cost's group present as floats of the grid's shape, and its
    ``energy`` and ``torque_change`` equal to the points' own J (NaN where no point was solved):
    an edited file that lost its checksum header is refused, naming the table. Raises
    :class:`Damaged`."""
    for key in TABLES:
        with reading(member_path(sub, key)):
            values = read_array(sub, key)
            if values.dtype.kind != "f" or values.shape != shape:
                raise ValueError(f"expected floats of shape {shape}, found dtype "
                                 f"{values.dtype} and shape {values.shape}")
            if key not in ("energy", "torque_change"):
                continue
            expected = np.full(shape, np.nan)
            for (i, j), point in points.items():
                if point.solution is not None and point.status != FAILED:
                    expected[i, j] = getattr(point.solution, key)
            wrong = ~((values == expected) | (np.isnan(values) & np.isnan(expected)))
            if wrong.any():
                i, j = (int(v) for v in np.argwhere(wrong)[0])
                raise ValueError(f"point ({i}, {j}) holds {values[i, j]!r}, where its solution "
                                 f"gives {expected[i, j]!r}")


def journal_folder(path: str | os.PathLike) -> Path:
    """The journal of a library file: ``.NAME.journal/`` beside it (:func:`append_journal`)."""
    path = Path(path)
    return path.with_name(f".{path.name}.journal")


def journal_entries(path: str | os.PathLike) -> list[Path]:
    """The journal's entries of a library file, oldest first (none without a journal)."""
    folder = journal_folder(path)
    try:
        names = sorted(entry.name for entry in os.scandir(folder)
                       if entry.name.endswith(".h5") and entry.name[:-3].isdigit())
    except FileNotFoundError:
        return []
    return [folder / name for name in names]


def append_journal(path: str | os.PathLike, library: Any,
                   finished: dict[str, dict[tuple[int, int], Any]],
                   command: str | None = None) -> Path:
    """A checkpoint of a running sweep that costs what changed, not what is stored: one entry
    in the journal beside ``path`` (a checksummed results image, written atomically) with the
    points ``finished`` since the file or the last entry was written, the waiting points'
    :class:`Retry` state and the wall time. :func:`load_library` reads the file and then every
    entry in order; :func:`clear_journal` removes them once the file holds them all.

    Parameters
    ----------
    path : path-like
        The library's file (already written whole once by :func:`save_library`).
    library : Library
        The sweep's library now (its pending retries and wall time are stored).
    finished : dict
        Per cost, the points to add, by grid index.
    """
    entries = journal_entries(path)
    sequence = int(entries[-1].name[:-3]) + 1 if entries else 1
    folder = journal_folder(path)
    folder.mkdir(mode=0o700, exist_ok=True)

    def build(handle: h5py.File) -> None:
        handle.attrs["library_wall_time_s"] = library.wall_time
        for cost, sweep in library.sweeps.items():
            sub = handle.create_group(cost)
            points = sub.create_group("points")
            for (i, j), point in sorted(finished.get(cost, {}).items()):
                _write_point(points.create_group(f"{i}_{j}"), point)
            _write_retries(sub, sweep.pending)

    return atomic_write_bytes(folder / f"{sequence:08d}.h5", new_image(command, build),
                              checkpoint=True)


def _replay_journal(path: Path, library: Any) -> Any:
    """``library`` (read from ``path``) with every journal entry applied, oldest first."""
    sweeps = {cost: (dict(sweep.points), dict(sweep.pending))
              for cost, sweep in library.sweeps.items()}
    wall_time = library.wall_time
    solutions = layout_for(SOLUTION, FORMAT_VERSION)
    for entry in journal_entries(path):
        source, image = verified_image(entry)
        try:
            with open_image(source, image) as handle:
                format_version(source, handle)
                with reading("/"):
                    wall_time = float(handle.attrs["library_wall_time_s"])
                for cost, (points, pending) in sweeps.items():
                    sub = subgroup(handle, cost)
                    for name, group in subgroups(subgroup(sub, "points")):
                        i, j = (int(v) for v in name.split("_"))
                        points[(i, j)] = _read_point(group, solutions)
                    pending.clear()
                    pending.update({index: retry for index, retry in
                                    _read_retries(sub, FORMAT_VERSION).items()
                                    if index not in points})
        except Damaged as damage:
            raise NotOurFile(f"{str(source)!r} (a journal entry of {str(path)!r}) is damaged: "
                             f"cannot read {damage.where} ({type(damage.error).__name__}: "
                             f"{damage.error})") from None
    return dataclasses.replace(library, wall_time=wall_time, sweeps={
        cost: dataclasses.replace(library.sweeps[cost], points=points, pending=pending)
        for cost, (points, pending) in sweeps.items()})


def clear_journal(path: str | os.PathLike) -> None:
    """Remove the journal of ``path`` (its file now holds every entry's points)."""
    for entry in journal_entries(path):
        entry.unlink(missing_ok=True)
    try:
        journal_folder(path).rmdir()
    except OSError:               # not there, or something else in it: leave it
        pass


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
