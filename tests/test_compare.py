"""Cross-validation, the comparison, the HDF5 file and the ``biped`` command."""

import dataclasses
import datetime as dt
import numbers
import shutil

import h5py
import numpy as np
import pytest

import compare
import compare.library
import compare.tables
import ga
import ocp
from compare import store
from compare.store import mapping
from compare.cli import main
from compare.reproduction import Reductions, run_names
from compare.settings import ComparisonSettings, Study


def paper_study(step, robot, base="paper"):
    """The study of a preset with the tests' step and robot."""
    study = base if isinstance(base, Study) else Study.preset(base)
    return study.with_problem(step=step, robot=robot)


@pytest.fixture(scope="module")
def reproduction(step, robot):
    """The comparison without the sensitivity study (the cross-validation included)."""
    return compare.reproduce(paper_study(step, robot), with_sensitivity=False)


@pytest.fixture(scope="module")
def saved(reproduction, tmp_path_factory):
    path = tmp_path_factory.mktemp("results") / "results.h5"
    fake_study = compare.Sensitivity(
        labels=("a", "b"), friction=("paper", "joint"), pinion_radius=(0.01, 0.04),
        gene_ranges=("preset", "preset"),
        reduction_vs_torque_change={"ga": np.array([0.1, 0.2]), "collocation": np.array([0.3, 0.4])},
        reduction_vs_constant_height={"ga": np.array([0.5, 0.6]),
                                      "collocation": np.array([0.7, 0.8])},
        best_height={"ga": ("height_100mm", "height_250mm"),
                     "collocation": ("height_100mm", "height_100mm")})
    full = compare.Reproduction(reproduction.robot, reproduction.step, reproduction.runs,
                                reproduction.comparison, reproduction.crossval, fake_study, 1.0)
    compare.save(path, full, command="biped reproduce --out results.h5")
    return path, full


def test_reductions_by_hand():
    r = Reductions.of({"energy": 0.7, "torque_change": 1.0, "height_100mm": 0.8,
                       "height_200mm": 0.9})
    assert r.vs_torque_change == pytest.approx(0.3)
    assert r.vs_constant_height == pytest.approx(1 - 0.7 / 0.8)
    assert r.best_height == "height_100mm"


@pytest.mark.slow
def test_comparison_has_every_run_by_both_methods(reproduction):
    names = run_names(list(Study.preset().comparison.heights))
    assert reproduction.comparison.names == tuple(names)
    for method in ("ga", "collocation"):
        # every run succeeds but the free collocation minimum CE: feasible, its J not its walk's
        expected = [not (method == "collocation" and name == "energy") for name in names]
        assert reproduction.comparison.success[method].tolist() == expected
        free = reproduction.runs[(method, "energy")]
        assert free.success or (free.converged and not free.violations
                                and "not the integral of the walk" in free.failure)
        energies = dict(zip(names, reproduction.comparison.energy[method]))
        # the minimum-CE run has the lowest J_CE of its method
        assert energies["energy"] == min(energies.values())


@pytest.mark.slow
def test_crossvalidation_order_on_the_paper_step(reproduction):
    for cost, report in reproduction.crossval.items():
        assert report.order_ok, report.message
        v = report.values
        assert v["free"] <= v["refined"] * 1.01 <= v["ga"] * 1.01 * 1.01
        # (a): the GA's J_CE by the collocation quadrature agrees with its own quadrature
        if cost == "energy":
            assert abs(report.gaps["quadrature"]) < 0.01
    metrics = reproduction.crossval["energy"].metrics
    assert metrics["ga"]["zmp_margin"] > 0 and metrics["ga"]["contact_margin"] > 0


@pytest.mark.slow
def test_crossvalidation_runs_cmaes_on_the_ga_budget(reproduction):
    for cost, report in reproduction.crossval.items():
        peer, best = report.cmaes, report.ga_result
        assert peer.optimizer == "cmaes" and best.optimizer == "ga"
        assert peer.evaluations == best.evaluations                    # the same budget
        assert np.array_equal(peer.bounds.lower, best.bounds.lower)   # the same box
        assert report.values["cmaes"] == getattr(peer, cost)
        assert report.gaps["cmaes_vs_ga"] == pytest.approx(1 - getattr(peer, cost)
                                                           / getattr(best, cost))
        # a refinement starts at the GA's optimum and never ends above it (CMA-ES against the
        # GA or the refinement is a figure of benchmarks/ga.py, not a property of the methods)
        assert report.values["refined"] <= report.values["ga"] * (1 + compare.crossval.ORDER_TOLERANCE)
        assert "cmaes" in compare.crossval.summary(report)


