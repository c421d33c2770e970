"""The gait library: fast warm re-solve, the sweep (serial, processes, Dask), resume, failures,
storage and the lookup. Small grids of minimum TC (a warm point takes ~30 ms)."""

from __future__ import annotations

import dataclasses
import importlib.util
import pickle
from concurrent.futures import Future

import h5py
import numpy as np
import pytest

import ocp
from compare import library as lib
from compare.library import solve as library_solve
from compare import store
from compare.library import store as library_store
from compare.library.grid import check_grid
from compare.library.lookup import Lookup
from compare.workers import SerialExecutor, open_executor

LENGTHS = [0.06, 0.07, 0.08]
DURATIONS = [0.7, 0.8]
TC = ("torque_change",)


@pytest.fixture(scope="module")
def paper_tc() -> ocp.Solution:
    return ocp.solve(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper(), "torque_change"), ocp.DirectCollocation(dense_repair=0))


@pytest.fixture(scope="module")
def serial_library() -> lib.Library:
    return lib.sweep(LENGTHS, DURATIONS, TC)


def _same(a: lib.Library, b: lib.Library) -> None:
    assert list(a.sweeps) == list(b.sweeps)
    for cost in a.sweeps:
        pa, pb = a.sweeps[cost].points, b.sweeps[cost].points
        assert pa.keys() == pb.keys()
        for key in pa:
            assert (pa[key].status, pa[key].source, pa[key].attempts) == \
                (pb[key].status, pb[key].source, pb[key].attempts), key
            np.testing.assert_array_equal(pa[key].solution.w, pb[key].solution.w)
            assert pa[key].solution.energy == pb[key].solution.energy


# ---------------------------------------------------------------- item 1: warm re-solve


def test_warm_resolve_skips_the_continuation_and_reaches_the_cold_optimum(paper_tc):
    robot, step = ocp.Robot.paper(), ocp.Step(0.075, 0.8)
    assert ocp.solver.is_warm_start(paper_tc, robot)
    warm = ocp.solve(ocp.Problem(robot, step, "torque_change"), ocp.DirectCollocation(dense_repair=0), initial_guess=paper_tc)
    cold = ocp.solve(ocp.Problem(robot, step, "torque_change"), ocp.DirectCollocation(dense_repair=0))
    assert [stage.friction_smoothing for stage in warm.stages] == [robot.friction_smoothing]
    assert len(cold.stages) == 3                       # 0.1, 0.01, 0.001 m/s
    assert warm.transcription is paper_tc.transcription   # the built NLP is reused
    assert warm.success and cold.success
    assert warm.iterations < cold.iterations / 4
    assert warm.torque_change == pytest.approx(cold.torque_change, rel=1e-6)
    assert warm.energy == pytest.approx(cold.energy, rel=1e-6)


def test_a_guess_that_did_not_converge_runs_the_whole_continuation(paper_tc):
    robot = ocp.Robot.paper()
    stopped = ocp.solve(ocp.Problem(robot, ocp.Step.paper(), "torque_change"), ocp.DirectCollocation(dense_repair=0, ipopt_options={"max_iter": 1}))
    assert not stopped.converged and not ocp.solver.is_warm_start(stopped, robot)
    again = ocp.solve(ocp.Problem(robot, ocp.Step(0.075, 0.8), "torque_change"), ocp.DirectCollocation(dense_repair=0), initial_guess=stopped)
    assert len(again.stages) == 3
    other = robot.replace(friction_smoothing=1e-2)
    assert not ocp.solver.is_warm_start(paper_tc, other)   # another ε: not a warm start
    # another robot: a frictionless solve never went through the smoothing stages
    assert not ocp.solver.is_warm_start(paper_tc, robot.replace(friction_force=0.0))
    assert not ocp.solver.is_warm_start(paper_tc, robot.replace(mass=2.0))


def test_a_solution_pickles_by_value_onto_the_same_cached_nlp(paper_tc):
    back = pickle.loads(pickle.dumps(paper_tc))
    assert back.transcription is paper_tc.transcription
    np.testing.assert_array_equal(back.w, paper_tc.w)
    np.testing.assert_array_equal(back.lam_g, paper_tc.lam_g)
    assert (back.energy, back.torque_change, back.success) == \
        (paper_tc.energy, paper_tc.torque_change, paper_tc.success)


def test_dask_tokenizes_a_solution_by_its_numbers_without_building_or_pickling_its_nlp(paper_tc):
    """A Dask task that carries a solution (a library neighbour) is tokenized in the
    scheduler's process: by the solution's pickled numbers, not field by field (which would
    rebuild a read-back solution's NLP there and pickle the CasADi solver with every task)."""
    tokenize = pytest.importorskip("dask.base").tokenize
    back = pickle.loads(pickle.dumps(paper_tc))
    assert tokenize(back) == tokenize(back)
    assert "transcription" not in back.__dict__          # its NLP was not rebuilt here
    moved = dataclasses.replace(back, w=back.w + 1e-12)
    assert tokenize(moved) != tokenize(back)


