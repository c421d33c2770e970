"""The results file under failure: full disks, killed writers, damaged files, wrong arguments and
two writers of one file (compare.store, compare.atomic and the figures' PNG files)."""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import math
import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from matplotlib.figure import Figure

import compare
import ga
import ocp
from compare import store
from compare.figures import common as figures_common
from compare.store import layouts, legacy
from compare.cli import main

SAMPLES = 51
"""Samples per stored trajectory: small files, fast tests."""

LABEL = "friction ε = 1 mm/s"
"""A label with a non-ASCII character (text datasets are fixed-length UTF-8)."""


@pytest.fixture(scope="module")
def solution() -> ocp.Solution:
    return ocp.solve(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper()), ocp.DirectCollocation(intervals=8))


@pytest.fixture(scope="module")
def reproduction(solution) -> compare.Reproduction:
    """One real run, with a comparison and a sensitivity study made up so that every kind of
    dataset (floats, booleans, text) is in the file."""
    methods = ("ga", "collocation")
    comparison = compare.Comparison(
        names=("energy", "height_100mm"),
        energy={m: np.array([0.25, 0.5]) for m in methods},
        torque_change={m: np.array([1.5, 2.5]) for m in methods},
        success={m: np.array([True, False]) for m in methods},
        reductions={m: compare.Reductions(0.3, 0.2, "height_100mm") for m in methods},
        paper_reduction_vs_torque_change=0.30, paper_reduction_vs_constant_height=0.24,
        paper_best_height=0.1)
    study = compare.Sensitivity(
        labels=("preset", LABEL), friction=("paper", "joint"), pinion_radius=(0.01, 0.04),
        gene_ranges=("preset", "preset"),
        reduction_vs_torque_change={m: np.array([0.1, 0.2]) for m in methods},
        reduction_vs_constant_height={m: np.array([0.3, 0.4]) for m in methods},
        best_height={m: ("height_100mm", "height_125mm") for m in methods})
    return compare.Reproduction(solution.robot, solution.step,
                                {("collocation", "energy"): solution}, comparison, {}, study, 2.0)


@pytest.fixture
def saved(reproduction, tmp_path) -> Path:
    path = tmp_path / "results.h5"
    compare.save(path, reproduction, samples=SAMPLES, command="test")
    return path


