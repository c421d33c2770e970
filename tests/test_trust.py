"""What the tool never replaces, and the kernel cache that loads only the user's own code."""

from __future__ import annotations

import hashlib
import os
import subprocess

import casadi as ca
import numpy as np
import pytest

import compare
import compare.library as library
from compare import cli
from compare.atomic import NotOursToReplace, check_replaceable
from compare.calibration import calibrate
from compare.store import written_by_us
from ga import compiled as compiled_module
from ga.compiled import compiled, compiler, library_path, make_private, untrusted

PRECIOUS = "precious data\n"


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A results file of ours (a quick solve) and the solution in it."""
    import ocp

    solution = ocp.solve(ocp.Problem.paper(height=0.1), ocp.DirectCollocation(intervals=10))
    path = tmp_path_factory.mktemp("ours") / "ours.h5"
    compare.save(path, solution)
    return path, solution


def test_a_file_of_ours_is_recognized_and_others_are_not(stored, tmp_path):
    path, _ = stored
    text = tmp_path / "notes.h5"
    text.write_text(PRECIOUS)
    assert written_by_us(path) and not written_by_us(text)
    assert not written_by_us(tmp_path / "missing.h5")


def test_save_refuses_a_file_it_did_not_write_and_keeps_it(stored, tmp_path):
    _, solution = stored
    notes = tmp_path / "notes.txt"
    notes.write_text(PRECIOUS)
    with pytest.raises(NotOursToReplace, match=r"notes.txt' exists and was not written by "
                                                r"prismatic-biped.*overwrite=True"):
        compare.save(notes, solution)
    assert notes.read_text() == PRECIOUS
    assert compare.save(notes, solution, overwrite=True) == notes        # asked for: replaced
    assert written_by_us(notes)
    compare.save(notes, solution)                                        # ours now: replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]   # no temporary left


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_a_link_and_a_folder_are_never_replaced(stored, tmp_path):
    path, solution = stored
    fifo = tmp_path / "f.h5"
    os.mkfifo(fifo)
    link = tmp_path / "link.h5"
    link.symlink_to(path)
    (tmp_path / "folder.h5").mkdir()
    for target, kind in ((fifo, "a FIFO"), (link, "a symbolic link"),
                         (tmp_path / "folder.h5", "a folder")):
        with pytest.raises(NotOursToReplace, match=f"is {kind}, not a regular file"):
            compare.save(target, solution, overwrite=True)
    assert link.is_symlink() and os.readlink(link) == str(path)


def test_a_name_too_long_for_its_temporary_is_refused_before_the_work(tmp_path):
    name = "a" * 247 + ".h5"                      # 250 bytes: the temporary name would not fit
    with pytest.raises(NotOursToReplace, match=r"the name is too long \(250 bytes"):
        check_replaceable(tmp_path / name, written_by_us)
    check_replaceable(tmp_path / "short.h5", written_by_us)


def test_the_command_line_refuses_before_any_work(stored, tmp_path, capsys, monkeypatch):
    notes = tmp_path / "notes.txt"
    notes.write_text(PRECIOUS)
    import ocp

    def no_solve(*args, **kwargs):
        raise AssertionError("solved before the check")

    monkeypatch.setattr(ocp, "solve", no_solve)
    assert cli.main(["solve", "--intervals", "10", "--out", str(notes)]) == 2
    error = capsys.readouterr().err
    assert "exists and was not written by prismatic-biped" in error and "--force" in error
    assert notes.read_text() == PRECIOUS
    long_name = tmp_path / ("a" * 247 + ".h5")
    assert cli.main(["ga", "--generations", "1", "--out", str(long_name)]) == 2
    assert "the name is too long" in capsys.readouterr().err


def test_force_replaces_a_regular_file_on_purpose(tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text(PRECIOUS)
    assert cli.main(["solve", "--intervals", "10", "--height", "0.1", "--out", str(notes),
                     "--force"]) == 0
    assert written_by_us(notes)


def test_library_and_calibrate_refuse_a_foreign_out_before_any_solve(tmp_path, monkeypatch):
    notes = tmp_path / "notes.h5"
    notes.write_text(PRECIOUS)

    def no_solve(*args, **kwargs):
        raise AssertionError("solved before the check")

    monkeypatch.setattr(library.solve, "solve_point", no_solve)
    with pytest.raises(NotOursToReplace, match="out .*notes.h5' exists and was not written"):
        library.sweep((0.06, 0.07, 2), (0.7, 0.8, 2), ("energy",), out=notes, progress=False)
    with pytest.raises(NotOursToReplace, match="out .*notes.h5' exists and was not written"):
        calibrate(1, out=notes, progress=False)
    assert notes.read_text() == PRECIOUS


# The kernel cache: only the user's own code is loaded.

needs_compiler = pytest.mark.skipif(compiler() is None or not hasattr(os, "getuid"),
                                    reason="no C compiler")

PLANT = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen("%s", "w"); if (f) { fputs("ran", f); fclose(f); }
}
"""


