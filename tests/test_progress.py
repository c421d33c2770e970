"""Progress of the Python API: a bar on a terminal, nothing elsewhere, True / False / a callable."""

from __future__ import annotations

import pytest

import compare
from compare import calibration, library
from compare.progress import check_progress, count_bar, message_bar


@pytest.mark.parametrize("progress", ["yes", 1, 0.5])
def test_a_bad_progress_is_named_before_any_run(progress):
    match = rf"progress = {progress!r} is not allowed: None \(a bar on a terminal\), True, False"
    with pytest.raises(ValueError, match=match):
        check_progress(progress)
    with pytest.raises(ValueError, match=match):
        compare.reproduce(progress=progress)
    with pytest.raises(ValueError, match=match):
        library.sweep([0.06, 0.07], [0.8, 0.9], ["energy"], progress=progress)
    with pytest.raises(ValueError, match=match):
        calibration.calibrate(1, progress=progress)


def test_a_message_bar_counts_the_runs_and_shows_the_message(capsys):
    with message_bar(3, "reproduce", True) as say:
        for message in ("ga energy", "collocation energy", "cross-validation energy"):
            say(message)
    err = capsys.readouterr().err
    assert "reproduce" in err and "3/3" in err and "cross-validation energy" in err


def test_a_count_bar_follows_done_and_failed(capsys):
    with count_bar("library", True) as report:
        report(0, 0, 4)
        report(3, 1, 4)
        report(4, 1, 4)
    err = capsys.readouterr().err
    assert "library" in err and "4/4" in err and "failed=1" in err


@pytest.mark.parametrize("progress", [None, False])
def test_no_bar_off_a_terminal_or_when_told(progress, capsys):
    """Under pytest standard error is not a terminal: ``None`` shows nothing, as ``False``."""
    with message_bar(2, "reproduce", progress) as say:
        assert say is None
    with count_bar("library", progress) as report:
        assert report is None
    assert capsys.readouterr().err == ""


def test_a_sweep_shows_its_bar_when_asked(capsys):
    sweep = library.sweep([0.06, 0.07], [0.8, 0.9], ["torque_change"], progress=True)
    assert sweep.counts()["torque_change"]["solved"] == 4
    err = capsys.readouterr().err
    assert "library" in err and "4/4" in err


def test_the_crossvalidation_announces_each_stage():
    import ga
    import ocp
    from compare.crossval import STAGES

    step, robot = ocp.Step.paper(), ocp.Robot.paper()
    best = ga.optimize(ocp.Problem(robot, step), ga.GASettings.preset('paper', population=8, generations=2), seed=0)
    said = []
    compare.crossvalidate(step, robot, ga_result=best, intervals=10, progress=said.append)
    assert said == list(STAGES)


def test_every_nlp_of_a_solve_is_observed_and_off_a_terminal_nothing_is_shown(capsys):
    """``biped solve`` runs an unknown number of NLPs (continuation, repairs): each one reaches
    the observers (a counter on a terminal); off a terminal the command shows nothing more, and
    the observer is gone after the block."""
    import ocp
    from compare.progress import solve_progress
    from ocp import ipopt

    seen = []
    with solve_progress("solve"), ipopt.observing(lambda name, stats: seen.append(stats)):
        solution = ocp.solve(ocp.Problem(ocp.Robot.paper(), ocp.Step.paper()), ocp.DirectCollocation(intervals=8))
    assert seen and seen[-1]["return_status"] == solution.status
    assert all(stats["iter_count"] >= 0 for stats in seen)
    assert capsys.readouterr().err == ""
    assert ipopt._OBSERVERS == []
