"""The calibration study (compare.calibration): its data, distance, search, file and command."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ocp
from compare import cli
from compare.calibration import (Observable, Unknown, calibrate, distance, latin_hypercube,
                                 load_observables, load_unknowns, observed, pareto_front,
                                 residuals, study_settings, table_text)
from compare.calibration.problem import RAW_FIELDS, per_seed
from compare.calibration.store import is_calibration_file, load_calibration, save_calibration
from compare.settings import Study
from compare.store import NotOurFile
from compare.workers import open_executor

TINY = {"seeds": [0], "heights": [0.1, 0.25], "generations": 2, "batch": 2}
"""A study of seconds: one seed, two heights, two GA generations, a write every 2 evaluations."""


# ---------------------------------------------------------------- data files


def test_observables_are_the_papers_numbers_with_their_sources():
    items = {o.name: o for o in load_observables()}
    assert items["reduction_vs_torque_change"].paper == 0.30
    assert items["reduction_vs_100mm"].paper == 0.24
    assert (items["ce_height_min"].paper, items["ce_height_max"].paper) == (0.100, 0.150)
    assert (items["tc_height_min"].paper, items["tc_height_max"].paper) == (0.150, 0.180)
    assert items["peak_torque"].paper == 1.2
    assert items["converged_generation"].paper == 40
    assert items["converged_generation"].kind == "at_most"
    for item in items.values():
        assert "Fig." in item.source or "§" in item.source, item.name


def test_the_presets_own_values_lie_inside_the_honest_ranges():
    unknowns = load_unknowns()
    preset = ocp.parameters.load_preset("paper")
    own = {"pinion_radius": preset["robot"]["pinion_radius"],
           "friction_smoothing": preset["robot"]["friction_smoothing"],
           "y0_max": preset["genes"]["y0"][1], "xd0_max": preset["genes"]["xd0"][1],
           "k_halfwidth": preset["genes"]["k1"][1] - 1, "penalty": preset["ga"]["penalty"],
           "population": preset["ga"]["population"]}
    for unknown in unknowns.continuous:
        assert unknown.low <= own[unknown.name] <= unknown.high, unknown.name
        assert unknown.reason, unknown.name
    assert preset["robot"]["friction"] in unknowns.discrete["friction"]
    assert len(unknowns.combinations()) == 4   # friction x sign; the readings are scored free
    assert unknowns.readings() == [{"torque_change_cells": c, "penalty_in_j": p}
                                   for c in (0, 100) for p in (False, True)]


def test_unknown_values_on_log_linear_and_integer_scales():
    assert Unknown("e", 1e-4, 1e-2, "log").value(0.5) == pytest.approx(1e-3)
    assert Unknown("r", 0.01, 0.06).value(0.2) == pytest.approx(0.02)
    assert Unknown("p", 40, 120, integer=True).value(0.33) == 66.0   # 66.4 rounded
    assert Unknown("r", 0.01, 0.06).value(1.7) == pytest.approx(0.06)   # clipped to the range


# ---------------------------------------------------------------- distance


HAND = (Observable("a", 0.30, 0.03, 1.0, "equal", "1", "", "Fig. 11"),
        Observable("b", 0.24, 0.03, 3.0, "at_most", "1", "", "Fig. 11"))


def test_distance_of_hand_made_residuals():
    # a is 2 tolerances above; b is below its bound, which costs nothing
    r = residuals({"a": 0.36, "b": 0.21}, HAND)
    assert r == pytest.approx([2.0, 0.0])
    assert distance(r, [1.0, 3.0]) == pytest.approx(1.0)          # sqrt((1*4 + 3*0) / 4)
    r = residuals({"a": 0.27, "b": 0.30}, HAND)
    assert r == pytest.approx([-1.0, 2.0])
    assert distance(r, [1.0, 3.0]) == pytest.approx(math.sqrt(13 / 4))  # (1*1 + 3*4) / 4
    assert distance([0.0, 0.0], [1.0, 3.0]) == 0.0


def test_distance_and_residuals_name_bad_input():
    with pytest.raises(ValueError, match="observable 'b'"):
        residuals({"a": 0.3}, HAND)
    with pytest.raises(ValueError, match="one length"):
        distance([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="weights"):
        distance([1.0, 2.0], [1.0, 0.0])


def test_observed_on_a_hand_made_table():
    names = ["energy", "torque_change", "height_100mm", "height_125mm", "height_250mm"]
    raw = {"energy": np.array([[0.07, 0.10, 0.10, 0.09, 0.12]]),
           "penalty": np.array([[0.0, 0.0, 0.0, 0.0, 0.01]]),
           "height_min": np.array([[0.10, 0.15, 0.1, 0.125, 0.25]]),
           "height_max": np.array([[0.15, 0.18, 0.1, 0.125, 0.25]]),
           "peak_torque": np.array([[1.0, 1.3, 0.5, 0.5, 0.5]]),
           "converged_generation": np.array([[30.0, 45.0, 5, 5, 5]])}
    values = observed(raw, names, penalty_in_j=False)
    assert values["reduction_vs_torque_change"] == pytest.approx(0.3)
    assert values["reduction_vs_100mm"] == pytest.approx(0.3)
    assert values["excess_of_100mm"] == pytest.approx(0.10 / 0.09 - 1)   # 125 mm is cheaper
    assert values["height_order_discordance"] == pytest.approx(0.5)   # 100 -> 125 falls
    assert values["peak_torque"] == 1.3 and values["converged_generation"] == 30.0
    assert values["tc_height_max"] == 0.18
    # the finite-difference minimum-TC run, read instead of the integral's
    names_both = names[:2] + ["torque_change_difference100"] + names[2:]
    raw_both = {key: np.insert(value, 2, value[:, 1] * [1.25], axis=1)
                for key, value in raw.items()}
    raw_both["energy"][0, 2] = 0.14
    difference = observed(raw_both, names_both, penalty_in_j=False, torque_change_cells=100)
    assert difference["reduction_vs_torque_change"] == pytest.approx(0.5)      # 1 - 0.07/0.14
    assert observed(raw_both, names_both, False)["reduction_vs_torque_change"] == \
        pytest.approx(0.3)
    with pytest.raises(KeyError, match="torque_change_difference50"):
        observed(raw_both, names_both, False, torque_change_cells=50)
    with_penalty = observed(raw, names, penalty_in_j=True)
    assert with_penalty["height_order_discordance"] == pytest.approx(0.5)
    assert with_penalty["excess_of_100mm"] == pytest.approx(values["excess_of_100mm"])
    all_values = {o.name: 0.0 for o in load_observables()} | values
    assert np.isfinite(residuals(all_values, load_observables())).all()


def test_the_observables_are_the_median_over_the_seeds():
    """Three seeds whose reductions vs TC are 0.1, 0.3 and 0.9: the observable is 0.3 (the
    median), not the mean 0.433; per_seed keeps the spread."""
    names = ["energy", "torque_change", "height_100mm", "height_125mm"]
    raw = {"energy": np.array([[0.09, 0.10, 0.10, 0.11], [0.07, 0.10, 0.10, 0.11],
                               [0.01, 0.10, 0.10, 0.11]]),
           "penalty": np.zeros((3, 4)), "height_min": np.full((3, 4), 0.1),
           "height_max": np.full((3, 4), 0.2), "peak_torque": np.ones((3, 4)),
           "converged_generation": np.full((3, 4), 10.0)}
    spread = per_seed(raw, names, penalty_in_j=False)["reduction_vs_torque_change"]
    assert spread == pytest.approx([0.1, 0.3, 0.9])
    assert observed(raw, names, penalty_in_j=False)["reduction_vs_torque_change"] == \
        pytest.approx(0.3)


def test_latin_hypercube_fills_every_slice_and_the_pareto_front():
    points = latin_hypercube(10, 3, np.random.default_rng(1))
    assert points.shape == (10, 3)
    for column in points.T:
        assert sorted(np.floor(column * 10).astype(int)) == list(range(10))
    front = pareto_front(np.array([[1.0, 3.0], [2.0, 2.0], [2.5, 2.5], [3.0, 1.0]]))
    assert front.tolist() == [0, 1, 3]


# ---------------------------------------------------------------- the study


def test_tiny_calibration_runs_end_to_end_and_stores_its_result(tmp_path):
    out = tmp_path / "cal.h5"
    study = calibrate(2, out=out, **TINY)
    assert study.evaluations == 2 and study.complete
    # seeds x (CE, TC integral, TC difference on 100 cells, 2 heights); 4 readings
    assert study.raw["energy"].shape == (2, 1, 5)
    assert study.run_names[:3] == ("energy", "torque_change", "torque_change_difference100")
    assert study.distance.shape == (2, 4)
    assert np.all(study.raw["energy"] > 0) and np.all(study.distance > 0)
    # the two minimum-TC runs differ, and the CE run is read once for both
    assert not np.array_equal(study.raw["energy"][:, :, 1], study.raw["energy"][:, :, 2])
    index, pen = study.best()
    assert study.distance[index, pen] == study.distance.min()
    stored = load_calibration(out)
    for name in ("unit", "combination", "phase", "observed", "distance"):
        assert np.array_equal(getattr(stored, name), getattr(study, name)), name
    assert stored.settings == study.settings
    assert is_calibration_file(out)
    assert "reduction_vs_torque_change" in table_text(stored)
    # the distance in the file is that of its stored observables
    weights = [o.weight for o in load_observables()]
    values = dict(zip(stored.observable_names, stored.observed[index, pen]))
    assert distance(residuals(values, load_observables()), weights) == pytest.approx(
        stored.distance[index, pen])


def test_a_stored_study_decodes_and_scores_with_its_own_settings(tmp_path, monkeypatch):
    """An edit of data/calibration.toml or data/observables.toml after a study does not change
    how its file decodes or shows; an edit of the problem's preset blocks a resume."""
    import dataclasses

    from compare.calibration import study as calibration

    out = tmp_path / "cal.h5"
    study = calibrate(2, out=out, **TINY)
    before = load_calibration(out).parameters(0)
    shown = table_text(load_calibration(out))
    real_unknowns, real_observables = calibration.load_unknowns, calibration.load_observables

    def wider(name="calibration"):
        space = real_unknowns(name)
        return dataclasses.replace(space, continuous=tuple(
            dataclasses.replace(u, high=10 * u.high) for u in space.continuous))

    def moved(name="observables"):
        return tuple(dataclasses.replace(o, paper=o.paper + 1) for o in real_observables(name))

    monkeypatch.setattr(calibration, "load_unknowns", wider)
    monkeypatch.setattr(calibration, "load_observables", moved)
    stored = load_calibration(out)
    assert stored.parameters(0) == before
    assert table_text(stored) == shown
    monkeypatch.undo()
    paper = Study.preset("paper")
    assert stored.settings["preset_digest"] == paper.digest == paper.content_digest
    with pytest.raises(ValueError, match="data/paper.toml .*changed since the study ran"):
        calibrate(2, out=out, study=dataclasses.replace(paper, digest="another problem"),
                  **TINY)
    assert study.evaluations == 2