def _function():
    x = ca.SX.sym("x", 2)
    return ca.Function("trust_cache_test", [x], [ca.cos(x[0]) * x[1]])


def _plant(directory, marker):
    """A shared library with a constructor that writes ``marker``, under the cache's name of
    :func:`_function` and with its digest beside it, as an attacker would plant it."""
    path, _ = library_path(_function(), directory, compiler())
    source = directory / "plant.c"
    source.write_text(PLANT % marker)
    subprocess.run([*compiler(), "-shared", "-fPIC", "-o", str(path), str(source)], check=True)
    source.unlink()
    path.with_name(path.name + ".sha256").write_text(hashlib.sha256(path.read_bytes()).hexdigest())
    return path


@needs_compiler
def test_a_library_planted_in_a_folder_others_can_write_is_not_loaded(tmp_path, monkeypatch,
                                                                      capsys):
    cache, marker = tmp_path / "cache", tmp_path / "marker"
    cache.mkdir()
    _plant(cache, marker)
    os.chmod(cache, 0o777)
    monkeypatch.setenv(compiled_module.CACHE_VARIABLE, str(cache))
    function = _function()
    result = compiled(function)
    assert result is function and not marker.exists()                    # the VM, no code ran
    line = capsys.readouterr().err
    assert "is writable by others (mode 777): nothing in it is loaded" in line
    assert "virtual machine" in line
    assert float(result([0.5, 2.0])) == pytest.approx(np.cos(0.5) * 2.0, rel=1e-15)


@needs_compiler
def test_a_library_others_can_write_is_not_loaded_from_a_private_folder(tmp_path, monkeypatch,
                                                                        capsys):
    cache, marker = tmp_path / "cache", tmp_path / "marker"
    cache.mkdir(mode=0o700)
    path = _plant(cache, marker)
    os.chmod(path, 0o666)
    monkeypatch.setenv(compiled_module.CACHE_VARIABLE, str(cache))
    function = _function()
    assert compiled(function) is function and not marker.exists()
    assert "is writable by others (mode 666): it is not loaded" in capsys.readouterr().err
    os.chmod(path, 0o700)        # the same file, the user's own: it is loaded (its code runs)
    assert compiled(function) is function and marker.read_text() == "ran"
    line = capsys.readouterr().err        # (not a CasADi function: the load then fails, said so)
    assert line.count("\n") == 1 and "compiling or loading trust_cache_test failed" in line


def test_cache_folders_are_created_private_whatever_the_umask(tmp_path):
    old = os.umask(0)
    try:
        make_private(tmp_path / "a" / "b" / "c")
    finally:
        os.umask(old)
    for folder in ("a", "a/b", "a/b/c"):
        assert oct((tmp_path / folder).stat().st_mode & 0o777) == oct(0o700)
    assert untrusted(tmp_path / "a") is None
    os.chmod(tmp_path / "a", 0o775)
    assert untrusted(tmp_path / "a") == "is writable by others (mode 775)"


# The small ones: errors that name what is wrong.