def test_order_check_reports_loudly():
    ok, message = compare.crossval.order_message({"ga": 1.0, "refined": 1.2, "free": 0.5})
    assert not ok and message.startswith("ORDER VIOLATED") and "ABOVE the GA" in message
    ok, message = compare.crossval.order_message({"ga": 1.0, "refined": 0.5, "free": 0.9})
    assert not ok and "free collocation J" in message


@pytest.mark.slow
def test_file_layout(saved):
    path, full = saved
    with h5py.File(path, "r") as f:
        dt.datetime.fromisoformat(f.attrs["created"])
        for key in ("package_version", "casadi_version", "command"):
            assert f.attrs[key]
        assert f["robot"].attrs["mass"] == 1.75 and f["step"].attrs["duration"] == 0.8
        run = f["runs/ga/energy"]
        assert list(run["genes"].attrs["names"]) == list(ga.GENE_NAMES)
        assert list(run["history"].attrs["columns"]) == ["generation", "best", "mean", "std"]
        for key in ocp.SAMPLE_FIELDS:
            assert run[key].attrs["units"] == ocp.SAMPLE_UNITS[key]
            assert f["runs/collocation/height_100mm"][key].shape == (2001,)
        assert np.isnan(f["runs/collocation/energy"].attrs["height"])
        assert f["runs/collocation/height_125mm"].attrs["height"] == 0.125
        assert f["comparison"].attrs["paper_reduction_vs_torque_change"] == 0.30
        assert f["comparison"].attrs["paper_reduction_vs_constant_height"] == 0.24
        assert "reduction_vs_torque_change" in f["comparison/ga"].attrs
        assert "crossval/energy/free" in f and "sensitivity/ga" in f


@pytest.mark.slow
def test_round_trip_of_every_result_type(saved):
    path, full = saved
    back = compare.load(path)
    assert back.robot == full.robot and back.step == full.step
    assert set(back.runs) == set(full.runs)
    for key, original in full.runs.items():
        loaded = back.runs[key]
        assert type(loaded) is type(original)
        assert loaded.energy == original.energy and loaded.success == original.success
        assert np.array_equal(loaded.constraint_max, original.constraint_max)
        a, b = original.sample(7), loaded.sample(7)
        for name in ocp.SAMPLE_FIELDS:
            assert np.allclose(a[name], b[name], rtol=1e-12, atol=1e-15)
    assert np.array_equal(back.runs[("ga", "energy")].history, full.runs[("ga", "energy")].history)
    for method in ("ga", "collocation"):
        assert back.comparison.reductions[method] == full.comparison.reductions[method]
        assert np.array_equal(back.comparison.energy[method], full.comparison.energy[method])
    report, original = back.crossval["energy"], full.crossval["energy"]
    assert report.values == original.values and report.message == original.message
    assert "cmaes" in report.values and report.cmaes.optimizer == "cmaes"
    assert np.array_equal(report.cmaes.genes, original.cmaes.genes)
    assert report.cmaes.evaluations == original.cmaes.evaluations
    assert np.array_equal(report.refinement.genes, original.refinement.genes)
    assert report.free.energy == original.free.energy
    assert back.sensitivity.labels == full.sensitivity.labels
    assert np.array_equal(back.sensitivity.reduction_vs_constant_height["collocation"],
                          full.sensitivity.reduction_vs_constant_height["collocation"])
    # a loaded solution warm-starts a new solve of the same shape
    loaded = back.runs[("collocation", "height_100mm")]
    warm = ocp.solve(ocp.Problem(back.robot, back.step, "energy", 0.1), ocp.DirectCollocation(continuation=[back.robot.friction_smoothing]), initial_guess=loaded)
    assert warm.transcription is loaded.transcription  # the same cached NLP
    assert warm.success and warm.iterations <= 10
    assert warm.energy == pytest.approx(loaded.energy, rel=1e-6)