# ---------------------------------------------------------------- item 2: the sweep


def test_the_march_starts_at_the_paper_step_and_only_waits_on_points_closer_to_it():
    lengths, durations = np.linspace(0.02, 0.12, 11), np.linspace(0.4, 1.2, 9)
    seed = lib.seed_index(lengths, durations, ocp.Step.paper())
    assert (lengths[seed[0]], durations[seed[1]]) == pytest.approx((0.07, 0.8))
    order = lib.candidates((11, 9), seed)
    assert order[seed] == ()
    for index, options in order.items():
        if index != seed:
            assert options, index
        for q in options:
            assert max(abs(q[0] - index[0]), abs(q[1] - index[1])) == 1
            assert (abs(q[0] - seed[0]) + abs(q[1] - seed[1])
                    < abs(index[0] - seed[0]) + abs(index[1] - seed[1]))
    assert order[(seed[0] + 1, seed[1] + 1)][-1] == seed          # the diagonal last


def test_a_serial_sweep_solves_every_point_warm(serial_library):
    sweep = serial_library.sweeps["torque_change"]
    assert sweep.complete and serial_library.counts()["torque_change"] == \
        {"solved": 6, "failed": 0, "missing": 0}
    for (i, j), point in sweep.points.items():
        solution = point.solution
        assert solution.success and solution.step == ocp.Step(LENGTHS[i], DURATIONS[j])
        if point.source != (-1, -1):
            assert len(point.warm.stages) == 1 and point.warm.iterations <= 10
    # J_TC of the full-reach walk grows with T (more time at the same torques), J_CE too
    energy = sweep.metric("energy")
    assert np.all(np.diff(energy, axis=1) > 0)
    assert np.all(sweep.metric("zmp_margin") > 0)


def test_two_processes_give_the_same_library_as_the_serial_sweep(serial_library):
    with open_executor(2) as executor:
        parallel = lib.sweep(LENGTHS, DURATIONS, TC, executor=executor)
    _same(serial_library, parallel)


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="Dask's distributed is not installed: pip install '.[distributed]'")
@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_same_library(serial_library, tmp_path):
    with open_executor(2, "local") as executor:
        on_dask = lib.sweep(LENGTHS, DURATIONS, TC, executor=executor)
    _same(serial_library, on_dask)
    serial = lib.save_library(tmp_path / "serial.h5", serial_library)
    dask = lib.save_library(tmp_path / "dask.h5", on_dask)
    assert _file_groups(dask) == _file_groups(serial)    # no warm group where serial has none


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="Dask's distributed is not installed: pip install '.[distributed]'")
@pytest.mark.slow
def test_a_dask_worker_killed_mid_sweep_is_replaced_and_the_library_is_the_same(serial_library):
    """A fault on the distributed engine: a worker's process is killed (SIGKILL) while it solves
    a point. Its nanny starts another, the scheduler runs the lost job again, and the library
    equals the serial one point for point."""
    import os
    import signal

    with open_executor(2, "local") as executor:
        client = executor._client
        killed = []

        def kill_one_worker(update):
            busy = [worker for worker, keys in client.processing().items() if keys]
            if busy and not killed:                     # a worker in the middle of a point
                os.kill(client.run(os.getpid)[busy[0]], signal.SIGKILL)
                killed.append(busy[0])

        faulted = lib.sweep(LENGTHS, DURATIONS, TC, executor=executor, progress=kill_one_worker)
    assert killed
    _same(serial_library, faulted)


def test_an_interrupted_sweep_resumes_from_its_file_to_the_same_library(tmp_path, serial_library):
    path = tmp_path / "library.h5"
    seen = []

    def stop_after_three(update):
        seen.append(update.done)
        if update.done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        lib.sweep(LENGTHS, DURATIONS, TC, out=path, checkpoint_seconds=0.0,
                  progress=stop_after_three)
    partial = lib.load_library(path)               # the checkpoint is a whole, valid file
    assert 1 <= partial.counts()["torque_change"]["solved"] < 6
    assert sorted(p.name for p in tmp_path.iterdir()) == [".library.h5.journal", "library.h5"]
    assert not list(tmp_path.rglob("*.tmp"))                # no temporary left
    starts = []
    resumed = lib.sweep(LENGTHS, DURATIONS, TC, out=path,
                        progress=lambda update: starts.append(update.done))
    assert starts[0] == partial.counts()["torque_change"]["solved"]   # only the rest solved
    _same(serial_library, resumed)
    _same(serial_library, lib.load_library(path))
    assert [p.name for p in tmp_path.iterdir()] == ["library.h5"]   # the journal compacted


