"""Nothing wrong is reported as right: success needs the dense check, Ctrl-C stops, bad input fails
before any solver runs."""

import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import ga
import ocp
from compare.workers import run_in_processes
from ocp.solution import dense_tolerance

LONG_CONTINUATION = [0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001]
"""Seven Ipopt solves in a row: a SIGINT sent early lands inside one of them."""


def interrupt_after(seconds: float) -> threading.Timer:
    """SIGINT to this process from a timer thread, as Ctrl-C would send it."""
    timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    return timer


# ------------------------------------------------------------------ success means the dense check


def test_converged_but_violated_between_points_is_not_a_success(step, robot):
    coarse = ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=1, dense_repair=0))
    assert coarse.converged and coarse.status == "Solve_Succeeded"
    assert max(coarse.constraint_max) > dense_tolerance()
    assert coarse.success is False and coarse.violations
    assert "dense check" in coarse.failure and "Ipopt converged" in coarse.failure
    with pytest.raises(ocp.SolveError, match="dense check"):
        ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=1, dense_repair=0), raise_on_failure=True)


def test_dense_repair_bisects_the_failing_intervals(step, robot):
    coarse = ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=4, dense_repair=0))
    failing = int(np.sum(np.any(coarse.interval_constraints() > dense_tolerance(), axis=0)))
    assert failing > 0
    repaired = ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=4, dense_repair=1))
    assert repaired.intervals == 4 + failing
    assert len(repaired.stages) == len(coarse.stages) + 1
    assert repaired.iterations == sum(s.iterations for s in repaired.stages)


def test_every_success_meets_the_dense_check(paper_solutions):
    for solution in paper_solutions.values():
        assert solution.success == (solution.converged and not solution.violations
                                    and not ocp.integrals.integral_failures(solution.integral_gap))
        if solution.success:
            assert np.all(solution.constraint_max <= dense_tolerance())
            assert solution.failure == ""


def test_an_unconverged_solve_says_why(step, robot):
    solution = ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(ipopt_options={"max_iter": 2}))
    assert not solution.converged and not solution.success
    assert "did not converge" in solution.failure and solution.status in solution.failure


# ------------------------------------------------------------------ Ctrl-C


def test_interrupt_inside_ipopt_raises_and_no_further_solve_runs(step, robot, monkeypatch):
    ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=80, continuation=LONG_CONTINUATION[-1:]))  # build first
    original, calls, timers = ocp.ipopt.run, [], []

    def run_and_interrupt(solver, *args, **kwargs):
        calls.append(solver)
        if len(calls) == 1:  # Ctrl-C while the first of the seven solves runs
            timers.append(interrupt_after(0.02))
        return original(solver, *args, **kwargs)

    monkeypatch.setattr(ocp.ipopt, "run", run_and_interrupt)
    with pytest.raises(KeyboardInterrupt):
        ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=80, continuation=LONG_CONTINUATION))
    timers[0].join()
    assert len(calls) == 1  # the interrupted solve was the last: no stage ran after it


@pytest.mark.slow
def test_interrupt_inside_the_gene_refinement_raises(step, robot):
    settings = ga.GASettings.preset('paper', generations=3)
    start = ga.optimize(ocp.Problem(robot, step), settings, seed=0)
    ga.refine_genes(start, settings)  # build the NLPs first, so that the signal lands in Ipopt
    timer = interrupt_after(0.05)
    with pytest.raises(KeyboardInterrupt):
        for _ in range(20):
            ga.refine_genes(start, settings)
    timer.join()


def test_interrupt_inside_the_ga_raises(step, robot):
    timer = interrupt_after(0.2)
    with pytest.raises(KeyboardInterrupt):
        ga.optimize(ocp.Problem(robot, step), ga.GASettings.preset('paper', generations=10_000), seed=0)
    timer.join()