def fake_evaluation(study, values, seeds, heights, generations=None, torque_change_cells=(0,)):
    """A deterministic stand-in for the GA runs of a set (milliseconds), which also draws
    from numpy's global generator as careless code in an evaluation might."""
    np.random.rand()
    runs = 1 + len(torque_change_cells) + len(heights)
    key = [int(1e6 * v) for v in values.values() if isinstance(v, float)]
    rng = np.random.default_rng(key)
    raw = {name: rng.random((len(seeds), runs)) for name in RAW_FIELDS}
    raw["energy"] += 0.1
    return raw


def test_an_extension_across_cma_es_generations_equals_one_run(tmp_path, monkeypatch):
    """4 -> 12 -> 21 -> 30 equals 4 -> 30: the replays cross
    CMA-ES generations (population 9) and their truncated ends; numpy's global state drawn
    in the evaluations neither changes the points nor is changed for the caller."""
    pytest.importorskip("cma")
    from compare.calibration import study as calibration

    monkeypatch.setattr(calibration, "evaluate_set", fake_evaluation)
    steps, once = tmp_path / "steps.h5", tmp_path / "once.h5"
    calibrate(4, out=steps, **TINY)
    once.write_bytes(steps.read_bytes())
    for budget in (12, 21, 30):
        np.random.seed(123)
        stepped = calibrate(budget, out=steps, **TINY)
        assert np.random.rand() == np.random.RandomState(123).rand()   # the caller's state
    direct = calibrate(30, out=once, **TINY)
    assert stepped.evaluations == direct.evaluations == 30
    assert (stepped.phase == 1).sum() == 28                   # 3 generations of 9 and more
    for name in ("unit", "combination", "phase", "distance"):
        assert np.array_equal(getattr(stepped, name), getattr(direct, name)), name