def test_a_serial_sweep_reports_and_checkpoints_every_finished_point(tmp_path, monkeypatch):
    """One point at a time: a progress line after each, and with ``checkpoint_seconds = 0`` a
    checkpoint after each, the first one included (the file whole, then a journal entry with
    the one new point)."""
    seen, written = [], []
    real_save, real_append = lib.save_library, library_store.append_journal

    def counting_save(path, library, command=None, overwrite=False):
        written.append(library.counts()["torque_change"]["solved"])
        return real_save(path, library, command, overwrite)

    def counting_append(path, library, finished, command=None):
        written.append(library.counts()["torque_change"]["solved"])
        assert len(finished["torque_change"]) == 1               # only the point since
        return real_append(path, library, finished, command)

    monkeypatch.setattr(library_store, "save_library", counting_save)
    monkeypatch.setattr(library_store, "append_journal", counting_append)
    lib.sweep(LENGTHS, DURATIONS, TC, out=tmp_path / "library.h5", checkpoint_seconds=0.0,
              progress=lambda update: seen.append(update.done))
    assert seen[0] == 0 and seen[-1] == 6
    assert all(b - a <= 1 for a, b in zip(seen, seen[1:])), seen
    assert written[:6] == [1, 2, 3, 4, 5, 6]
    written.clear()
    lib.sweep(LENGTHS, DURATIONS, TC, out=tmp_path / "other.h5",
              checkpoint_seconds=lib.CHECKPOINT_SECONDS)
    assert written[0] == 1 and written[-1] == 6       # the first point's checkpoint, the last


class _ResultsApart(SerialExecutor):
    """Serial, but each part of a job's result comes back through its own pickle, as Dask
    serializes a tuple's items apart (two references to one object become two objects)."""

    def submit(self, fn, /, *args, **kwargs):
        done = super().submit(fn, *args, **kwargs)
        if done.exception() is not None:
            return done
        apart = Future()
        apart.set_running_or_notify_cancel()
        apart.set_result(tuple(pickle.loads(pickle.dumps(part)) for part in done.result()))
        return apart


def _file_groups(path) -> dict[str, list[str]]:
    with h5py.File(path, "r") as handle:
        sub = handle["library/torque_change"]
        return {name: sorted(sub[name]) for name in ("points", "warm")}


def test_a_scheduler_that_serializes_apart_writes_the_serial_file(tmp_path, serial_library):
    apart = lib.sweep(LENGTHS, DURATIONS, TC, executor=_ResultsApart())
    _same(serial_library, apart)
    serial = lib.save_library(tmp_path / "serial.h5", serial_library)
    other = lib.save_library(tmp_path / "apart.h5", apart)
    assert _file_groups(other) == _file_groups(serial)
    warm = [point.warm is point.solution
            for point in apart.sweeps["torque_change"].points.values()]
    assert warm == [point.warm is point.solution
                    for point in serial_library.sweeps["torque_change"].points.values()]


def test_the_root_step_is_the_grids_first_point_whatever_the_order(tmp_path, serial_library):
    sweep = serial_library.sweeps["torque_change"]
    reordered = dataclasses.replace(serial_library, sweeps={"torque_change": dataclasses.replace(
        sweep, points=dict(reversed(list(sweep.points.items()))))})
    for name, library in (("first.h5", serial_library), ("second.h5", reordered)):
        path = lib.save_library(tmp_path / name, library)
        assert store.load(path).step == ocp.Step(LENGTHS[0], DURATIONS[0])


def test_a_file_of_another_library_is_refused_before_any_solve(tmp_path, serial_library):
    path = tmp_path / "library.h5"
    lib.save_library(path, serial_library)
    with pytest.raises(ValueError, match="durations"):
        lib.sweep(LENGTHS, [0.7, 0.9], TC, out=path)


def test_failed_points_are_reported_not_dropped():
    settings = lib.Settings(ipopt_options={"max_iter": 1})
    failed = lib.sweep(LENGTHS, DURATIONS, TC, settings=settings)
    sweep = failed.sweeps["torque_change"]
    assert failed.counts()["torque_change"] == {"solved": 0, "failed": 6, "missing": 0}
    seed = lib.seed_index(np.array(LENGTHS), np.array(DURATIONS), ocp.Step.paper())
    assert "Maximum_Iterations_Exceeded" in sweep.points[seed].message
    assert sweep.points[seed].attempts == 1
    others = [p for index, p in sweep.points.items() if index != seed]
    assert all(p.status == lib.FAILED and "no neighbour" in p.message for p in others)
    assert np.isnan(sweep.metric("energy")).all()