@pytest.mark.slow
def test_a_crossvalidation_written_before_cmaes_still_loads(saved, tmp_path):
    path, full = saved
    older = tmp_path / "before_cmaes.h5"
    shutil.copy(path, older)
    older.write_bytes(older.read_bytes()[store.USERBLOCK_SIZE:])  # a file without the header
    with h5py.File(older, "r+") as f:
        f.attrs["format_version"] = 1
        for cost in f["crossval"]:
            del f[f"crossval/{cost}/cmaes"]
            del f[f"crossval/{cost}/metrics/cmaes"]
            del f[f"crossval/{cost}/values"].attrs["cmaes"]
            del f[f"crossval/{cost}/gaps"].attrs["cmaes_vs_ga"]
    report = compare.load(older).crossval["energy"]
    assert report.cmaes is None and "cmaes" not in report.values
    assert report.values["ga"] == full.crossval["energy"].values["ga"]
    text = compare.crossval.summary(report)
    assert "cmaes" not in text and "refined" in text


def _assert_same(loaded, original, where):
    """Every dataclass field of ``loaded`` equals ``original``'s, exactly (arrays, dicts, tuples
    and nested objects walked)."""
    if dataclasses.is_dataclass(original) and not isinstance(original, type):
        assert type(loaded) is type(original), where
        for f in dataclasses.fields(original):
            _assert_same(getattr(loaded, f.name), getattr(original, f.name), f"{where}.{f.name}")
    elif isinstance(original, dict):
        assert set(loaded) == set(original), where
        for key in original:
            _assert_same(loaded[key], original[key], f"{where}[{key!r}]")
    elif isinstance(original, (tuple, list)):
        assert type(loaded) is type(original) and len(loaded) == len(original), where
        for i, (a, b) in enumerate(zip(loaded, original)):
            _assert_same(a, b, f"{where}[{i}]")
    elif isinstance(original, np.ndarray):
        assert loaded.dtype == original.dtype and np.array_equal(loaded, original), where
    elif isinstance(original, ocp.collocation.Transcription):
        assert loaded is original, where  # the cached NLP of the same shape
    elif isinstance(original, (bool, np.bool_)):
        assert isinstance(loaded, (bool, np.bool_)) and loaded == original, where
    elif isinstance(original, numbers.Real):
        assert isinstance(loaded, numbers.Real) and not isinstance(loaded, (bool, np.bool_)), where
        assert loaded == original or (np.isnan(original) and np.isnan(loaded)), where
    else:  # text, None
        assert type(loaded) is type(original) and loaded == original, where


@pytest.mark.slow
def test_every_field_round_trips_exactly(saved):
    """The layout tables cover every field, and load gives back what save was given."""
    path, full = saved
    back = compare.load(path)
    for name in ("robot", "step", "runs", "comparison", "crossval", "sensitivity"):
        _assert_same(getattr(back, name), getattr(full, name), name)
    assert back.attributes["wall_time_s"] == full.wall_time


def test_the_layout_places_every_field():
    @dataclasses.dataclass
    class Item:  # annotations as text, as under ``from __future__ import annotations``
        value: "float"
        values: "np.ndarray"

    table = store.layout(Item, rest=store.ATTR, values=store.DATA)
    assert list(table.specs) == ["value", "values"]
    with pytest.raises(TypeError, match="Item.values: no HDF5 conversion .* 'np.ndarray'"):
        store.layout(Item, rest=store.ATTR)  # an array is not an attribute
    with pytest.raises(TypeError, match="Item.values has no place in the results file"):
        store.layout(Item, value=store.ATTR)
    with pytest.raises(TypeError, match="no field"):
        store.layout(Item, rest=store.ATTR, values=store.DATA, other=store.DATA)