def test_an_initial_guess_of_the_wrong_dimension_names_its_key_and_shape():
    import ocp

    guess = {"t": np.linspace(0, 1, 9), "x": np.zeros((3, 3)), "y": np.zeros(9),
             "xd": np.zeros(9), "yd": np.zeros(9), "xdd": np.zeros(9), "ydd": np.zeros(9)}
    with pytest.raises(ValueError, match=r"initial guess x has shape \(3, 3\): expected one "
                                         r"dimension"):
        ocp.solve(ocp.Problem.paper(height=0.1), ocp.DirectCollocation(intervals=4),
                  initial_guess=guess)


@pytest.mark.parametrize("refinement, message", [
    ({"refine_rounds": -1}, r"refinement\['refine_rounds'\] = -1 is out of range"),
    ({"refine_max_iter": 0}, r"refinement\['refine_max_iter'\] = 0 is out of range"),
    ({"refine_constraint_points": 1.5}, r"refinement\['refine_constraint_points'\] = 1.5"),
    ({"refine_ipopt_tol": 0.0}, r"refinement\['refine_ipopt_tol'\] = 0.0 is out of range"),
    ({"refine_tolerance": -1e-6}, r"refinement\['refine_tolerance'\] = -1e-06 is out of range"),
    ({"refine_continuation": "0.1"}, r"refinement\['refine_continuation'\] = '0.1' is not"),
    ({"refine_continuation": [0.1, 0.0]}, r"refine_continuation'\] entry = 0.0 is out of range"),
])
def test_every_refinement_setting_is_checked(refinement, message):
    import ga

    with pytest.raises(ValueError, match=message):
        ga.GASettings.preset("paper", refinement=refinement)


def test_a_format_version_of_another_type_is_named(tmp_path):
    import h5py

    from compare import store

    path = tmp_path / "text_version.h5"
    with h5py.File(path, "w") as handle:
        handle.attrs["format"] = store.FORMAT
        handle.attrs["format_version"] = "2"
    with pytest.raises(compare.NotOurFile, match="format_version '2' of type str: an integer"):
        compare.load(path)


def test_a_step_faster_than_a_leg_walks_is_a_loophole():
    import ocp
    from ocp.trajectory import loopholes

    robot = ocp.Robot.paper()
    fastest = np.sqrt(robot.gravity * robot.leg_length_max)             # Froude number 1
    problem = ocp.Problem.paper(height=0.25)
    quick = ocp.solve(problem.replace(step=ocp.Step(0.07, 0.07 / (1.05 * fastest))),
                      ocp.DirectCollocation(intervals=6))
    walk = ocp.solve(problem.replace(step=ocp.Step(0.07, 0.07 / (0.95 * fastest))),
                     ocp.DirectCollocation(intervals=6))
    assert any("faster than a 0.4 m leg walks" in words for words in loopholes(quick))
    assert not any("faster than" in words for words in loopholes(walk))


def test_a_failing_order_is_solved_again_from_the_refined_walk_and_fails_loudly(monkeypatch,
                                                                                capsys):
    """On 10 intervals the collocation cannot hold the refined quartic's continuous jerk, so
    its minimum TC stays above the refined polynomial's: the free solve is tried again from the
    refined walk, and the order's failure is the command's exit status."""
    import ocp

    real_solve, guesses = ocp.solve, []

    def recording_solve(problem, method=None, **kwargs):
        guesses.append(kwargs.get("initial_guess"))
        return real_solve(problem, method, **kwargs)

    monkeypatch.setattr(ocp, "solve", recording_solve)
    assert cli.main(["crossval", "--cost", "torque_change", "--intervals", "10"]) == 1
    assert "ORDER VIOLATED: free collocation J" in capsys.readouterr().out
    first, last = guesses[0], guesses[-1]                   # the GA's best, the refined walk
    assert len(guesses) >= 2 and not np.array_equal(last.genes, first.genes)


# Every finished point survives a stop.

LENGTHS, DURATIONS = [0.06, 0.07, 0.08], [0.7, 0.8]