def test_a_point_that_fails_is_tried_again_from_its_next_neighbour(monkeypatch, serial_library):
    real = library_solve.solve_point
    target = ocp.Step(0.08, 0.7)          # grid (2, 0): candidates (1, 0), (2, 1), (1, 1)
    first = ocp.Step(0.07, 0.7)

    def failing_from_the_first(step, robot, cost, settings, guess, **keywords):
        if step == target and guess is not None and guess.step == first:
            settings = lib.Settings(ipopt_options={"max_iter": 0})
        return real(step, robot, cost, settings, guess, **keywords)

    monkeypatch.setattr(library_solve, "solve_point", failing_from_the_first)
    retried = lib.sweep(LENGTHS, DURATIONS, TC)
    point = retried.sweeps["torque_change"].points[(2, 0)]
    assert lib.candidates((3, 2), (1, 1))[(2, 0)] == ((1, 0), (2, 1), (1, 1))
    assert point.status == lib.SOLVED and point.attempts == 2 and point.source == (2, 1)
    reference = serial_library.sweeps["torque_change"].points[(2, 0)].solution
    assert point.solution.torque_change == pytest.approx(reference.torque_change, rel=1e-6)


def test_a_job_that_raises_is_a_failed_attempt_retried_not_the_end_of_the_sweep(monkeypatch):
    real = library_solve.solve_point
    target, first = ocp.Step(0.08, 0.7), ocp.Step(0.07, 0.7)

    def crashing_from_the_first(step, robot, cost, settings, guess, **keywords):
        if step == target and guess is not None and guess.step == first:
            raise RuntimeError("worker lost")          # a crashed worker, a CasADi error ...
        return real(step, robot, cost, settings, guess, **keywords)

    monkeypatch.setattr(library_solve, "solve_point", crashing_from_the_first)
    retried = lib.sweep(LENGTHS, DURATIONS, TC)
    point = retried.sweeps["torque_change"].points[(2, 0)]
    assert point.status == lib.SOLVED and point.attempts == 2 and point.source == (2, 1)
    assert retried.counts()["torque_change"] == {"solved": 6, "failed": 0, "missing": 0}

    def always_crashing(step, robot, cost, settings, guess, **keywords):
        if step == target:
            raise RuntimeError("worker lost")
        return real(step, robot, cost, settings, guess, **keywords)

    monkeypatch.setattr(library_solve, "solve_point", always_crashing)
    failed = lib.sweep(LENGTHS, DURATIONS, TC).sweeps["torque_change"].points[(2, 0)]
    assert failed.status == lib.FAILED and "RuntimeError: worker lost" in failed.message
    assert failed.attempts == 3                        # every candidate tried, then reported


def test_a_resumed_sweep_goes_on_from_the_retry_state_of_its_file(monkeypatch, tmp_path):
    """A point that failed an attempt before the interruption is not tried again from the same
    candidate: the file keeps which candidate is next, the tries and the last failure."""
    real = library_solve.solve_point
    target, first, second = ocp.Step(0.08, 0.7), ocp.Step(0.07, 0.7), ocp.Step(0.08, 0.8)
    calls = []

    def lost_once(step, robot, cost, settings, guess, **keywords):     # a worker lost once, from (1, 0)
        source = None if guess is None else guess.step
        calls.append((step, source))
        if step == target and source == first and calls.count((step, source)) == 1:
            raise RuntimeError("worker lost")
        return real(step, robot, cost, settings, guess, **keywords)

    monkeypatch.setattr(library_solve, "solve_point", lost_once)
    uninterrupted = lib.sweep(LENGTHS, DURATIONS, TC)
    assert uninterrupted.sweeps["torque_change"].points[(2, 0)].attempts == 2
    calls.clear()

    def interrupted(step, robot, cost, settings, guess, **keywords):   # Ctrl-C during (2, 0)'s retry
        if step == target and guess is not None and guess.step == second:
            raise KeyboardInterrupt
        return lost_once(step, robot, cost, settings, guess, **keywords)

    path = tmp_path / "library.h5"
    monkeypatch.setattr(library_solve, "solve_point", interrupted)
    with pytest.raises(KeyboardInterrupt):
        lib.sweep(LENGTHS, DURATIONS, TC, out=path, checkpoint_seconds=0.0)
    pending = lib.load_library(path).sweeps["torque_change"].pending
    assert list(pending) == [(2, 0)]
    retry = pending[(2, 0)]
    assert (retry.candidate, retry.tries) == (1, 1)
    assert retry.last.status == lib.FAILED and "RuntimeError: worker lost" in retry.last.message
    monkeypatch.setattr(library_solve, "solve_point", lost_once)
    calls.clear()
    resumed = lib.sweep(LENGTHS, DURATIONS, TC, out=path)
    assert (target, second) in calls and (target, first) not in calls    # not tried again
    _same(uninterrupted, resumed)
    _same(uninterrupted, lib.load_library(path))
    assert resumed.sweeps["torque_change"].pending == {}