@pytest.mark.slow
def test_older_files_without_the_newer_fields(reproduction, tmp_path):
    """A GA run's ``preset``, a solution's ``converged`` and the comparison's
    ``paper_best_height`` were not always stored in version-1 files."""
    best = dataclasses.replace(reproduction.runs[("ga", "energy")], preset="other")
    solution = reproduction.runs[("collocation", "energy")]
    table = dataclasses.replace(reproduction.comparison, paper_best_height=0.125)
    newer = dataclasses.replace(reproduction, runs={("ga", "energy"): best,
                                                    ("collocation", "energy"): solution},
                                comparison=table, crossval={})
    path = compare.save(tmp_path / "new.h5", newer)
    back = compare.load(path)
    assert back.runs[("ga", "energy")].preset == "other"
    assert back.comparison.paper_best_height == 0.125
    assert "125mm" in compare.table_text(back.comparison).splitlines()[-1]
    older = tmp_path / "older.h5"
    shutil.copy(path, older)
    older.write_bytes(older.read_bytes()[store.USERBLOCK_SIZE:])  # a file without the header
    with h5py.File(older, "r+") as f:
        f.attrs["format_version"] = 1
        del f["runs/ga/energy"].attrs["preset"]
        del f["runs/ga/energy"].attrs["optimizer"]
        del f["runs/collocation/energy"].attrs["converged"]
        del f["comparison"].attrs["paper_best_height"]
        for group in ("robot", "runs/collocation/energy/robot", "runs/ga/energy/robot"):
            for key in ("contact_margin", "ankle_torque_max", "prismatic_torque_max"):
                del f[group].attrs[key]  # written before the consistent problem's fields
    back = compare.load(older)
    assert back.robot == solution.robot
    assert back.runs[("collocation", "energy")].transcription is solution.transcription
    assert back.runs[("ga", "energy")].preset == "paper"
    assert back.runs[("ga", "energy")].optimizer == "ga"
    assert back.runs[("collocation", "energy")].converged == (solution.status == "Solve_Succeeded")
    assert back.comparison.paper_best_height == ComparisonSettings.preset("paper").paper_best_height


@pytest.fixture
def small_preset():
    """A study ``small``: the paper's with a 10 x 3 GA, one height and another paper height
    (built from the objects, no preset file)."""
    paper = Study.preset("paper")
    return Study("small", paper.problem,
                 paper.ga.replace(population=10, generations=3, name="small"),
                 paper.comparison.replace(heights=[0.1], paper_best_height=0.125))


def test_the_preset_reaches_every_run_and_the_table(step, robot, small_preset):
    result = compare.reproduce(paper_study(step, robot, small_preset), intervals=10,
                               with_sensitivity=False)
    assert result.comparison.names == ("energy", "torque_change", "height_100mm")
    for name in result.comparison.names:
        run = result.runs[("ga", name)]
        assert run.preset == "small" and run.population.shape[0] == 10 and len(run.history) == 3
    for report in result.crossval.values():
        assert report.ga_result.preset == "small"
    assert result.comparison.paper_best_height == 0.125
    assert compare.table_text(result.comparison).splitlines()[-1].split()[-1] == "125mm"
    with pytest.raises(ValueError, match="ga_result = a run of preset 'small'.* is not allowed"):
        compare.crossvalidate(paper_study(step, robot), ga_result=result.runs[("ga", "energy")])
    # the cross-validation's free optimum is the best known: never above the table's own run
    for cost, report in result.crossval.items():
        table_run = result.runs[("collocation", cost)]
        if table_run.success:
            assert report.free.success and getattr(report.free, cost) <= getattr(table_run, cost)
    with pytest.raises(ValueError, match="known_optima = .* is not allowed: pass free"):
        compare.crossvalidate(paper_study(step, robot, small_preset), "energy",
                              ga_result=result.runs[("ga", "energy")],
                              known_optima=[result.runs[("collocation", "torque_change")]])


