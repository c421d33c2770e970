"""compare.settings: the ``[comparison]`` section as a validated object, and the study a preset
loads into once."""

from __future__ import annotations

import dataclasses

import pytest

import ga
import ocp
from compare import library
from compare.settings import COMPARISON_KEYS, ComparisonSettings, Study

PAPER = dict(heights=[0.1, 0.2], paper_reduction_vs_torque_change=0.3,
             paper_reduction_vs_constant_height=0.24, paper_best_height=0.1)
"""The fields without a default."""


def test_the_consistent_study_is_the_consistent_problem_and_gene_box():
    study = Study.preset("consistent")
    assert study.name == "consistent" and study.ga.name == "consistent"
    assert study.problem == ocp.Problem.consistent()
    assert study.ga == ga.GASettings.preset("consistent")
    assert study.ga.gene_ranges["y0"] == [0.100, 0.398]
    assert study.comparison.starts == 2
    assert study.comparison.torque_change_baseline == "constant_torque"
    assert study.comparison.crossval_costs == ("energy",)
    assert study.comparison.crossval_constraint_points == 0
    assert study.comparison.refine_runs is True
    assert study.comparison.heights[-1] == 0.398


def test_the_paper_study_reads_every_key_of_its_comparison():
    table = ocp.parameters.load_preset("paper")["comparison"]
    comparison = Study.preset("paper").comparison
    assert set(table) <= {f.name for f in dataclasses.fields(ComparisonSettings)}
    assert set(COMPARISON_KEYS) == {
        f.name for f in dataclasses.fields(ComparisonSettings)}
    assert comparison.heights == tuple(table["heights"])
    assert comparison.starts == 1 and comparison.torque_change_baseline == "own"
    assert comparison.refine_runs is False                     # absent: the default
    assert comparison.gene_ranges["wide_speed"] == {"xd0": [0.0, 10.0]}
    assert comparison.sensitivity_configurations == 2 * 4 + 2


def test_a_study_is_loaded_once_and_its_digest_is_the_preset_content():
    import hashlib
    import json

    paper = Study.preset("paper")
    text = json.dumps(ocp.parameters.load_preset("paper"), sort_keys=True, default=str)
    assert paper.digest == hashlib.sha256(text.encode()).hexdigest()
    assert Study.preset("paper") == paper           # read again: the same study
    changed = paper.with_problem(robot=paper.problem.robot.replace(pinion_radius=0.02))
    assert changed.problem.robot.pinion_radius == 0.02 and changed.digest == ""
    assert changed.content_digest != paper.digest


@pytest.mark.parametrize("changes, message", [
    ({"heights": [0.1, -0.2]}, r"^heights\[1\] = -0.2 is out of range: allowed \(0, inf\)"),
    ({"heights": []}, r"^heights = \(\) is not allowed"),
    ({"heights": "0.1"}, r"^heights = '0.1' is not allowed: a list of numbers > 0"),
    ({"paper_best_height": 0.0}, r"^paper_best_height = 0.0 is out of range: allowed "
                                 r"\(0, inf\) m"),
    ({"starts": 0}, r"^starts = 0 is out of range: allowed integers >= 1"),
    ({"free_continuation_paths": [[0.01, 0.0]]}, r"^free_continuation_paths\[0\]\[1\] = 0.0 is "
                                                 r"out of range"),
    ({"torque_change_baseline": "best"}, r"^torque_change_baseline = 'best' is not allowed: use "
                                         r"one of \('own', 'ga_polynomial', 'constant_torque'\)"),
    ({"crossval_costs": ["energy", "speed"]}, r"^crossval_costs\[1\] = 'speed' is not allowed"),
    ({"crossval_constraint_points": 51}, r"^crossval_constraint_points = 51 is out of range: "
                                         r"allowed integers 0 to 50"),
    ({"sensitivity_friction": ["joint", "dry"]}, r"^sensitivity_friction\[1\] = 'dry' is not "
                                                 r"allowed: use one of \('paper', 'joint', "
                                                 r"'none'\)"),
    ({"sensitivity_pinion_radius": [0.0]}, r"^sensitivity_pinion_radius\[0\] = 0.0 is out of "
                                           r"range"),
    ({"refine_runs": "yes"}, r"^refine_runs = 'yes' is not allowed: use True or False"),
    ({"gene_ranges": {"v": {"y9": [0, 1]}}}, r"^gene_ranges\['v'\] gene = 'y9' is not allowed"),
    ({"gene_ranges": {"v": {"y0": [0.2, 0.1]}}}, r"^gene_ranges\['v'\]\['y0'\] = \[0.2, 0.1\] is "
                                                 r"not allowed: low <= high"),
])
def test_bad_comparison_settings_name_the_field_value_and_range(changes, message):
    with pytest.raises(ValueError, match=message):
        ComparisonSettings(**{**PAPER, **changes})