def _python(code: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter of this environment."""
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def _dead_pid() -> int:
    """The id of a process that has finished (and been reaped)."""
    finished = subprocess.Popen([sys.executable, "-c", "pass"])
    finished.wait()
    with pytest.raises(ProcessLookupError):
        os.kill(finished.pid, 0)
    return finished.pid


def _load_error(path: Path) -> str:
    with pytest.raises(compare.NotOurFile) as error:
        compare.load(path)
    return str(error.value)


# ---------------------------------------------------------------- full disk, killed writers


DISK_FULL = """
import resource, signal, sys
from compare.cli import main
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit: OSError EFBIG
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
sys.exit(main(["solve", "--intervals", "8", "--out", sys.argv[2]]))
"""


def test_a_full_disk_is_one_clean_error_and_keeps_the_older_file(solution, tmp_path):
    target = tmp_path / "results.h5"
    compare.save(target, solution, samples=SAMPLES, command="the older run")
    before = target.read_bytes()
    limit = 16 * 1024
    assert len(before) > limit  # the new file (2001 samples) is larger still
    run = _python(DISK_FULL, str(limit), str(target), cwd=tmp_path)
    assert run.returncode == 2, run.stderr[-2000:]  # was 139 (a segfault)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr[-2000:]
    assert lines[0].startswith("biped: error: ")
    assert str(target) in lines[0] and os.strerror(errno.EFBIG) in lines[0]
    assert "Traceback" not in run.stderr and "HDF5" not in run.stderr
    assert target.read_bytes() == before
    assert sorted(tmp_path.iterdir()) == [target]  # no temporary file left


KILLED = """
import os, signal, sys
import compare, ocp
solution = ocp.solve(ocp.Problem.paper(), ocp.DirectCollocation(intervals=8))
def killed(*args):  # the data are written and synced: die just before the rename
    os.kill(os.getpid(), signal.SIGKILL)
os.replace = killed
compare.save(sys.argv[1], solution, samples=51)
"""


def test_the_temporary_of_a_killed_writer_is_removed_by_the_next_write(solution, tmp_path):
    target = tmp_path / "results.h5"
    run = _python(KILLED, str(target), cwd=tmp_path)
    assert run.returncode == -signal.SIGKILL, run.stderr[-2000:]
    leftovers = list(tmp_path.iterdir())
    assert len(leftovers) == 1 and not target.exists()
    assert leftovers[0].name.startswith(".results.h5.") and leftovers[0].name.endswith(".tmp")
    compare.save(target, solution, samples=SAMPLES)
    assert sorted(tmp_path.iterdir()) == [target]
    assert compare.load(target).runs[("collocation", "energy")].energy == solution.energy


def test_only_temporaries_of_dead_processes_are_removed(solution, tmp_path):
    dead = _dead_pid()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        stale = [tmp_path / f".results.h5.{dead}.tmp",  # as written before the random token
                 tmp_path / f".results.h5.{dead}.0badc0de.tmp"]
        kept = [tmp_path / f".results.h5.{live.pid}.0badc0de.tmp",  # another writer, running
                tmp_path / f".results.h5.{os.getpid()}.12345678.tmp",  # this process
                tmp_path / f".other.h5.{dead}.tmp",  # another target's
                tmp_path / f".results.h5.{dead}.tmp.keep"]  # not a temporary name
        for path in stale + kept:
            path.write_bytes(b"partial")
        compare.save(tmp_path / "results.h5", solution, samples=SAMPLES)
        assert not any(path.exists() for path in stale)
        assert all(path.read_bytes() == b"partial" for path in kept)
    finally:
        live.kill()
        live.wait()


def test_a_failed_write_keeps_the_old_file_and_names_it(tmp_path, monkeypatch):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")

    def disk_full(descriptor: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError) as error:
        compare.atomic.atomic_write_bytes(target, b"new content")
    assert error.value.errno == errno.ENOSPC and str(target) in str(error.value)
    assert target.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [target]


def test_a_failing_figure_leaves_no_partial_png(tmp_path, monkeypatch):
    path = tmp_path / "torques.png"
    figure = Figure()
    figure.add_subplot().plot([0, 1], [1, 0])
    figures_common.save(figure, path)
    assert path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    before = path.read_bytes()

    def disk_full(descriptor: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", disk_full)
    figure = Figure()
    figure.add_subplot().plot([0, 1], [0, 1])
    with pytest.raises(ValueError, match="cannot write torques.png"):
        figures_common.save(figure, path)
    assert path.read_bytes() == before and sorted(tmp_path.iterdir()) == [path]


# ---------------------------------------------------------------- damaged files


def test_every_dataset_is_checksummed_and_the_file_sealed(saved, reproduction):
    image = saved.read_bytes()
    header = image[:store.USERBLOCK_SIZE]
    assert header.startswith(store.CHECKSUM_MAGIC)
    digest = hashlib.sha256(image[store.USERBLOCK_SIZE:]).hexdigest()
    assert f"sha256 {digest}\n".encode() in header
    datasets = []
    with h5py.File(saved, "r") as f:
        assert f.userblock_size == store.USERBLOCK_SIZE
        f.visititems(lambda name, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset)
                     else None)
        assert len(datasets) > 20
        for dataset in datasets:
            assert dataset.shape == () or dataset.fletcher32, dataset.name
            text = h5py.check_string_dtype(dataset.dtype)
            assert text is None or text.length is not None, dataset.name  # no heap strings
    back = compare.load(saved)
    assert back.sensitivity.labels == reproduction.sensitivity.labels
    assert back.comparison.names == reproduction.comparison.names
    assert back.sensitivity.best_height == reproduction.sensitivity.best_height


def test_a_zeroed_block_in_the_middle_is_not_our_file(saved, capsys):
    image = bytearray(saved.read_bytes())
    middle = len(image) // 2 // 4096 * 4096
    image[middle:middle + 4096] = bytes(len(image[middle:middle + 4096]))
    saved.write_bytes(image)
    message = _load_error(saved)
    assert str(saved) in message and "damaged" in message
    assert main(["show", str(saved)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "damaged" in lines[0] and "Traceback" not in lines[0]


@pytest.mark.parametrize("sealed", [True, False], ids=["sha256", "hdf5 checksums only"])
def test_a_zeroed_global_heap_is_not_our_file(saved, sealed):
    """Text attributes live in HDF5's global heap, which has no checksum of its own."""
    image = bytearray(saved.read_bytes())
    heap = image.find(b"GCOL")
    assert heap > 0
    image[heap:heap + 4096] = bytes(len(image[heap:heap + 4096]))
    if not sealed:  # a file without the checksum header
        image = image[store.USERBLOCK_SIZE:]
    saved.write_bytes(image)
    message = _load_error(saved)  # was a bare OSError: bad global heap collection signature
    assert str(saved) in message and "damaged" in message


def _data_offset(path: Path, name: str) -> int:
    with h5py.File(path, "r") as f:
        dataset = f[name]
        if dataset.chunks is None:
            return dataset.id.get_offset()
        return dataset.id.get_chunk_info(0).byte_offset


def _overwrite(path: Path, offset: int, data: bytes) -> None:
    with open(path, "r+b") as handle:
        handle.seek(offset)
        handle.write(data)


@pytest.mark.parametrize("sealed", [True, False], ids=["sha256", "hdf5 checksums only"])
def test_random_bytes_inside_a_dataset_name_it(saved, sealed):
    name = "/runs/collocation/energy/w"
    offset = _data_offset(saved, name)
    _overwrite(saved, offset + 16, np.random.default_rng(0).bytes(512))
    if not sealed:  # without the SHA-256 header, Fletcher-32 still catches it
        saved.write_bytes(saved.read_bytes()[store.USERBLOCK_SIZE:])
    message = _load_error(saved)
    assert str(saved) in message and name in message


def test_a_changed_attribute_is_not_our_file(saved, solution):
    image = bytearray(saved.read_bytes())
    offset = image.find(np.float64(solution.energy).tobytes(), store.USERBLOCK_SIZE)
    assert offset > 0
    image[offset + 7] ^= 0x40  # the energy attribute, now a different number
    saved.write_bytes(image)
    assert str(saved) in _load_error(saved)
    saved.write_bytes(image[store.USERBLOCK_SIZE:])  # without the header: HDF5's own checksum

    assert str(saved) in _load_error(saved)


@pytest.mark.parametrize("keep", [0, 100, 600, 0.5, -1])
def test_a_truncated_file_is_not_our_file(saved, keep):
    image = saved.read_bytes()
    size = int(len(image) * keep) if isinstance(keep, float) else keep % len(image)
    saved.write_bytes(image[:size])
    message = _load_error(saved)
    assert str(saved) in message


def _as_legacy(source: Path, target: Path) -> None:
    """Copy ``source`` as the writer before checksums did: HDF5 defaults, variable-length text,
    no filter, no user block, no ``converged`` attribute, format version 1."""
    def copy(src: h5py.Group, dst: h5py.Group) -> None:
        for key, value in src.attrs.items():
            if key != "converged":
                dst.attrs[key] = value
        for name, child in src.items():
            if isinstance(child, h5py.Group):
                copy(child, dst.create_group(name))
                continue
            data = child[()]
            if h5py.check_string_dtype(child.dtype) is not None:
                data = [value.decode() for value in data.tolist()]
            out = dst.create_dataset(name, data=data)
            for key, value in child.attrs.items():
                out.attrs[key] = value

    with h5py.File(source, "r") as src, h5py.File(target, "w") as dst:
        copy(src, dst)
        dst.attrs["format_version"] = 1


def test_files_written_before_the_checksums_still_load(saved, reproduction, tmp_path):
    legacy = tmp_path / "legacy.h5"
    _as_legacy(saved, legacy)
    assert legacy.read_bytes()[:8] == store.HDF5_SIGNATURE
    with h5py.File(legacy, "r") as f:
        assert not f["runs/collocation/energy/w"].fletcher32
        assert h5py.check_string_dtype(f["sensitivity/labels"].dtype).length is None
    new, old = compare.load(saved), compare.load(legacy)
    original = reproduction.runs[("collocation", "energy")]
    for back in (new, old):
        run = back.runs[("collocation", "energy")]
        assert run.energy == original.energy and run.converged == original.converged
        assert np.array_equal(run.w, original.w) and np.array_equal(run.lam_g, original.lam_g)
        assert back.sensitivity.labels == ("preset", LABEL)
        assert np.array_equal(back.comparison.success["ga"], [True, False])
        assert back.attributes["command"] == "test"


# ---------------------------------------------------------------- arguments


def test_items_that_cannot_be_stored_fail_before_anything_is_written(solution, tmp_path):
    target = tmp_path / "results.h5"
    target.write_bytes(b"older")
    for items, position, kind in [((42,), 2, "int"), ((solution, "x"), 3, "str"),
                                  ((solution, solution, None), 4, "NoneType")]:
        with pytest.raises(ValueError, match=rf"cannot store {kind} \(argument {position}\b"):
            compare.save(target, *items)
    assert target.read_bytes() == b"older" and sorted(tmp_path.iterdir()) == [target]


# ---------------------------------------------------------------- two writers of one file


def test_fingerprint_follows_the_file(solution, tmp_path):
    path = tmp_path / "results.h5"
    assert store.fingerprint(path) is None
    compare.save(path, solution, samples=SAMPLES)
    first = store.fingerprint(path)
    assert first is not None and first == store.fingerprint(path)
    compare.save(path, solution, samples=SAMPLES)
    assert store.fingerprint(path) != first


def test_no_warning_when_the_file_did_not_change(solution, tmp_path):
    path = tmp_path / "results.h5"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        compare.save(path, solution, samples=SAMPLES, unchanged_since=store.fingerprint(path))
        compare.save(path, solution, samples=SAMPLES, unchanged_since=store.fingerprint(path))
        # no check asked: no warning though the file changed
        compare.save(path, solution, samples=SAMPLES)


@pytest.mark.parametrize("existed", [True, False])
def test_a_file_written_meanwhile_is_overwritten_with_a_warning(solution, tmp_path, existed):
    path = tmp_path / "results.h5"
    if existed:
        compare.save(path, solution, samples=SAMPLES, command="before the run")
    began = store.fingerprint(path)
    compare.save(path, solution, samples=SAMPLES, command="another process")
    with pytest.warns(store.ResultsFileChanged,
                      match="changed since" if existed else "appeared since") as record:
        compare.save(path, solution, samples=SAMPLES, command="this run", unchanged_since=began)
    assert issubclass(store.ResultsFileChanged, UserWarning)
    assert len(record) == 1 and record[0].filename == __file__  # points at the caller
    assert "overwriting" in str(record[0].message)
    assert compare.load(path).attributes["command"] == "this run"


def test_the_change_is_checked_at_rename_time(solution, tmp_path, monkeypatch):
    path = tmp_path / "results.h5"
    compare.save(path, solution, samples=SAMPLES, command="before the run")
    began = store.fingerprint(path)
    build = layouts._file_image

    def build_while_another_process_writes(*args, **kwargs):
        image = build(*args, **kwargs)
        monkeypatch.setattr(layouts, "_file_image", build)
        compare.save(path, solution, samples=SAMPLES, command="another process")
        return image

    monkeypatch.setattr(layouts, "_file_image", build_while_another_process_writes)
    with pytest.warns(store.ResultsFileChanged):
        compare.save(path, solution, samples=SAMPLES, command="this run", unchanged_since=began)
    assert compare.load(path).attributes["command"] == "this run"
    assert sorted(tmp_path.iterdir()) == [path]


# ---------------------------------------------------------------- format versions


def _header_stripped(path: Path, version: int, deleted: dict[str, tuple[str, ...]]) -> Path:
    """A copy of the file at ``path`` without the checksum header (so that it can be edited),
    of ``format_version`` ``version``, without the attributes ``deleted`` (group -> names)."""
    edited = path.with_name(f"v{version}_{path.name}")
    edited.write_bytes(path.read_bytes()[store.USERBLOCK_SIZE:])
    with h5py.File(edited, "r+") as f:
        f.attrs["format_version"] = version
        for group, names in deleted.items():
            for name in names:
                del f[group].attrs[name]
    return edited


ADDED_IN_VERSION_1 = {
    "robot": ("contact_margin", "ankle_torque_max", "prismatic_torque_max"),
    "runs/collocation/energy": ("converged",),
    "runs/collocation/energy/robot": ("contact_margin", "ankle_torque_max",
                                      "prismatic_torque_max")}
"""Attributes that version-1 files written before they existed lack."""


def test_files_are_written_as_format_version_2(solution, tmp_path):
    path = compare.save(tmp_path / "results.h5", solution, samples=SAMPLES)
    with h5py.File(path, "r") as f:
        assert f.attrs["format_version"] == store.FORMAT_VERSION == 2
    assert store.READ_VERSIONS == (1, 2)


def test_a_version_1_file_loads_with_what_it_lacks_filled_in(solution, tmp_path):
    path = compare.save(tmp_path / "results.h5", solution, samples=SAMPLES)
    older = _header_stripped(path, 1, ADDED_IN_VERSION_1)
    back = compare.load(older)
    run = back.runs[("collocation", "energy")]
    assert back.robot == run.robot == dataclasses.replace(
        solution.robot, contact_margin=0.0, ankle_torque_max=math.inf,
        prismatic_torque_max=math.inf)
    assert run.converged == (solution.status == legacy.IPOPT_SUCCESS)
    assert run.energy == solution.energy
    # a version-1 file that holds every field reads as the version-2 file
    assert compare.load(_header_stripped(path, 1, {})).robot == solution.robot


def test_a_version_2_file_without_a_field_is_incomplete(solution, tmp_path):
    path = compare.save(tmp_path / "results.h5", solution, samples=SAMPLES)
    for group, names in ADDED_IN_VERSION_1.items():
        damaged = _header_stripped(path, 2, {group: names[:1]})
        with pytest.raises(compare.NotOurFile, match=rf"incomplete: cannot read /{group} "
                                                     rf"\(KeyError"):
            compare.load(damaged)
        damaged.unlink()


def test_files_of_other_versions_are_refused_naming_the_versions_read(solution, tmp_path):
    path = compare.save(tmp_path / "results.h5", solution, samples=SAMPLES)
    for version in (0, 3):
        other = _header_stripped(path, version, {})
        with pytest.raises(compare.NotOurFile, match=rf"has format_version {version}: this "
                                                     rf"version of prismatic-biped reads 1 and 2"):
            compare.load(other)


def test_every_version_1_default_is_an_attribute_of_a_stored_class():
    """Each entry of ``legacy.MISSING`` is used by the version-1 layouts (no stale entry); the
    other defaults they hold are the current layouts' own (an attribute added since, read from
    what the run itself holds where a file lacks it: a run's friction sign)."""
    def defaults(top: store.Layout) -> set:
        used = set()
        seen: set[int] = set()

        def walk(table: store.Layout) -> store.Layout:
            if id(table) not in seen:
                seen.add(id(table))
                for name, spec in table.specs.items():
                    if getattr(spec, "missing", None) is not None:
                        used.add((table.cls, name))
                    spec.nested(walk)
            return table

        walk(top)
        return used

    used, current = defaults(legacy.layout_for(store.RESULTS, 1)), defaults(store.RESULTS)
    assert set(legacy.MISSING) <= used and used - set(legacy.MISSING) <= current
    assert (ocp.Problem, "friction_sign") in current
    assert legacy.layout_for(store.RESULTS, 2) is store.RESULTS


def test_a_file_without_the_runs_friction_sign_reads_it_from_the_runs(tmp_path):
    """Files written before a run's ``friction_sign`` was stored give it back from what the run
    holds: a collocation run's phases, a GA run's ``exact_sign``; a file with it, as stored."""
    problem = ocp.Problem.consistent(height=0.125)
    assert problem.friction_sign == "exact"
    solution = ocp.solve(problem, ocp.DirectCollocation(intervals=8))
    best = ga.optimize(problem, ga.GASettings.preset("consistent", population=6, generations=2),
                       seed=0)
    path = compare.save(tmp_path / "new.h5", solution, best)
    back = compare.load(path)
    for method, run in (("collocation", solution), ("ga", best)):
        assert back.runs[(method, "height_125mm")].problem == run.problem
    older = tmp_path / "older.h5"
    older.write_bytes(path.read_bytes()[store.USERBLOCK_SIZE:])   # no header: editable
    with h5py.File(older, "r+") as f:
        f.attrs["format_version"] = 1
        for method in ("collocation", "ga"):
            del f[f"runs/{method}/height_125mm"].attrs["friction_sign"]
    back = compare.load(older)
    for method, run in (("collocation", solution), ("ga", best)):
        assert back.runs[(method, "height_125mm")].problem == run.problem