def test_the_k_box_keeps_the_papers_rise_of_0_1_m():
    from compare.calibration.problem import RISE_MAX, k_halfwidth

    assert RISE_MAX == 0.1
    assert k_halfwidth({"k_halfwidth": 0.5, "y0_max": 0.398}) == pytest.approx(0.1 / 0.398)
    assert k_halfwidth({"k_halfwidth": 0.2, "y0_max": 0.25}) == 0.2        # within the rise


def test_calibration_through_a_process_pool_equals_the_serial_one():
    serial = calibrate(2, **TINY)
    with open_executor(2) as pool:
        parallel = calibrate(2, executor=pool, **TINY)
    assert np.array_equal(serial.distance, parallel.distance)
    assert np.array_equal(serial.raw["energy"], parallel.raw["energy"])


def test_resumed_study_continues_where_it_stopped_and_equals_the_uninterrupted(tmp_path):
    pytest.importorskip("cma")
    whole = calibrate(5, **TINY)             # design 3 (two batches), CMA-ES 2
    assert set(whole.phase.tolist()) == {0, 1}
    out = tmp_path / "cal.h5"

    def stop_at_third(update) -> None:
        if update.done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        calibrate(5, out=out, progress=stop_at_third, **TINY)
    assert load_calibration(out).evaluations == 3   # every finished one, of the stopped batch too
    fresh = []
    resumed = calibrate(5, out=out, progress=lambda update: fresh.append(update.done), **TINY)
    assert fresh == [4, 5]                          # only the missing evaluations ran
    for name in ("unit", "combination", "phase", "distance"):
        assert np.array_equal(getattr(resumed, name), getattr(whole, name)), name
    assert np.array_equal(load_calibration(out).distance, whole.distance)
    assert list(tmp_path.iterdir()) == [out]        # no temporary file left