def test_a_preset_s_bad_comparison_names_the_preset():
    with pytest.raises(ValueError, match=r"^\[comparison\] of preset 'paper': starts = 0 is out "
                                         r"of range"):
        ComparisonSettings.preset("paper", starts=0)
    with pytest.raises(ValueError, match=r"^\[comparison\] of preset 'mine': .*heights"):
        ComparisonSettings.from_table({"starts": 1}, "mine")
    with pytest.raises(ValueError, match=r"unknown keys \['startz'\]"):
        ComparisonSettings.from_table({**PAPER, "startz": 1}, "mine")


def test_a_study_checks_its_pieces():
    paper = Study.preset("paper")
    with pytest.raises(ValueError, match=r"^problem = .* is not allowed: pass a ocp.Problem"):
        Study("paper", "paper", paper.ga, paper.comparison)
    with pytest.raises(ValueError, match=r"^comparison = .* is not allowed"):
        Study("paper", paper.problem, paper.ga, {"heights": [0.1]})
    with pytest.raises(ValueError, match=r"^ga.name = 'paper' is not allowed: the study's name "
                                         r"'mine'"):
        Study("mine", paper.problem, paper.ga, paper.comparison)


def test_the_library_settings_take_the_study_s_problem():
    settings = library.Settings.of(Study.preset("consistent"), intervals=20)
    assert settings.name == "consistent" and settings.intervals == 20
    assert settings.friction_sign == "exact" and settings.periodic is True
    assert library.Settings().problem == ocp.Problem.paper()
    assert library.Settings().friction_sign == "smooth" and not library.Settings().periodic


def test_below_compares_edge_no_preset_file_is_read(monkeypatch, tmp_path):
    """Once a study is built, the comparison's runs, a cross-validation (GA, CMA-ES, the
    refinement, the free collocation) and its file written and read back open no preset: the
    loader fails the test if anything calls it."""
    import compare
    from compare.crossval import reference_method
    from compare.reproduction import comparison_of, run_both, run_names

    paper = Study.preset("paper")
    study = paper.replace(ga=paper.ga.replace(population=10, generations=2),
                          comparison=paper.comparison.replace(heights=[0.1]))

    def refuse(name):
        raise AssertionError(f"a preset file was read below the edge: {name!r}")

    monkeypatch.setattr(ocp.parameters, "_load_preset_cached", refuse)
    runs = run_both(study, seed=0, intervals=8)
    assert comparison_of(runs, run_names([0.1]), study).names == tuple(run_names([0.1]))
    report = compare.crossvalidate(study, "torque_change", ga_result=runs[("ga", "torque_change")],
                                   method=reference_method(study, 8), progress=False)
    assert report.ga_result is runs[("ga", "torque_change")]
    back = compare.load(compare.save(tmp_path / "crossval.h5", report))
    assert back.crossval["torque_change"].values == report.values
    with pytest.raises(AssertionError, match="a preset file was read"):
        Study.preset("paper")                          # the loader is the one refused
