"""Progress of the Python API: a bar on a terminal, nothing elsewhere, True / False / a callable."""

from __future__ import annotations

import pytest

import compare
from compare import calibration, library
from compare.progress import Steps, Update, check_progress, update_bar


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


def test_a_bar_of_steps_counts_the_runs_and_shows_the_message(capsys):
    with update_bar("reproduce", True) as show:
        steps = Steps(show, 3)
        for message in ("ga energy", "collocation energy", "cross-validation energy"):
            steps(message)
        steps.finish()
    err = capsys.readouterr().err
    assert "reproduce" in err and "3/3" in err and "cross-validation energy" in err


def test_steps_send_what_was_done_before_each_message_then_the_total():
    said = []
    steps = Steps(said.append, 2)
    steps("first")
    steps("second")
    steps("one too many")            # a miscount never shows more than the total
    steps.finish()
    assert said == [Update(0, 2, "first"), Update(1, 2, "second"), Update(2, 2, "one too many"),
                    Update(2, 2)]


def test_a_bar_follows_done_failed_and_the_best_value(capsys):
    with update_bar("library", True, unit="pt") as report:
        report(Update(0, 4))
        report(Update(3, 4, failed=1))
        report(Update(4, 4, failed=1))
    with update_bar("calibrate", True, best="distance") as advance:
        advance(Update(2, 5, best=0.125))
    err = capsys.readouterr().err
    assert "library" in err and "4/4" in err and "failed=1" in err
    assert "calibrate" in err and "2/5" in err and "distance=0.125" in err


@pytest.mark.parametrize("progress", [None, False])
def test_no_bar_off_a_terminal_or_when_told(progress, capsys):
    """Under pytest standard error is not a terminal: ``None`` shows nothing, as ``False``."""
    with update_bar("reproduce", progress) as show:
        assert show is None
    assert capsys.readouterr().err == ""


def test_a_sweep_shows_its_bar_when_asked(capsys):
    sweep = library.sweep([0.06, 0.07], [0.8, 0.9], ["torque_change"], progress=True)
    assert sweep.counts()["torque_change"]["solved"] == 4
    err = capsys.readouterr().err
    assert "library" in err and "4/4" in err


def test_the_crossvalidation_announces_each_stage():
    import ga
    from compare.crossval import STAGES

    from compare.crossval import reference_method

    study = compare.Study.preset("paper")
    best = ga.optimize(study.problem, ga.GASettings.preset('paper', population=8, generations=2), seed=0)
    said = []
    compare.crossvalidate(study, ga_result=best, method=reference_method(study, 10),
                          progress=said.append)
    assert [update.message for update in said] == [*STAGES, ""]
    assert [update.done for update in said] == [0, 1, 2, 3]
    assert {update.total for update in said} == {3}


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
