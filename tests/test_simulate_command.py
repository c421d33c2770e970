"""``biped simulate``: a header that explains the table, the consistent runs in a table of their
own (simulated with their own robot), and ``--figure``."""

from __future__ import annotations

import re

import numpy as np
import pytest

import compare
import ocp
from compare import cli
from compare.cli import simulate as simulate_command
from compare.figures.simulation import SimulatedProblem, simulation_figure
from compare.reproduction import Reductions

RUN = ("collocation", "height_100mm")
PNG = b"\x89PNG\r\n\x1a\n"


def _comparison(solution: ocp.Solution, preset: str) -> compare.Comparison:
    """A one-row table for both methods: the file layout needs one beside the runs; the command
    never reads it."""
    def each(value):
        return {method: np.array([value]) for method in ("ga", "collocation")}

    return compare.Comparison(
        names=(RUN[1],), energy=each(solution.energy), torque_change=each(solution.torque_change),
        success=each(True),
        reductions={method: Reductions(0.0, 0.0, RUN[1]) for method in ("ga", "collocation")},
        paper_reduction_vs_torque_change=0.3, paper_reduction_vs_constant_height=0.24,
        paper_best_height=0.1, preset=preset)


@pytest.fixture(scope="module")
def solves(step) -> dict[str, ocp.Solution]:
    """Quick solves (8 intervals) of the same run on the paper's and the consistent robot, and on
    a consistent robot with a longer sole (the closed loop with the tuned gains does not depend
    on the mass: the sole is what a robot changes in the simulation)."""
    return {problem: ocp.solve(ocp.Problem(robot, step, "energy", 0.1), ocp.DirectCollocation(intervals=8))
            for problem, robot in (("paper", ocp.Robot.paper()),
                                   ("consistent", ocp.Robot.consistent()),
                                   ("wide", ocp.Robot.consistent(zmp_limit=0.06)))}


@pytest.fixture(scope="module")
def files(solves, tmp_path_factory) -> dict[str, str]:
    """``plain``: one run; ``both``: a reproduction with a consistent part; ``consistent_only``:
    a reproduction whose only runs are in its consistent part."""
    folder = tmp_path_factory.mktemp("simulate")
    paper, consistent = solves["paper"], solves["consistent"]
    inner = compare.Reproduction(consistent.robot, consistent.step, {RUN: consistent},
                                 _comparison(consistent, "consistent"))
    both = compare.Reproduction(paper.robot, paper.step, {RUN: paper},
                                _comparison(paper, "paper"), consistent=inner)
    empty = compare.Reproduction(paper.robot, paper.step, {}, _comparison(paper, "paper"),
                                 consistent=inner)
    wide = solves["wide"]
    wide_part = compare.Reproduction(wide.robot, wide.step, {RUN: wide},
                                      _comparison(wide, "consistent"))
    with_wide = compare.Reproduction(paper.robot, paper.step, {RUN: paper},
                                      _comparison(paper, "paper"), consistent=wide_part)
    return {"plain": str(compare.save(folder / "plain.h5", paper)),
            "wide": str(compare.save(folder / "wide.h5", with_wide)),
            "both": str(compare.save(folder / "both.h5", both)),
            "consistent_only": str(compare.save(folder / "consistent_only.h5", empty))}


def _simulate(capsys, *argv: str) -> str:
    assert cli.main(["simulate", *argv]) == 0
    return capsys.readouterr().out


def _column_titles(out: str) -> list[str]:
    row = next(line for line in out.splitlines() if line.startswith("run "))
    return re.split(r"\s{2,}", row.strip())


def _header(out: str) -> list[str]:
    """The lines above the first table's heading."""
    lines = out.splitlines()
    return lines[:lines.index("")]


def _tables(out: str) -> dict[str, list[str]]:
    """Rows of each table by its heading's location (``runs/``, ``consistent/``)."""
    tables, where = {}, None
    for line in out.splitlines():
        heading = re.search(r"\((runs/|consistent/);", line)
        if heading:
            where = heading.group(1)
            tables[where] = []
        elif where and line.split("/")[0] in ("ga", "collocation"):
            tables[where].append(line)
    return tables


@pytest.mark.parametrize("law", [[], ["--feed-forward"]])
def test_the_header_names_every_column_with_its_unit(files, capsys, law):
    out = _simulate(capsys, files["plain"], *law)
    titles = _column_titles(out)
    assert titles == [column[0] for column in simulate_command.SIMULATE_COLUMNS]
    header = _header(out)
    for title in titles:
        assert any(line.startswith(f"  {title} ") for line in header), title
    assert all(re.search(r"\[(mm|s)\]$", title) for title in titles[2:])
    text = " ".join(header)
    assert "k_p = 1093.75 N/m" in text and "40 mm" in text and "eqs. 8-9" in text