def test_the_graded_repair_splits_a_failing_interval_by_the_root_of_its_excess():
    tolerance = 1e-6
    excess = np.array([-1.0, 1e-6, 1.1e-6, 4e-6, 1e-4])
    # c Δ² / 8 above the bound: p parts divide it by p²; 1.5 √(v / tol) parts, 2 to 8
    np.testing.assert_array_equal(ocp.solver.graded_parts(excess, tolerance), [1, 1, 2, 3, 8])


@pytest.mark.slow
def test_a_point_is_solved_first_on_its_neighbour_s_repaired_mesh():
    """The paper's minimum CE touches the ZMP bound between the library mesh's points: the seed
    is repaired; the march starts its neighbour on that repaired mesh (warm from the seed's
    solution there), so the neighbour ends on it or on a refinement of it, its solve on the
    library's mesh the one it makes without the repaired neighbour."""
    settings = lib.Settings(intervals=20)
    swept = lib.sweep([0.065, 0.07], [0.8, 0.85], ("energy",), settings=settings, progress=False)
    points = swept.sweeps["energy"].points
    seed, neighbour = points[(1, 0)], points[(0, 0)]
    assert neighbour.source == (1, 0) and seed.status == neighbour.status == lib.SOLVED
    for point in (seed, neighbour):    # feasible; their J_CE is their quadrature's, not the walk's
        assert point.solution.converged and not point.solution.violations
        assert point.solution.success or "not the integral" in point.message
    assert seed.solution.intervals > settings.intervals                   # repaired
    assert set(seed.solution.transcription.mesh) <= set(neighbour.solution.transcription.mesh)
    robot, step = ocp.Robot.paper(), ocp.Step(0.065, 0.8)
    alone = ocp.solve(ocp.Problem(robot, step, "energy"),
                      ocp.DirectCollocation(intervals=20, dense_repair=0,
                                            ipopt_options=dict(settings.ipopt_options)),
                      initial_guess=seed.warm)
    assert neighbour.warm.objective == alone.objective
    assert neighbour.warm.w.tobytes() == alone.w.tobytes()
    assert not alone.success      # the library's mesh alone fails the dense check here


@pytest.mark.slow
def test_the_graded_repair_passes_the_dense_check_of_the_paper_minimum_ce():
    cold = ocp.solve(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper(), "energy"), ocp.DirectCollocation(dense_repair=0))
    assert cold.converged and cold.violations            # it touches a bound between points
    repaired = ocp.solver.repair_dense(cold, 10, graded=True)
    # feasible between the points; its J is its quadrature's, not its walk's (docs/model.md §5)
    assert repaired.converged and not repaired.violations, repaired.failure
    assert set(cold.transcription.mesh) <= set(repaired.transcription.mesh)   # only refined
    assert repaired.constraint_max.max() <= ocp.solution.dense_tolerance()


@pytest.fixture(scope="module")
def exact_seed() -> ocp.Solution:
    return ocp.solve(ocp.Problem(ocp.Robot.consistent(), ocp.Step.preset("consistent"), "energy", periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=20, dense_repair=0))


@pytest.mark.slow
def test_an_exact_neighbour_is_re_solved_on_its_own_phases_and_mesh(monkeypatch, exact_seed):
    """The consistent library's warm path: a converged exact-friction guess gives its NLP as it
    is (phases, mesh), so no phase mesh is rebuilt and no smooth solve is made."""
    robot, step = ocp.Robot.consistent(), ocp.Step(0.075, 0.85)
    assert exact_seed.converged and exact_seed.phase_signs

    def no_rebuild(*args, **kwargs):
        raise AssertionError("the phase mesh was rebuilt")

    monkeypatch.setattr(ocp.exact, "phase_mesh", no_rebuild)
    warm = ocp.solve(ocp.Problem(robot, step, "energy", periodic_vertical_velocity=True, friction_sign="exact"), ocp.DirectCollocation(intervals=20, dense_repair=2), initial_guess=exact_seed)
    assert warm.success, warm.failure        # v keeps each phase's sign between the points too
    assert warm.phase_signs == exact_seed.phase_signs
    assert all(stage.friction_smoothing == 0.0 for stage in warm.stages)   # no smooth solve
    assert warm.mesh_times[-1] == pytest.approx(0.85)      # the phases fill the new step time
    state, _ = warm.states_at(np.array([0.0, 0.85]))
    assert state[0, 0] == pytest.approx(-0.0375) and state[0, 1] == pytest.approx(0.0375)


