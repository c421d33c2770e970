"""Every interrupt honoured, every damaged file named, bounded seeds and workers, read-only
targets refused, no compile leftovers (compare.cli, compare.atomic, compare.store, ga.compiled)."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import casadi as ca
import pytest

import compare
import ga
import ocp
from compare import store
from compare.cli import main
from ga import compiled
from ocp.checks import SEED_MAX
from ocp.interrupts import raise_if_interrupted, recording_interrupts, stop_on_interrupt

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def solution() -> ocp.Solution:
    return ocp.solve(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper()), ocp.DirectCollocation(intervals=8))


@pytest.fixture
def saved(solution, tmp_path) -> Path:
    path = tmp_path / "results.h5"
    compare.save(path, solution, samples=51, command="test")
    return path


def _swallowed_interrupt() -> None:
    """A SIGINT that arrives and is caught, as CasADi catches one while it builds a graph."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):               # let the interpreter run the handler
            pass
    except KeyboardInterrupt:
        pass


# ---------------------------------------------------------------- interrupts


def test_the_command_starts_without_the_numerical_libraries():
    """``biped`` imports CasADi, h5py and numpy inside ``main``, where a Ctrl-C during the imports
    is the command's to handle (one line, exit 130), not Python's traceback."""
    code = ("import sys, compare.cli; print(sorted({m.split('.')[0] for m in sys.modules} & "
            "{'casadi', 'h5py', 'numpy', 'ocp', 'ga', 'matplotlib'}))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=60, check=True).stdout
    assert out.strip() == "[]"
    assert compare.load is store.load and "load" in dir(compare)   # the exports, on first use


def test_an_interrupt_during_the_imports_is_one_line_and_130(monkeypatch, capsys):
    import compare.cli as cli

    def interrupted_build():
        raise KeyboardInterrupt                # as if Ctrl-C landed while casadi is imported

    monkeypatch.setattr(cli, "build_parser", interrupted_build)
    assert main(["solve"]) == 130
    assert capsys.readouterr().err == "biped: interrupted\n"


def test_an_interrupt_inside_an_import_waits_for_its_end(monkeypatch, tmp_path, capsys):
    """A Ctrl-C inside an extension's import can half-initialise it or mark the interpreter to
    kill itself at exit (exit status -2): the imports finish, then the command stops."""
    (tmp_path / "interrupted_import.py").write_text(
        "import os, signal\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "for _ in range(10000):\n    pass\n"
        "COMPLETE = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import compare.cli as cli

    monkeypatch.setattr(cli, "LIBRARIES", ("interrupted_import",))
    assert main(["show", str(tmp_path / "none.h5")]) == 130
    assert sys.modules["interrupted_import"].COMPLETE
    assert capsys.readouterr().err == "biped: interrupted\n"


def test_an_interrupt_wrapped_in_another_error_is_still_an_interrupt(monkeypatch, capsys):
    """Python wraps an exception in ``__set_name__`` (a dataclass field's, during an import) in
    RuntimeError: the cause is the user's Ctrl-C."""
    def wrapped(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:
            raise RuntimeError("Error calling __set_name__ on 'Field' instance") from interrupt

    monkeypatch.setattr(ocp, "solve", wrapped)
    assert main(["solve", "--intervals", "8"]) == 130
    assert capsys.readouterr().err == "biped: interrupted\n"


def test_a_swallowed_interrupt_ends_the_command_and_writes_nothing(monkeypatch, tmp_path,
                                                                   solution, capsys):
    """CasADi drops a Ctrl-C that lands while it builds a graph; the command still stops with
    130 before it writes its file."""
    def solve_that_swallows_an_interrupt(*args, **kwargs):
        _swallowed_interrupt()
        return solution

    monkeypatch.setattr(ocp, "solve", solve_that_swallows_an_interrupt)
    out = tmp_path / "r.h5"
    assert main(["solve", "--intervals", "8", "--out", str(out)]) == 130
    assert not out.exists() and not list(tmp_path.iterdir())
    assert capsys.readouterr().err.endswith("biped: interrupted\n")


def test_an_interrupt_during_ipopt_prints_one_line(monkeypatch, tmp_path, capsys):
    """CasADi prints ``WARNING("KeyboardInterruptException")`` when a SIGINT lands in Ipopt; the
    command's one line ``biped: interrupted`` is all the user sees."""
    x = ca.SX.sym("x", 5000)              # Rosenbrock's chain: thousands of iterations
    ipopt = ca.nlpsol("ipopt", "ipopt",
                      {"x": x, "f": ca.sum1((1 - x[:-1]) ** 2 + 100 * (x[1:] - x[:-1] ** 2) ** 2)},
                      {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                       "ipopt.tol": 1e-14, "ipopt.max_iter": 3000})

    def solve_interrupted_in_ipopt(*args, **kwargs):
        with stop_on_interrupt():
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
            ipopt(x0=-1.2)                    # the SIGINT lands in Ipopt's iterations
        raise AssertionError("the interrupt was not raised")

    monkeypatch.setattr(ocp, "solve", solve_interrupted_in_ipopt)
    out = tmp_path / "r.h5"
    assert main(["solve", "--intervals", "8", "--out", str(out)]) == 130
    assert ipopt.stats()["return_status"] == "NonIpopt_Exception_Thrown"   # it landed in Ipopt
    assert capsys.readouterr().err == "biped: interrupted\n"
    assert not list(tmp_path.iterdir())


def test_the_stderr_filter_drops_only_the_interrupt_warning(capsys):
    """The warning comes in pieces, as CasADi writes it; other CasADi lines, progress bars'
    carriage returns and plain text pass unchanged and at once."""
    with recording_interrupts():
        for piece in ["CasADi - ", "2026", "-", "12", " WARNING(\"", "KeyboardInterruptException",
                      "\") [", ".../ipopt_nlp.cpp:95", "]\n"]:
            sys.stderr.write(piece)
        sys.stderr.write("\r 40%|####")
        assert capsys.readouterr().err == "\r 40%|####"        # not held back
        sys.stderr.write("CasADi - 2026 WARNING(\"other\")\nplain\n")
        sys.stderr.write("Ca")                                 # held: it may begin a warning
    assert capsys.readouterr().err == "CasADi - 2026 WARNING(\"other\")\nplain\nCa"


def test_no_file_is_renamed_into_place_after_a_recorded_interrupt(solution, tmp_path):
    target = tmp_path / "r.h5"
    with recording_interrupts():
        raise_if_interrupted()                  # nothing arrived yet
        _swallowed_interrupt()
        with pytest.raises(KeyboardInterrupt):
            compare.save(target, solution, samples=11)
    assert not list(tmp_path.iterdir())
    compare.save(target, solution, samples=11)  # outside: the record is cleared
    assert target.is_file()


# ---------------------------------------------------------------- seeds, workers, read-only


@pytest.mark.parametrize("seed", [SEED_MAX + 1, 2**70, -1])
def test_a_seed_beyond_what_a_file_stores_is_refused_before_the_run(seed, capsys):
    with pytest.raises(ValueError, match=rf"seed = {seed} is out of range: allowed integers 0 to"):
        ga.optimize(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper()), seed=seed)
    assert main(["ga", "--seed", str(seed), "--generations", "1"]) == 2
    assert f"--seed = {seed} is out of range" in capsys.readouterr().err
    with pytest.raises(ValueError, match="seed = "):
        compare.reproduce(seed=seed)


def test_the_largest_seed_runs_and_is_stored_exactly(tmp_path):
    result = ga.optimize(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper()), ga.GASettings.preset('paper', population=4, generations=1), seed=SEED_MAX)
    compare.save(tmp_path / "g.h5", result, samples=11)
    (back,) = compare.load(tmp_path / "g.h5").runs.values()
    assert back.seed == SEED_MAX and type(back.seed) is int


def test_a_read_only_file_is_refused_by_the_api_as_by_the_command(saved, solution, capsys):
    before = saved.read_bytes()
    saved.chmod(0o444)
    with pytest.raises(PermissionError, match="read-only"):
        compare.save(saved, solution, samples=11)
    assert saved.read_bytes() == before and (saved.stat().st_mode & 0o777) == 0o444
    assert main(["solve", "--intervals", "8", "--out", str(saved)]) == 2
    assert "read-only" in capsys.readouterr().err
    assert saved.read_bytes() == before and not list(saved.parent.glob(".*"))


# ---------------------------------------------------------------- damaged files


def _damaged(source: Path, target: Path, how: str) -> Path:
    image = bytearray(source.read_bytes())
    if how == "bit 600":
        image[600] ^= 0x10
    elif how == "zeroed 600-1111":
        image[600:1112] = bytes(512)
    elif how == "header line":
        image[3] ^= 0x01                       # "prismatic-biped results" misspelt
    target.write_bytes(bytes(image))
    return target


@pytest.mark.parametrize("how", ["bit 600", "zeroed 600-1111", "header line"])
def test_every_command_names_a_damaged_file(saved, tmp_path, how, capsys):
    damaged = _damaged(saved, tmp_path / "damaged.h5", how)
    with pytest.raises(compare.NotOurFile, match="damaged"):
        compare.load(damaged)
    assert main(["show", str(damaged)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("biped: error: ") and "damaged" in err and err.count("\n") == 1
    assert store.has_group(damaged, "library") in (True, False)    # never raises
    from compare.calibration.store import is_calibration_file, load_calibration
    assert is_calibration_file(damaged) in (True, False)
    with pytest.raises(compare.NotOurFile):
        load_calibration(damaged)


def test_a_damaged_header_cannot_switch_the_checksum_off(saved, tmp_path):
    """A file written with the header whose first line is damaged, and a body bit flipped too:
    refused (a file without a user block, written by another program, still loads)."""
    damaged = _damaged(saved, tmp_path / "damaged.h5", "header line")
    image = bytearray(damaged.read_bytes())
    image[-100] ^= 0x01
    damaged.write_bytes(bytes(image))
    with pytest.raises(compare.NotOurFile, match="checksum header"):
        compare.load(damaged)


# ---------------------------------------------------------------- killed compiles


def test_a_running_compile_keeps_its_temporaries_while_a_killed_ones_go(tmp_path):
    """Temporaries carry their library's name; those of a library whose lock is held (a
    compile runs) stay, those of a free one (a killed compile) are removed."""
    running = [tmp_path / ".tmp-running-0123456789.so-abc.c",
               tmp_path / ".tmp-running-0123456789.so-abc.so"]
    killed = [tmp_path / ".tmp-killed-9876543210.so-xyz.c"]
    for path in running + killed:
        path.write_bytes(b"half a compile")
    busy = os.open(tmp_path / ".running-0123456789.so.lock", os.O_RDONLY | os.O_CREAT)
    try:
        fcntl.flock(busy, fcntl.LOCK_EX)
        assert compiled.clear_killed_compiles.__wrapped__(tmp_path) == killed
        assert all(path.exists() for path in running) and not killed[0].exists()
    finally:
        os.close(busy)
    assert sorted(compiled.clear_killed_compiles.__wrapped__(tmp_path)) == sorted(running)


def test_a_killed_compiles_temporaries_are_cleared_by_the_next_run(tmp_path, monkeypatch):
    leftovers = [tmp_path / ".tmp-k1ll3d.c", tmp_path / ".tmp-k1ll3d.so"]
    for path in leftovers:
        path.write_bytes(b"half a compile")
    keep = tmp_path / "other-file.so"
    keep.write_bytes(b"not ours to remove")
    busy = os.open(tmp_path, os.O_RDONLY)
    try:
        fcntl.flock(busy, fcntl.LOCK_EX)       # a compile runs: its files are left alone
        assert compiled.clear_killed_compiles.__wrapped__(tmp_path) == []
        assert all(path.exists() for path in leftovers)
    finally:
        os.close(busy)
    monkeypatch.setenv(compiled.CACHE_VARIABLE, str(tmp_path))
    x = ca.SX.sym("x")
    twice = compiled.compiled(ca.Function("twice_for_the_test", [x], [2 * x]))
    assert float(twice(3.0)) == 6.0
    assert not any(path.exists() for path in leftovers) and keep.exists()
    assert not list(tmp_path.glob(".tmp-*"))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_the_compiler_dies_with_a_killed_parent(tmp_path):
    """A compiler that outlived a kill -9 of its parent wrote its library after the next run
    had cleared the killed compile's files: it is started to die with its parent."""
    parent = subprocess.Popen(
        [sys.executable, "-c",
         "import subprocess, sys, time; from ga.compiled import _with_parent\n"
         "child = subprocess.Popen([*_with_parent(), 'sleep', '60'])\n"
         "print(child.pid, flush=True); time.sleep(60)"],
        cwd=ROOT, stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    assert Path(f"/proc/{child}").exists()
    parent.kill()
    parent.wait()
    for _ in range(600):                       # the kernel delivers SIGKILL to the orphan
        if not Path(f"/proc/{child}").exists() or \
                Path(f"/proc/{child}/stat").read_text().split()[2] == "Z":
            break
        time.sleep(0.05)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the compiler outlived its parent")