def test_the_header_says_what_a_negative_margin_means(files, capsys):
    header = " ".join(_header(_simulate(capsys, files["plain"])))
    assert "negative margin means the ZMP left the support polygon" in header
    assert "finding of this project, not a bug" in header
    feed_forward = [line for line in _header(_simulate(capsys, files["plain"]))
                    if line.startswith("--feed-forward")]
    assert len(feed_forward) == 1 and "tracks exactly" in feed_forward[0]


def test_the_paper_law_loses_balance_from_the_start_and_the_table_says_so(files, capsys):
    out = _simulate(capsys, files["plain"])
    row = _tables(out)["runs/"][0].split()
    assert row[:2] == ["collocation/height_100mm", "paper"]
    assert float(row[3]) < 0 and row[4] == "0.0000"           # margin < 0, left sole at t = 0
    assert "1 of 1 runs left the sole (1 at t = 0)" in out


def test_a_file_without_a_consistent_part_has_one_table(files, capsys):
    out = _simulate(capsys, files["plain"])
    assert list(_tables(out)) == ["runs/"]
    assert "the paper's problem (runs/;" in out and "consistent/" not in out


@pytest.mark.parametrize("name", ["both", "consistent_only"])
def test_consistent_runs_get_a_table_and_their_own_robot(files, solves, capsys, name):
    out = _simulate(capsys, files[name])
    tables = _tables(out)
    assert list(tables) == (["runs/", "consistent/"] if name == "both" else ["consistent/"])
    assert "the physically consistent problem (consistent/;" in out
    assert "friction = 'joint'" in out and "contact_margin = 0.1" in out
    [row] = tables["consistent/"]
    expected = ocp.simulate(solves["consistent"], ocp.Robot.consistent())
    assert float(row.split()[2]) == pytest.approx(1e3 * expected.max_tracking_error, abs=1e-3)
    assert float(row.split()[3]) == pytest.approx(1e3 * expected.zmp_margin, abs=0.01)
    if name == "both":   # the two robots give two different walks and simulations
        assert tables["runs/"][0] != row


def test_run_picks_a_run_in_each_problem_or_in_the_consistent_one(files, capsys):
    assert list(_tables(_simulate(capsys, files["both"], "--run", "/".join(RUN)))) == \
        ["runs/", "consistent/"]
    assert list(_tables(_simulate(capsys, files["both"], "--run", "consistent/" + "/".join(RUN)))) \
        == ["consistent/"]
    assert cli.main(["simulate", files["both"], "--run", "consistent/ga/energy"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "consistent/collocation/height_100mm" in captured.err


def test_the_figure_is_written_as_a_png(files, tmp_path, capsys):
    path = tmp_path / "simulate.png"
    out = _simulate(capsys, files["both"], "--figure", str(path))
    assert f"wrote {path}" in out
    assert path.read_bytes().startswith(PNG)


def test_the_figure_says_which_problem_with_units_and_a_legend(solves):
    problems = [SimulatedProblem(f"the {name} problem", [(RUN, ocp.simulate(solution))])
                for name, solution in solves.items() if name != "wide"]
    figure = simulation_figure(problems)
    axes = figure.axes
    assert len(axes) == 4
    assert sum("paper problem" in a.get_title() for a in axes) == 2
    assert sum("consistent problem" in a.get_title() for a in axes) == 2
    assert all("[mm]" in a.get_ylabel() for a in axes)
    assert all("[s]" in a.get_xlabel() for a in axes[2:])
    assert all(a.get_legend() is not None for a in axes[2:])
    labels = [t.get_text() for t in axes[2].get_legend().get_texts()]
    assert "y = 100 mm" in labels and "collocation" in labels


@pytest.mark.parametrize("figure, message", [("sim.jpg", "is a PNG"),
                                             ("missing/sim.png", "does not exist")])
def test_a_bad_figure_path_fails_before_any_output(files, tmp_path, capsys, figure, message):
    assert cli.main(["simulate", files["plain"], "--figure", str(tmp_path / figure)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err and "--figure" in captured.err


def test_consistent_runs_are_simulated_with_their_own_robot(files, solves, capsys):
    out = _simulate(capsys, files["wide"])
    header = " ".join(_header(out))
    assert "sole |ZMP| <= 40/60 mm" in header
    assert "zmp_limit = 0.06 m" in out
    [row] = _tables(out)["consistent/"]
    own = ocp.simulate(solves["wide"])
    assert own.robot.zmp_limit == 0.06
    assert float(row.split()[3]) == pytest.approx(1e3 * own.zmp_margin, abs=0.01)
    wrong = ocp.simulate(solves["wide"], ocp.Robot.paper())
    assert 1e3 * (own.zmp_margin - wrong.zmp_margin) == pytest.approx(20.0)