@pytest.mark.parametrize("lengths, durations, message", [
    ("0.12:0.02:3", "0.7:0.8:2", "lengths = '0.12:0.02:3': STOP must be above START"),
    ("0.02:0.12:1", "0.7:0.8:2", "COUNT = 1 is not allowed"),
    ("0.02:0.12", "0.7:0.8:2", "START:STOP:COUNT"),
    ([0.06, 0.06], [0.7, 0.8], "lengths .* rise strictly"),
    ([0.06, 0.07], [0.7, 11.0], "durations: Step.duration"),
    ([0.06, 0.9], [0.7, 0.8], "lengths: Step.length"),
    ((0.02, 0.12, 1), "0.7:0.8:2", r"lengths = \(0.02, 0.12, 1\): COUNT = 1 is not allowed"),
    ("0.02:0.12:3", (1.2, 0.4, 9), r"durations = \(1.2, 0.4, 9\): STOP must be above START"),
    (("a", 0.12, 3), "0.7:0.8:2", r"\(start, stop, count\) needs numbers"),
])
def test_a_bad_grid_is_refused_naming_it(lengths, durations, message):
    with pytest.raises(ValueError, match=message):
        lib.sweep(lengths, durations, TC)


def test_the_default_axes_are_the_documented_linspaces():
    robot = ocp.Robot.preset("paper")
    lengths, durations = check_grid(lib.DEFAULT_LENGTHS, lib.DEFAULT_DURATIONS, robot)
    assert np.array_equal(lengths, np.linspace(0.02, 0.12, 11))
    assert np.array_equal(durations, np.linspace(0.4, 1.2, 9))
    # a tuple of three numbers whose last is a float is three values, not (start, stop, count)
    assert np.array_equal(check_grid((0.05, 0.06, 0.07), [0.7, 0.8], robot)[0],
                          [0.05, 0.06, 0.07])
    assert np.array_equal(check_grid("0.02:0.12:11", "0.4:1.2:9", robot)[0], lengths)


def test_bad_costs_and_settings_are_refused():
    with pytest.raises(ValueError, match="costs"):
        lib.sweep(LENGTHS, DURATIONS, ("speed",))
    with pytest.raises(ValueError, match="settings.intervals"):
        lib.sweep(LENGTHS, DURATIONS, TC, settings=lib.Settings(intervals=0))


# ---------------------------------------------------------------- item 3: storage


def test_the_library_file_reads_back_every_point_exactly(tmp_path, serial_library):
    path = lib.save_library(tmp_path / "library.h5", serial_library, command="test")
    assert lib.is_library(path)
    back = lib.load_library(path)
    _same(serial_library, back)
    for name in lib.METRICS:
        np.testing.assert_array_equal(back.sweeps["torque_change"].metric(name),
                                      serial_library.sweeps["torque_change"].metric(name))
    assert store.load(path).robot == serial_library.robot     # a results file like the others


def _groups(handle) -> list[str]:
    """Every group's path in an HDF5 file."""
    found: list[str] = []
    handle.visititems(lambda name, item: found.append(name)
                      if isinstance(item, h5py.Group) else None)
    return found


def test_a_version_1_library_file_reads_what_it_lacks_as_its_writer_did(tmp_path,
                                                                        serial_library):
    """Written before the graded repair (no ``repair``: bisection) and before the retry state
    was kept (no ``retry/``: nothing waits); a version-2 file without them is incomplete."""
    path = lib.save_library(tmp_path / "library.h5", serial_library)
    for version in (1, 2):
        edited = tmp_path / f"v{version}.h5"
        edited.write_bytes(path.read_bytes()[store.USERBLOCK_SIZE:])   # editable: no header
        with h5py.File(edited, "r+") as f:
            f.attrs["format_version"] = version
            del f["library"].attrs["repair"]
            del f["library/torque_change/retry"]
            if version == 1:    # written before the library kept its problem and the robot its
                del f["library/problem"]                                  # limits and margin
                for group in (key for key in _groups(f) if key.endswith("/robot")):
                    for key in ("contact_margin", "ankle_torque_max", "prismatic_torque_max"):
                        del f[group].attrs[key]
        if version == 1:
            back = lib.load_library(edited)
            assert back.settings == dataclasses.replace(serial_library.settings, repair="bisect")
            assert back.sweeps["torque_change"].pending == {}
            _same(serial_library, back)
        else:
            with pytest.raises(store.NotOurFile, match="incomplete: cannot read /library"):
                lib.load_library(edited)