@pytest.mark.slow
def test_refined_rows_reduce_against_their_own_refined_heights(step, robot, small_preset,
                                                                tmp_path):
    study = small_preset.replace(comparison=small_preset.comparison.replace(refine_runs=True))
    assert Study.preset("paper").comparison.refine_runs is False
    said = []
    result = compare.reproduce(paper_study(step, robot, study), intervals=10,
                               with_sensitivity=False, progress=said.append)
    total = compare.reproduction.progress_steps(study, with_sensitivity=False)
    assert [update.done for update in said] == [*range(total), total]
    assert all(update.message for update in said[:-1]) and said[-1].message == ""
    refined = result.refined
    assert refined.names == ("energy", "height_100mm")
    # the minimum CE is the cross-validation's refinement; the height is refined here
    assert refined.energy[0] == result.crossval["energy"].refinement.objective
    for name, value, success in zip(refined.names, refined.energy, refined.success):
        assert not success or value <= result.runs[("ga", name)].energy
    # "own" baseline: the GA's minimum-TC polynomial refined (the cross-validation's)
    assert refined.torque_change_energy == result.crossval["torque_change"].refinement.energy
    assert refined.reductions.vs_torque_change == pytest.approx(
        1 - refined.energy[0] / refined.torque_change_energy, rel=1e-12)
    assert refined.reductions.vs_constant_height == pytest.approx(
        1 - refined.energy[0] / refined.energy[1], rel=1e-12)
    assert "reduction by the refined min CE" in compare.tables.refined_text(refined)
    back = compare.load(compare.save(tmp_path / "refined.h5", result)).refined
    assert back.names == refined.names and np.array_equal(back.energy, refined.energy)
    assert np.array_equal(back.success, refined.success)
    assert back.reductions == refined.reductions
    assert compare.load(compare.save(tmp_path / "plain.h5", result.runs[("ga", "energy")])
                        ).refined is None


def test_a_bad_crossval_setting_fails_before_any_run(step, robot, monkeypatch, tmp_path):
    path = tmp_path / "bad_cp.toml"
    path.write_text('base = "paper"\n[comparison]\ncrossval_constraint_points = -1\n')
    original = ocp.parameters._preset_path
    monkeypatch.setattr(ocp.parameters, "_preset_path",
                        lambda name: path if name == "bad_cp" else original(name))
    monkeypatch.setattr(compare.reproduction, "run_both",
                        lambda *a, **k: pytest.fail("a run started before the check"))
    message = r"crossval_constraint_points of preset 'bad_cp' = -1 is out of range"
    with pytest.raises(ValueError, match=message):
        compare.reproduce(paper_study(step, robot, "bad_cp"))
    ocp.parameters._load_preset_cached.cache_clear()


@pytest.mark.slow
def test_known_optima_of_another_problem_class_are_refused(reproduction):
    step, robot = reproduction.step, reproduction.robot
    free = reproduction.runs[("collocation", "energy")]
    periodic = dataclasses.replace(free, problem=free.problem.replace(periodic_vertical_velocity=True))
    with pytest.raises(ValueError, match="periodic_vertical_velocity False, friction_sign"):
        compare.crossvalidate(paper_study(step, robot), "energy",
                              ga_result=reproduction.runs[("ga", "energy")],
                              known_optima=[periodic])


@pytest.mark.slow
def test_single_results_are_named_by_cost_and_height(reproduction, tmp_path):
    solution = reproduction.runs[("collocation", "height_125mm")]
    best = reproduction.runs[("ga", "torque_change")]
    path = compare.save(tmp_path / "two.h5", solution, best)
    back = compare.load(path)
    assert set(back.runs) == {("collocation", "height_125mm"), ("ga", "torque_change")}
    assert back.comparison is None and back.sensitivity is None