@pytest.fixture(scope="module")
def serial_library_tc():
    return library.sweep(LENGTHS, DURATIONS, ("torque_change",), progress=False)


def test_an_interrupted_sweep_keeps_every_finished_point(tmp_path):
    """With checkpoints 30 s apart only the first point would be in the file; the stop writes
    every finished point once more, and the resume solves only the rest."""
    path = tmp_path / "library.h5"

    def stop_after_three(update):
        if update.done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        library.sweep(LENGTHS, DURATIONS, ("torque_change",), out=path,
                      checkpoint_seconds=3600.0, progress=stop_after_three)
    assert library.load_library(path).counts()["torque_change"]["solved"] == 3
    assert not list(tmp_path.rglob("*.tmp"))                            # no temporary left


@pytest.mark.skipif(not hasattr(signal_module := __import__("signal"), "SIGTERM")
                    or os.name != "posix", reason="POSIX signals")
def test_sigterm_stops_a_library_with_its_finished_points_and_143(tmp_path):
    """A cluster's preemption: SIGTERM while the sweep runs ends it as Ctrl-C does, after one
    more checkpoint with every finished point, and the exit status is 143."""
    import sys
    import time

    out = tmp_path / "library.h5"
    process = subprocess.Popen(
        [sys.executable, "-m", "compare.cli", "library", "--lengths", "0.05:0.09:5",
         "--durations", "0.6:1.0:5", "--cost", "torque_change", "--out", str(out)],
        stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    finished = 0
    for line in process.stderr:                 # one progress line per finished point
        if "library:" in line and "/25" in line:
            finished = int(line.split("/25")[0].split()[-1])
            if finished >= 3:
                break
    started = time.perf_counter()
    process.send_signal(signal_module.SIGTERM)
    rest = process.stderr.read()
    assert process.wait(timeout=120) == 143, rest
    assert "biped: terminated" in rest
    assert time.perf_counter() - started < 60
    assert library.load_library(out).counts()["torque_change"]["solved"] >= finished >= 3


# One writer per file.

def test_a_second_writer_is_refused_naming_the_first(tmp_path):
    from compare.atomic import TargetBusy, lock_name, one_writer

    out = tmp_path / "library.h5"
    with one_writer(out):
        with pytest.raises(TargetBusy, match=rf"is being written by another process \(pid "
                                             rf"{os.getpid()} on "):
            library.sweep(LENGTHS, DURATIONS, ("torque_change",), out=out, progress=False)
        with pytest.raises(TargetBusy):
            calibrate(1, out=out, progress=False)
    assert not out.exists() and not lock_name(out).exists()     # released, and its file gone


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_a_lock_dies_with_its_holder_even_by_kill_9(tmp_path):
    import signal
    import sys

    from compare.atomic import TargetBusy, lock_name, one_writer

    out = tmp_path / "calibration.h5"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom compare.atomic import one_writer\n"
         f"with one_writer({str(out)!r}):\n    print('held', flush=True)\n    time.sleep(60)"],
        stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(TargetBusy, match=rf"\(pid {holder.pid} on "):
        with one_writer(out):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=30)
    assert lock_name(out).exists()                     # left by kill -9, and it blocks nothing
    with one_writer(out):
        pass
    assert not lock_name(out).exists()


# Every documented field checked on load, header or not.

def _headerless_copy(source, target):
    """The file copied object by object with h5py: the checksum header (the user block) is
    gone, and with it the check of every byte."""
    import h5py

    with h5py.File(source, "r") as old, h5py.File(target, "w") as new:
        for key, value in old.attrs.items():
            new.attrs[key] = value
        for key in old:
            old.copy(old[key], new, name=key)
    return target


def _zmp_path(path):
    import h5py

    found = []
    with h5py.File(path, "r") as handle:
        handle.visit(lambda name: found.append(name) if name.endswith("/zmp") else None)
    return found[0]