def test_interrupt_swallowed_while_the_kernel_is_built_still_raises(step, robot, monkeypatch):
    """CasADi catches Ctrl-C while it builds a function and goes on: the GA must not."""
    import ga.kernel

    original, swallowed = ga.kernel.kernel, []

    def build_swallowing_the_interrupt(*args, **kwargs):
        try:
            os.kill(os.getpid(), signal.SIGINT)   # delivered here, at the next bytecode
            time.sleep(1.0)
        except KeyboardInterrupt:
            swallowed.append(True)                # as CasADi's C++ does
        return original(*args, **kwargs)

    monkeypatch.setattr(ga.kernel, "kernel", build_swallowing_the_interrupt)
    ga.kernel._single.cache_clear()
    ga.kernel.batch_kernel.cache_clear()
    try:
        with pytest.raises(KeyboardInterrupt):
            ga.optimize(ocp.Problem(robot, step), ga.GASettings.preset('paper', population=6, generations=2), seed=0)
    finally:
        ga.kernel._single.cache_clear()
        ga.kernel.batch_kernel.cache_clear()
    assert swallowed == [True]


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def _interrupting_job(index: int, parent: int, folder: str) -> int:
    """Job 0 returns its PID; job 1 waits until the parent holds that result, writes its own PID
    and sends the parent SIGINT (Ctrl-C), then blocks; later jobs block."""
    if index == 0:
        return os.getpid()
    if index == 1:
        while not os.path.exists(os.path.join(folder, "received")):
            time.sleep(0.005)
        with open(os.path.join(folder, "pid"), "w") as file:
            file.write(str(os.getpid()))
        os.kill(parent, signal.SIGINT)
    time.sleep(600)
    return os.getpid()


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as file:
            return file.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):   # gone before, or while, it was read
        return False