@pytest.mark.slow
def test_interrupted_write_leaves_no_file(reproduction, tmp_path, monkeypatch):
    path = tmp_path / "results.h5"

    write = mapping.write_item

    def broken(group, item, table, samples):  # Ctrl-C while the comparison is being written
        if isinstance(item, compare.Comparison):
            raise KeyboardInterrupt
        write(group, item, table, samples)

    monkeypatch.setattr(mapping, "write_item", broken)
    with pytest.raises(KeyboardInterrupt):
        compare.save(path, reproduction)
    assert list(tmp_path.iterdir()) == []
    # an existing file is left as it was
    compare.save(path, reproduction.runs[("ga", "energy")])
    before = path.read_bytes()
    with pytest.raises(KeyboardInterrupt):
        compare.save(path, reproduction)
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_not_our_file(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(compare.NotOurFile, match="not an HDF5 file"):
        compare.load(text)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(compare.NotOurFile, match="not a prismatic-biped results file"):
        compare.load(other)
    with pytest.raises(FileNotFoundError):
        compare.load(tmp_path / "missing.h5")


@pytest.mark.slow
def test_save_errors(reproduction, tmp_path):
    with pytest.raises(ValueError, match="at least one result"):
        compare.save(tmp_path / "x.h5")
    with pytest.raises(ValueError, match="does not exist"):
        compare.save(tmp_path / "no" / "x.h5", reproduction.runs[("ga", "energy")])
    with pytest.raises(ValueError, match="cannot store float"):
        compare.save(tmp_path / "x.h5", reproduction.runs[("ga", "energy")], 3.0)
    swapped = dataclasses.replace(
        reproduction, runs={("ga", "energy"): reproduction.runs[("collocation", "energy")]})
    with pytest.raises(ValueError, match=r"runs\[\('ga', 'energy'\)\] is a Solution"):
        compare.save(tmp_path / "x.h5", swapped)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("call, message", [
    (lambda step, robot: compare.crossvalidate(paper_study(step, robot), samples=1),
     "samples = 1 is out"),
    (lambda step, robot: compare.crossvalidate(paper_study(step, robot), "speed"),
     "cost = 'speed' is not allowed"),
    (lambda step, robot: compare.crossvalidate((step, robot)), "study = .* is not allowed"),
    (lambda step, robot: compare.crossvalidate(paper_study(step, robot), method="collocation"),
     "method = 'collocation' is not allowed"),
    (lambda step, robot: compare.crossvalidate(paper_study(step, robot), ga_result=3.0),
     "ga_result = 3.0 is not allowed"),
    (lambda step, robot: compare.reproduce(paper_study(step, robot), intervals=0),
     "intervals = 0 is out"),
    (lambda step, robot: compare.reproduce(paper_study(step, robot), executor=2),
     "executor = 2 is not allowed"),
    (lambda step, robot: compare.reproduce("paper"), "study = 'paper' is not allowed"),
    (lambda step, robot: compare.reproduce(consistent="consistent"),
     "consistent = 'consistent' is not allowed"),
    (lambda step, robot: compare.reproduce(paper_study(step, robot), with_crossval=1),
     "with_crossval = 1"),
    (lambda step, robot: compare.sensitivity(paper_study(step, robot), executor="pool"),
     "executor = 'pool' is not allowed"),
    (lambda step, robot: compare.sensitivity(paper_study(step, robot), intervals=0),
     "intervals = 0 is out"),
    (lambda step, robot: compare.sensitivity(paper_study(step, robot), known_runs=5),
     "known_runs = 5 is not allowed"),
    (lambda step, robot: compare.library.sweep([0.06, 0.07], [0.7, 0.8], executor="pool"),
     "executor = 'pool' is not allowed"),
    (lambda step, robot: compare.crossval.order_message({}, tolerance=-1), "tolerance = -1"),
])
def test_bad_input_is_named_before_any_run(step, robot, call, message):
    with pytest.raises(ValueError, match=message):
        call(step, robot)


@pytest.mark.slow
def test_cli_show(saved, capsys):
    path, _ = saved
    assert main(["show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "reduction of J_CE by min CE" in out and "biped reproduce --out results.h5" in out
    evaluations = compare.load(path).crossval["energy"].cmaes.evaluations
    assert "CMA-ES J" in out and f"({evaluations} evaluations)" in out


@pytest.mark.parametrize("argv, message", [
    (["bogus"], "invalid choice: 'bogus'"),
    (["solve", "--intervals", "x"], "invalid int value: 'x'"),
    (["solve", "--height", "0.05"], "height = 0.05 is out of range"),
    (["solve", "--pinion-radius", "-1"], "Robot.pinion_radius = -1.0 is out of range"),
    (["ga", "--population", "1"], "population"),
    (["solve", "--out", "/nonexistent/x.h5"], "does not exist"),
    (["reproduce", "--out", "/proc/x.h5"], "--out '/proc/x.h5'"),
    (["reproduce", "--figures", "/proc/figs"], "--figures '/proc/figs'"),
    (["show", "/nonexistent.h5"], "no results file"),
    (["show", "/etc/hostname"], "is not an HDF5 file"),
    (["simulate", "/nonexistent.h5"], "no results file"),
    (["reproduce", "--intervals", "0", "--out", "/tmp/never.h5", "--figures", "/tmp/never"],
     "intervals = 0 is out of range"),
    (["crossval", "--intervals", "0"], "intervals = 0 is out of range"),
])
def test_cli_errors_are_one_line(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("biped: error: ") and message in lines[0]
    assert "Traceback" not in captured.err


@pytest.mark.slow
def test_cli_simulate_unknown_run(saved, capsys):
    path, _ = saved
    assert main(["simulate", str(path), "--run", "ga/nothing"]) == 2
    assert "--run 'ga/nothing' is not in" in capsys.readouterr().err


def test_cli_solve_writes_a_file(tmp_path, capsys):
    path = tmp_path / "solve.h5"
    assert main(["solve", "--height", "0.12", "--out", str(path)]) == 0
    assert "Solve_Succeeded" in capsys.readouterr().out
    loaded = compare.load(path)
    assert ("collocation", "height_120mm") in loaded.runs


@pytest.mark.slow
def test_cli_simulate_runs_the_stored_trajectory(saved, capsys):
    path, _ = saved
    assert main(["simulate", str(path), "--run", "collocation/height_100mm", "--feed-forward"]) == 0
    out = capsys.readouterr().out
    row = [line for line in out.splitlines() if line.startswith("collocation/height_100mm")][0]
    assert "feed-forward" in row
    assert float(row.split()[2]) < 1e-3  # feed-forward tracks the plan (error in mm)


def test_damaged_or_newer_files_are_not_ours(tmp_path):
    damaged = tmp_path / "damaged.h5"
    with h5py.File(damaged, "w") as f:
        f.attrs["format"] = store.FORMAT
        f.attrs["format_version"] = store.FORMAT_VERSION
    with pytest.raises(compare.NotOurFile, match="damaged or incomplete"):
        compare.load(damaged)
    newer = tmp_path / "newer.h5"
    with h5py.File(newer, "w") as f:
        f.attrs["format"] = store.FORMAT
        f.attrs["format_version"] = 99
    with pytest.raises(compare.NotOurFile, match="format_version 99"):
        compare.load(newer)
    assert main(["show", str(damaged)]) == 2


def test_a_cross_validation_refuses_a_run_of_another_problem_before_any_run(monkeypatch):
    """A constant-height run, or one without the study's own path constraint, is not the free
    problem the cross-validation checks: refused by name before CMA-ES or a solve starts; so are
    an executor that is not one and known optima that are not a sequence."""
    study = Study.preset("paper")
    settings = study.ga.replace(population=4, generations=1)
    at_height = ga.optimize(study.problem.replace(height=0.1), settings, seed=0)
    monkeypatch.setattr(compare.crossval.ga, "optimize_cmaes",
                        lambda *a, **k: pytest.fail("CMA-ES ran before the check"))
    with pytest.raises(ValueError, match=r"ga_result = a run of preset 'paper'.*height 0.1 is "
                                         r"not allowed: pass a free run"):
        compare.crossvalidate(study, ga_result=at_height)
    cap = ocp.PathConstraint("cap", _ankle_cap)
    own = study.with_problem(constraints=(cap,))
    free = ga.optimize(study.problem, settings, seed=0)
    with pytest.raises(ValueError, match="ga_result = a run of preset 'paper'"):
        compare.crossvalidate(own, ga_result=free)
    with pytest.raises(ValueError, match="executor = 'pool' is not allowed"):
        compare.crossvalidate(study, ga_result=free, executor="pool")
    with pytest.raises(ValueError, match="known_optima = 5 is not allowed: a sequence"):
        compare.crossvalidate(study, ga_result=free, known_optima=5)


def _ankle_cap(q):
    """An ankle torque cap of 5 N m (module level: a problem's own terms are compared by
    identity)."""
    return q["ankle_torque"] - 5.0