def test_a_study_extended_in_place_keeps_its_design_and_equals_one_extension(tmp_path):
    """A larger budget on a stored study: the stored evaluations are kept (not run again), the
    design is the stored one, CMA-ES goes on; 4 -> 6 -> 8 equals 4 -> 8."""
    pytest.importorskip("cma")
    first, second = tmp_path / "steps.h5", tmp_path / "once.h5"
    small = calibrate(4, out=first, **TINY)              # design 2, CMA-ES 2
    second.write_bytes(first.read_bytes())
    ran = []
    middle = calibrate(6, out=first, progress=lambda update: ran.append(update.done), **TINY)
    assert ran == [5, 6]                                 # only the added evaluations ran
    assert middle.settings["design_size"] == small.settings["design_size"] == 2
    assert middle.settings["budget"] == 6
    for name in ("unit", "combination", "phase", "distance"):
        assert np.array_equal(getattr(middle, name)[:4], getattr(small, name)), name
    assert middle.phase[4:].tolist() == [1, 1]
    steps = calibrate(8, out=first, **TINY)
    once = calibrate(8, out=second, **TINY)
    for name in ("unit", "combination", "phase", "distance"):
        assert np.array_equal(getattr(steps, name), getattr(once, name)), name
    assert load_calibration(first).evaluations == 8
    with pytest.raises(ValueError, match="budget = 5 is not allowed.*budget 8"):
        calibrate(5, out=first, **TINY)