@pytest.mark.parametrize("damage", ["delete", "nan", "shape", "strings", "edited"])
def test_an_edited_file_without_its_header_is_refused_naming_the_series(stored, tmp_path, damage):
    import h5py

    path, _ = stored
    copy = _headerless_copy(path, tmp_path / "copy.h5")
    compare.load(copy)                                   # whole: it reads
    zmp = _zmp_path(copy)
    with h5py.File(copy, "r+") as handle:
        values = handle[zmp][()]
        del handle[zmp]
        if damage == "nan":
            handle[zmp] = np.full_like(values, np.nan)
        elif damage == "shape":
            handle[zmp] = values[:-1]
        elif damage == "strings":
            handle[zmp] = np.array(["0.0"] * values.size, dtype="S8")
        elif damage == "edited":
            handle[zmp] = values + 1e-3 * np.max(np.abs(values))
    with pytest.raises(compare.NotOurFile, match=f"cannot read /{zmp}"):
        compare.load(copy)
    assert cli.main(["show", str(copy)]) == 2


def test_an_edited_library_table_without_its_header_is_refused(tmp_path):
    import h5py

    path = tmp_path / "library.h5"
    library.sweep(LENGTHS[:2], DURATIONS, ("torque_change",), out=path, progress=False)
    copy = _headerless_copy(path, tmp_path / "copy.h5")
    library.load_library(copy)
    with h5py.File(copy, "r+") as handle:
        handle["library/torque_change/torque_change"][0, 0] *= 0.5
    with pytest.raises(compare.NotOurFile, match=r"library/torque_change/torque_change .*point "
                                                 r"\(0, 0\) holds"):
        library.load_library(copy)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork")
def test_a_forked_worker_keeps_sigterms_default_action():
    """A pool's worker forked while ``biped`` handles SIGTERM as Ctrl-C is still ended by
    SIGTERM at once and in silence (the pool ends its workers so), not by a KeyboardInterrupt."""
    import multiprocessing
    import signal
    import time

    from ocp.interrupts import terminate_as_interrupt

    context = multiprocessing.get_context("fork")
    with terminate_as_interrupt([]):
        child = context.Process(target=time.sleep, args=(30,))
        child.start()
        time.sleep(0.2)
        child.terminate()                                   # SIGTERM, as a pool's shutdown
        child.join(timeout=10)
    assert child.exitcode == -signal.SIGTERM


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_kill_9_loses_only_the_points_since_the_last_checkpoint(tmp_path, serial_library_tc):
    """Checkpoints are journal entries (one a point here): after kill -9 the file and its
    journal hold every point checkpointed, and the resume finishes the same library."""
    import signal
    import sys

    out = tmp_path / "library.h5"
    script = ("import sys\nimport compare.library as library\n"
              "def say(update):\n    print(update.done, flush=True)\n"
              f"library.sweep({LENGTHS}, {DURATIONS}, ('torque_change',), out={str(out)!r}, "
              "checkpoint_seconds=0.0, progress=say)\n")
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                               env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    for line in process.stdout:     # a point is reported, then checkpointed
        if int(line) >= 4:
            break
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    kept = library.load_library(out).counts()["torque_change"]["solved"]
    assert kept >= 3                               # every checkpointed point (one a point)
    resumed = library.sweep(LENGTHS, DURATIONS, ("torque_change",), out=out, progress=False)
    assert {index: point.solution.objective for index, point in
            resumed.sweeps["torque_change"].points.items()} == {
        index: point.solution.objective for index, point in
        serial_library_tc.sweeps["torque_change"].points.items()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["library.h5"]   # compacted


def test_a_damaged_journal_entry_is_refused_by_name(tmp_path):
    from compare.library.store import journal_entries

    out = tmp_path / "library.h5"

    def stop_after_two(update):
        if update.done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        library.sweep(LENGTHS, DURATIONS, ("torque_change",), out=out, checkpoint_seconds=0.0,
                      progress=stop_after_two)
    entry = journal_entries(out)[-1]
    data = bytearray(entry.read_bytes())
    data[-100] ^= 0xFF
    entry.write_bytes(bytes(data))
    with pytest.raises(compare.NotOurFile, match=rf"journal/{entry.name}' is damaged"):
        library.load_library(out)