def _gone(pid: int, patience: float = 60.0) -> bool:
    """Whether process ``pid`` ends within ``patience`` seconds (an upper bound, not a timing)."""
    deadline = time.monotonic() + patience
    while _alive(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads process states from /proc")
def test_interrupted_worker_pool_yields_nothing_more_and_ends_its_workers(tmp_path):
    results = []
    jobs = [(index, os.getpid(), str(tmp_path)) for index in range(9)]
    with pytest.raises(KeyboardInterrupt):
        for value in run_in_processes(_interrupting_job, jobs, workers=2):
            results.append(value)
            (tmp_path / "received").touch()
    assert len(results) == 1               # the interrupted sweep yields nothing after Ctrl-C
    assert _gone(results[0]) and _gone(int((tmp_path / "pid").read_text()))  # workers ended


def test_worker_pool_keeps_job_order():
    assert list(run_in_processes(_sleep, [(0.2,), (0.0,), (0.1,)], workers=2)) == [0.2, 0.0, 0.1]


def test_cli_interrupt_exits_130_and_writes_nothing(tmp_path):
    out = tmp_path / "solve.h5"
    child = ("import sys, compare.cli as cli; print('imported', flush=True); "
             "sys.exit(cli.main(sys.argv[1:]))")
    process = subprocess.Popen(
        [sys.executable, "-c", child, "solve", "--intervals", "160", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert process.stdout.readline() == "imported\n"   # the imports are done: Ctrl-C in the work
    time.sleep(1.0)  # into the NLP build or Ipopt; either must stop the command
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, (stdout, stderr)
    assert stderr.strip().splitlines()[-1] == "biped: interrupted"
    assert "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ bad input before any solver


@pytest.mark.parametrize("kwargs, message", [
    ({"ipopt_options": {"tol": math.nan}}, r"ipopt_options\['tol'\] = nan"),
    ({"ipopt_options": {"tol": math.inf}}, r"ipopt_options\['tol'\] = inf"),
    ({"intervals": "40"}, r"intervals = '40'"),
    ({"mesh": [0.0, "a", 1.0]}, r"mesh = "),
    ({"dense_repair": -1}, r"dense_repair = -1"),
    ({"ipopt_options": {"tol": [1e-8]}}, r"ipopt_options\['tol'\] = \[1e-08\] is not allowed"),
])
def test_bad_solve_options_name_the_parameter(step, robot, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ocp.solver.solve_with(step, robot, **kwargs)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_initial_guess_with_nan_or_inf_fails_before_the_solve(step, robot, bad):
    guess = ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=8)).sample(50)
    guess["x"] = np.full(50, bad)
    with pytest.raises(ValueError, match="initial guess x"):
        ocp.solve(ocp.Problem(robot, step), initial_guess=guess)


def test_gene_refinement_rejects_nan_ipopt_option(step, robot):
    settings = ga.GASettings.preset('paper', generations=2)
    start = ga.optimize(ocp.Problem(robot, step), settings, seed=0)
    with pytest.raises(ValueError, match=r"ipopt_options\['tol'\] = nan"):
        ga.refine_genes(start, settings, ipopt_options={"tol": math.nan})


@pytest.mark.parametrize("t", [[math.nan], [0.1, math.inf]])
def test_states_at_rejects_non_finite_times(paper_solutions, t):
    with pytest.raises(ValueError, match="times must be finite"):
        paper_solutions["energy"].states_at(t)


@pytest.mark.parametrize("offset, message", [
    ((math.nan, 0, 0, 0), "expected 4 finite numbers"),
    ((1e9, 0, 0, 0), "leg_length_max"),
    ((0, 0, 0, 1e3), "m/s"),
])
def test_simulation_offset_out_of_range(paper_solutions, offset, message):
    with pytest.raises(ValueError, match=message):
        ocp.simulate(paper_solutions["energy"], initial_offset=offset)


# ------------------------------------------------------------------ two writers of one file


def test_cli_warns_when_another_run_wrote_the_target(tmp_path, monkeypatch, capsys):
    from compare import cli, store

    out = tmp_path / "solve.h5"
    real_solve = ocp.solve

    def solve_while_another_writes(*args, **kwargs):
        solution = real_solve(*args, **kwargs)
        store.save(out, solution, command="another run")       # a results file of ours
        return solution

    monkeypatch.setattr(ocp, "solve", solve_while_another_writes)
    status = cli.main(["solve", "--intervals", "4", "--out", str(out)])
    captured = capsys.readouterr()
    assert status in (0, 1)
    assert "biped: warning:" in captured.err and "since this run began" in captured.err
    assert store.load(out).runs  # ours won, and says so


def test_cli_keeps_what_another_program_wrote_meanwhile(tmp_path, monkeypatch, capsys):
    """A file that is not ours, written while the command ran, is not replaced: the command
    fails naming it, and the other program's bytes stay."""
    from compare import cli

    out = tmp_path / "solve.h5"
    real_solve = ocp.solve

    def solve_while_another_writes(*args, **kwargs):
        out.write_bytes(b"written by another program meanwhile")
        return real_solve(*args, **kwargs)

    monkeypatch.setattr(ocp, "solve", solve_while_another_writes)
    assert cli.main(["solve", "--intervals", "4", "--out", str(out)]) == 2
    assert "was not written by prismatic-biped" in capsys.readouterr().err
    assert out.read_bytes() == b"written by another program meanwhile"


def test_cli_does_not_warn_for_an_untouched_target(tmp_path, capsys):
    from compare import cli

    out = tmp_path / "solve.h5"
    cli.main(["solve", "--intervals", "4", "--out", str(out)])            # an older file of ours
    capsys.readouterr()
    cli.main(["solve", "--intervals", "4", "--out", str(out)])
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("argv, flag", [
    (["solve", "--tol", "0"], "--tol = 0.0"),
    (["solve", "--tol", "-1"], "--tol = -1.0"),
    (["solve", "--tol", "nan"], "--tol = nan"),
    (["solve", "--max-rounds", "-1"], "--max-rounds = -1"),
    (["solve", "--intervals", "0"], "--intervals = 0"),
    (["solve", "--length", "5"], "--length: Step.length = 5.0"),
    (["solve", "--smoothing", "0"], "--smoothing: Robot.friction_smoothing = 0.0"),
    (["ga", "--population", "1"], "--population = 1"),
    (["ga", "--seed", "-3"], "--seed = -3"),
])
def test_cli_flags_out_of_range_fail_before_any_work(argv, flag, capsys, monkeypatch):
    from compare import cli

    def no_solver(*args, **kwargs):
        raise AssertionError("a solver ran")

    monkeypatch.setattr(ocp, "solve", no_solver)
    monkeypatch.setattr(ga, "optimize", no_solver)
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"biped: error: {flag}")


@pytest.mark.parametrize("offset, text", [(["nan", "0", "0", "0"], "finite"),
                                          (["1e9", "0", "0", "0"], "out of range")])
def test_cli_simulate_offset_fails_before_any_output(tmp_path, capsys, step, robot, offset, text):
    import compare
    from compare import cli

    path = compare.save(tmp_path / "one.h5", ocp.solve(ocp.Problem(robot, step), ocp.DirectCollocation(intervals=8)))
    assert cli.main(["simulate", str(path), "--offset", *offset]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "--offset" in captured.err and text in captured.err