def test_a_results_file_without_a_library_is_not_one(tmp_path, paper_tc):
    path = store.save(tmp_path / "one.h5", paper_tc)
    assert not lib.is_library(path)
    with pytest.raises(store.NotOurFile, match="no gait library"):
        lib.load_library(path)


# ---------------------------------------------------------------- item 4: lookup


def test_the_lookup_at_a_grid_point_is_that_point_s_optimum(serial_library):
    times = np.random.default_rng(0).uniform(0.0, 0.7, 500)
    for (i, j), point in serial_library.sweeps["torque_change"].points.items():
        found = serial_library.trajectory(LENGTHS[i], DURATIONS[j])
        t = times * DURATIONS[j] / 0.7
        state, jerk = found.states_at(t)
        expected, expected_jerk = point.solution.states_at(t)
        np.testing.assert_allclose(state, expected, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(jerk, expected_jerk, rtol=1e-9, atol=1e-9)


def test_the_lookup_between_grid_points_keeps_the_step_s_boundary_conditions(serial_library):
    found = serial_library.trajectory(0.0734, 0.761)
    assert isinstance(found, Lookup) and found.step == ocp.Step(0.0734, 0.761)
    samples = found.sample(101)
    assert set(samples) == set(ocp.SAMPLE_FIELDS) and samples["t"][-1] == pytest.approx(0.761)
    assert samples["x"][0] == pytest.approx(-0.0367, abs=1e-12)
    assert samples["x"][-1] == pytest.approx(0.0367, abs=1e-12)
    assert samples["xd"][0] == pytest.approx(samples["xd"][-1], abs=1e-9)
    assert samples["y"][0] == pytest.approx(samples["y"][-1], abs=1e-12)
    # a chain of integrators: the velocity is the derivative of the position
    t = np.linspace(0.01, 0.75, 50)
    state, _ = found.states_at(t)
    ahead, _ = found.states_at(t + 1e-6)
    np.testing.assert_allclose((ahead[0] - state[0]) / 1e-6, state[2], rtol=1e-4, atol=1e-6)
    energy, _ = ocp.accuracy.independent_quadrature(found, 2001)
    corners = [serial_library.sweeps["torque_change"].points[k].solution.energy
               for k in ((1, 0), (1, 1), (2, 0), (2, 1))]
    assert min(corners) * 0.99 < energy < max(corners) * 1.01


def test_a_lookup_outside_the_grid_or_of_another_cost_is_refused(serial_library):
    with pytest.raises(ValueError, match="length"):
        serial_library.trajectory(0.09, 0.75)
    with pytest.raises(ValueError, match="duration"):
        serial_library.trajectory(0.07, 0.9)
    with pytest.raises(ValueError, match="cost = 'energy' is not in this library"):
        serial_library.trajectory(0.07, 0.75, cost="energy")


# ---------------------------------------------------------------- item 5: the command


@pytest.mark.parametrize("flags, named", [
    (["--lengths", "0.12:0.02:3"], "--lengths"),
    (["--lengths", "0.02:0.12:1"], "--lengths"),
    (["--durations", "0.4:11:3"], "--durations"),
    (["--workers", "0"], "--workers"),
    (["--scheduler", "nowhere"], "--scheduler"),
])
def test_the_library_command_refuses_bad_flags_in_one_line_before_any_solve(tmp_path, capsys,
                                                                             flags, named):
    from compare.cli import main

    out = tmp_path / "library.h5"
    assert main(["library", *flags, "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("biped: error: ") and named in error and "\n" not in error
    assert not out.exists()


def test_the_library_command_writes_a_library_its_figures_and_shows_it(tmp_path, capsys):
    from compare.cli import main

    out, figures = tmp_path / "library.h5", tmp_path / "figures"
    assert main(["library", "--lengths", "0.06:0.07:2", "--durations", "0.7:0.8:2", "--cost",
                 "torque_change", "--out", str(out), "--figures", str(figures)]) == 0
    printed, logged = capsys.readouterr()
    assert "torque_change: 4 solved, 0 failed of 4" in printed
    # standard error is no terminal here: plain progress lines instead of a bar
    assert "library: 100% 4/4" in logged.splitlines()[-1] and "failed=0" in logged
    assert sorted(p.name for p in figures.iterdir()) == [
        "library_energy.png", "library_failures.png", "library_height.png"]
    library = lib.load_library(out)
    assert library.counts()["torque_change"]["solved"] == 4
    assert main(["show", str(out)]) == 0
    shown = capsys.readouterr().out
    assert "gait library" in shown and "torque_change: 4 solved, 0 failed, 0 not yet" in shown
    j = library.sweeps["torque_change"].metric("torque_change")[0, 0]
    assert f"{j:9.4g}".strip() in shown


@pytest.mark.parametrize("options", [
    {"with_crossval": True, "with_sensitivity": True, "consistent": "consistent"},
    {"with_crossval": False, "with_sensitivity": False, "consistent": None},
])
def test_the_reproduce_bar_counts_every_message_of_reproduce(monkeypatch, options):
    from types import SimpleNamespace

    from compare import reproduction
    from compare.settings import Study

    def run(*args, cost="energy", height=None, **kwargs):
        return SimpleNamespace(energy=1.0 if height is None else 2.0 + (height or 0),
                               torque_change=1.0, success=True, problem=args[0])

    monkeypatch.setattr(reproduction.ga, "optimize", run)
    monkeypatch.setattr(reproduction.ocp, "solve", run)
    refined = SimpleNamespace(objective=0.5, energy=0.5, success=True)
    def crossvalidate(*args, progress=None, **kwargs):
        stages = reproduction.CROSSVAL_STAGES
        for done, stage in enumerate(stages):           # as the real one announces them
            progress(reproduction.Update(done, len(stages), stage))
        progress(reproduction.Update(len(stages), len(stages)))
        return SimpleNamespace(refinement=refined)

    monkeypatch.setattr(reproduction, "crossvalidate", crossvalidate)
    monkeypatch.setattr(reproduction.ga, "refine_genes", lambda *a, **k: refined)  # refine_runs
    monkeypatch.setattr(reproduction, "torque_change_reference",     # the consistent baseline
                        lambda *a, **k: SimpleNamespace(energy=3.0, success=True))
    messages = []
    options = dict(options)
    name = options.pop("consistent")
    consistent = Study.preset(name) if name else None
    reproduction.reproduce(progress=messages.append, consistent=consistent, **options)
    total = reproduction.progress_steps(
        Study.preset("paper"), with_crossval=options["with_crossval"],
        with_sensitivity=options["with_sensitivity"], consistent=consistent)
    assert [update.done for update in messages] == [*range(total), total]
    assert {update.total for update in messages} == {total}
    assert total > 2 * len(Study.preset("paper").comparison.heights)


def test_point_metrics_are_computed_once_and_written_onto_nothing():
    """The metrics of an optimum are kept beside it, not written onto the frozen ocp.Solution,
    and go when it goes."""
    import gc

    from compare.library import points as library_points

    solution = ocp.solve(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper(), "torque_change"), ocp.DirectCollocation(intervals=8))
    before = dict(vars(solution))
    first = library_points.point_metrics(solution)
    assert library_points.point_metrics(solution) is first
    assert vars(solution).keys() == before.keys()
    key = id(solution)
    del solution
    gc.collect()
    assert key not in library_points._METRICS


def test_a_solved_point_without_its_solution_is_named():
    """A library whose solved point holds no solution (what only a damaged file could give):
    its metrics and its lookup name the point instead of failing on ``None``."""
    lengths, durations = np.array(LENGTHS[:2]), np.array(DURATIONS)
    lonely = lib.Point(lib.SOLVED, "", (-1, -1), 1, None, None, 0.0)
    settings = lib.Settings()
    library = lib.Library(settings.problem.robot, settings, lengths, durations,
                          {"torque_change": lib.Sweep("torque_change", lengths, durations,
                                                      {(0, 1): lonely})})
    with pytest.raises(ValueError, match=r"torque_change library's point \(0, 1\) is solved "
                                         r"but holds no solution"):
        library.sweeps["torque_change"].metric("energy")
    with pytest.raises(ValueError, match=r"point \(0, 1\) is solved but holds no solution"):
        library.trajectory(LENGTHS[0], DURATIONS[1], "torque_change")


def test_a_library_of_another_robot_keeps_its_problem_and_resumes(tmp_path):
    """The sweep's problem is in its file (``library/problem/``): read back it is the problem
    swept, its robot included, so the same sweep resumes instead of being refused as another."""
    robot = ocp.Robot.paper(pinion_radius=0.03)
    settings = lib.Settings(problem=ocp.Problem.paper().replace(robot=robot), intervals=8)
    path = tmp_path / "library.h5"
    swept = lib.sweep([0.06, 0.07], [0.8, 0.9], TC, settings=settings, out=path, progress=False)
    back = lib.load_library(path)
    assert back.settings == settings and back.settings.problem.robot.pinion_radius == 0.03
    resumed = lib.sweep([0.06, 0.07], [0.8, 0.9], TC, settings=settings, out=path, progress=False)
    assert resumed.counts() == swept.counts()