def test_bad_settings_are_named_before_any_run(tmp_path):
    with pytest.raises(ValueError, match="budget"):
        calibrate(0, **TINY)
    with pytest.raises(ValueError, match="seeds"):
        study_settings(3, seeds=[], study=Study.preset("paper"))
    with pytest.raises(ValueError, match="heights"):
        study_settings(3, heights=[0.125, 0.25], study=Study.preset("paper"))
    with pytest.raises(ValueError, match="generations"):
        study_settings(3, generations=0, study=Study.preset("paper"))
    with pytest.raises(ValueError, match="executor"):
        calibrate(2, executor="pool", **TINY)
    out = tmp_path / "cal.h5"
    calibrate(1, out=out, **TINY)
    with pytest.raises(ValueError, match="seed = 0, not 7|seed"):
        calibrate(1, out=out, seed=7, **TINY)
    edited = load_calibration(out)          # the same settings on other data files
    edited.settings["ranges"][0][2] = 0.5   # a wider pinion radius than data/calibration.toml's
    save_calibration(out, edited)
    with pytest.raises(ValueError, match="ranges"):
        calibrate(1, out=out, **TINY)
    other = tmp_path / "other.h5"
    other.write_bytes(b"not hdf5")
    with pytest.raises(NotOurFile):
        load_calibration(other)
    with pytest.raises(ValueError, match="folder"):
        save_calibration(tmp_path / "no" / "cal.h5", load_calibration(out))


# ---------------------------------------------------------------- the command


@pytest.mark.parametrize("flags, named", [
    (["--budget", "0"], "--budget"),
    (["--workers", "0"], "--workers"),
    (["--scheduler", "nowhere"], "--scheduler"),
    (["--seed", "-1"], "--seed"),
])
def test_calibrate_names_a_bad_flag_in_one_line(tmp_path, capsys, flags, named):
    status = cli.main(["calibrate", "--out", str(tmp_path / "c.h5"), *flags])
    error = capsys.readouterr().err
    assert status == 2 and named in error and error.count("\n") == 1
    assert not (tmp_path / "c.h5").exists()


def test_calibrate_refuses_an_out_in_a_missing_folder(tmp_path, capsys):
    assert cli.main(["calibrate", "--out", str(tmp_path / "no" / "c.h5")]) == 2
    assert "--out" in capsys.readouterr().err


def test_show_of_a_calibration_file(tmp_path, capsys):
    out = tmp_path / "cal.h5"
    save_calibration(out, calibrate(1, **TINY))
    assert cli.main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "calibration study, 1 of 1 evaluations" in text and "reduction_vs_100mm" in text


@pytest.mark.parametrize("choices, named", [([0, 1], "choice = 1"), ([0, 100.5], "100.5"),
                                            ([100, 100], "a choice twice")])
def test_bad_torque_change_choices_are_named(monkeypatch, choices, named):
    from compare.calibration import problem

    real = ocp.parameters.load_preset

    def edited(name):
        table = real(name)
        if name == "calibration":
            table = {**table, "discrete": {**table["discrete"], "torque_change_cells": choices}}
        return table

    monkeypatch.setattr(problem.ocp.parameters, "load_preset", edited)
    with pytest.raises(ValueError, match=f"torque_change_cells.*{named}|{named}"):
        problem.load_unknowns()


def test_the_package_exports_every_public_name_of_its_modules():
    from compare import calibration
    from compare.calibration import problem, result, store, study

    for module in (problem, result, store, study):
        assert set(module.__all__) <= set(calibration.__all__), module.__name__
        for name in module.__all__:
            assert getattr(calibration, name) is getattr(module, name)


def test_an_interrupted_calibration_keeps_the_evaluations_of_its_batch(tmp_path, monkeypatch):
    from compare.calibration import study as calibration

    calls = []

    def stop_at_the_third(*args):
        calls.append(args)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return fake_evaluation(*args)

    monkeypatch.setattr(calibration, "evaluate_set", stop_at_the_third)
    out = tmp_path / "calibration.h5"
    with pytest.raises(KeyboardInterrupt):
        calibrate(6, out=out, **{**TINY, "batch": 6})
    assert load_calibration(out).evaluations == 2            # one batch of 6, two finished
