"""Every bad input gets one clear line: a ``ValueError`` naming the parameter or key, its value
and what is allowed, raised before any solver runs; on the command line ``biped: error: ...``,
exit status 2 and no traceback."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time

import numpy as np
import pytest

import compare
import ga
import ocp
from compare import cli, library, workers
from compare.calibration import calibrate
from compare.calibration.store import save_calibration
from ocp.checks import check_int, check_real
from ocp.one_mesh import SolveShape, solve_on_mesh
from ocp.parameters import check_problem

STEP, ROBOT = ocp.Step.paper(), ocp.Robot.paper()


def _one_line_error(capsys) -> str:
    """The command's standard error, checked to be one ``biped: error:`` line."""
    error = capsys.readouterr().err.strip()
    assert error.startswith("biped: error: ") and "\n" not in error, error
    assert "Traceback" not in error
    return error


# ---------------------------------------------------------------- presets


PRESETS = {
    "typo": '[ga]\npopulaton = 10\n',
    "section_typo": '[gaa]\npopulation = 10\n',
    "half_population": '[ga]\npopulation = 80.5\n',
    "many": "[ga]\npopulation = 'many'\n",
    "penalty_text": "[ga]\npenalty = 'x'\n",
    "no_dense_check": '[ga]\ndense_check = 0\n',
    "robot_value": 'robot = 3\n',
}
"""Each a preset of ``base = "paper"`` with one bad line."""


@pytest.fixture
def bad_presets(monkeypatch, tmp_path):
    """The presets of :data:`PRESETS` and ``missing_base``, whose base does not exist."""
    paths = {}
    for name, text in {**{name: f'base = "paper"\n{text}' for name, text in PRESETS.items()},
                       "missing_base": 'base = "nope"\n'}.items():
        paths[name] = tmp_path / f"{name}.toml"
        paths[name].write_text(text)
    original = ocp.parameters._preset_path
    monkeypatch.setattr(ocp.parameters, "_preset_path",
                        lambda name: paths[name] if name in paths else original(name))
    monkeypatch.setattr(ga.api, "run", lambda *a, **k: pytest.fail("the GA ran before the check"))
    ocp.parameters._load_preset_cached.cache_clear()
    yield
    ocp.parameters._load_preset_cached.cache_clear()


@pytest.mark.parametrize("preset, message", [
    ("typo", r"^\[ga\] populaton of preset 'typo' is not known: did you mean 'population'\?$"),
    ("section_typo", r"^section \[gaa\] of preset 'section_typo' is not known: did you mean "
                     r"\[ga\]\?$"),
    ("half_population", r"^\[ga\] population of preset 'half_population' = 80.5 is out of "
                        r"range: allowed integers 2 to 10000000$"),
    ("many", r"^\[ga\] population of preset 'many' = 'many' is out of range"),
    ("penalty_text", r"^\[ga\] penalty of preset 'penalty_text' = 'x' is out of range: "
                     r"allowed \[0, inf\)$"),
    ("no_dense_check", r"^\[ga\] dense_check of preset 'no_dense_check' = 0 is out of range: "
                       r"allowed integers >= 2$"),
    ("robot_value", r"^\[robot\] of preset 'robot_value' = 3 is not allowed: a section \[robot\]"),
    ("missing_base", r"^base of preset 'missing_base' = 'nope' is not allowed: no file "
                     r"nope.toml in data/, use one of \('consistent', 'paper'\)$"),
])
def test_a_bad_preset_is_named_before_the_ga_runs(bad_presets, preset, message):
    with pytest.raises(ValueError, match=message):
        ga.GASettings.preset(preset)           # [ga]'s owner checks it as it reads it
    if not message.startswith(r"^\[ga\]"):    # the file's own structure: any reader
        with pytest.raises(ValueError, match=message):
            ocp.parameters.load_preset(preset)
    with pytest.raises(ValueError, match=message):
        ga.optimize(ocp.Problem.preset(preset, robot=ROBOT, step=STEP), ga.GASettings.preset(preset, population=4, generations=1))


def test_the_owner_of_a_section_checks_it_and_the_problem_reads_past_it(bad_presets):
    """``[ga]``'s schema is the GA's (``ga.settings.GA_KEYS``): the problem's layer reads a file
    whose ``[ga]`` is wrong (not its section), the GA's settings name the key; a section no layer
    owns is named by any reader."""
    assert ocp.parameters.load_preset("typo")["ga"]["populaton"] == 10
    assert ocp.Problem.preset("typo") == ocp.Problem.paper()
    with pytest.raises(ValueError, match=r"^\[ga\] populaton of preset 'typo' is not known"):
        ga.GASettings.preset("typo")
    with pytest.raises(ValueError, match=r"^section \[gaa\] of preset 'section_typo'"):
        ocp.Problem.preset("section_typo")


def test_a_robot_section_that_is_a_value_is_named_by_the_robot_of_the_preset(bad_presets):
    with pytest.raises(ValueError, match=r"\[robot\] of preset 'robot_value' = 3"):
        ocp.Robot.preset("robot_value")


def test_a_preset_that_does_not_exist_names_the_presets_there_are():
    message = (r"^preset = 'nope' is not allowed: no file nope.toml in data/, use one of "
               r"\('consistent', 'paper'\)$")
    with pytest.raises(ValueError, match=message):
        ga.optimize(ocp.Problem.preset("nope", robot=ROBOT, step=STEP), ga.GASettings.preset("nope"))
    with pytest.raises(ValueError, match=r"preset = \['paper'\] is not allowed"):
        ocp.parameters.load_preset(["paper"])
    assert ocp.parameters.preset_names() == ("consistent", "paper")


def test_the_shipped_presets_pass_their_own_checks():
    for name in ocp.parameters.preset_names():
        ocp.parameters.check_preset(name, ocp.parameters.load_preset(name))


# ---------------------------------------------------------------- results files


def test_a_folder_is_not_a_results_file(tmp_path, capsys):
    with pytest.raises(compare.NotOurFile, match=r"is a folder, not a results file"):
        compare.load(tmp_path)
    with pytest.raises(compare.NotOurFile, match=r"is a folder"):
        library.load_library(tmp_path)
    for command in ("show", "simulate"):
        assert cli.main([command, str(tmp_path)]) == 2
        assert f"'{tmp_path}' is a folder, not a results file" in _one_line_error(capsys)


# ---------------------------------------------------------------- numbers


@pytest.mark.parametrize("call, name", [
    (lambda: ocp.Robot.paper(mass=10**400), "Robot.mass"),
    (lambda: ocp.Step(length=10**400, duration=0.8), "Step.length"),
    (lambda: ocp.solve(ocp.Problem(ROBOT, STEP, "energy", 10**400)), "height"),
    (lambda: ga.optimize(ocp.Problem(ROBOT, STEP, "energy", 10**400)), "height"),
    (lambda: ga.optimize(ocp.Problem(ROBOT, STEP), ga.GASettings.preset('paper', population=10**400)), "population"),
    (lambda: ocp.solve(ocp.Problem(ROBOT, STEP), ocp.DirectCollocation(ipopt_options={"tol": 10**400})), r"ipopt_options\['tol'\]"),
])
def test_an_integer_too_large_for_a_float_is_out_of_range(call, name):
    with pytest.raises(ValueError, match=rf"^{name} = 1000000000000000\.\.\.00000000 \(401 "
                                         rf"characters\) is out of range"):
        call()


def test_a_0d_array_is_a_number_as_its_numpy_scalar_is():
    for value in (np.asarray(1.5), np.float64(1.5)):
        assert ocp.Robot.paper(mass=value).mass == 1.5
    for value in (np.asarray(2), np.int64(2)):
        assert ocp.Robot.paper(mass=value).mass == 2.0
        assert check_int("count", value, 0) == 2
    assert ocp.Step(length=np.asarray(0.07), duration=0.8) == STEP
    assert ocp.Robot.paper(ankle_torque_max=np.asarray(np.inf)).ankle_torque_max == np.inf
    check_problem(STEP, ROBOT, "energy", np.asarray(0.2))
    for value in (np.asarray([1.5]), np.asarray(True), np.asarray("1.5")):
        with pytest.raises(ValueError, match="is out of range"):
            check_real("x", value)


def test_a_solve_on_one_mesh_without_a_friction_smoothing_is_refused():
    shape = SolveShape(ocp.Problem(ROBOT, STEP), ocp.DirectCollocation(intervals=4))
    with pytest.raises(ValueError, match=r"^smoothings = \[\]: expected one or more friction "
                                         r"smoothings"):
        solve_on_mesh(shape, np.linspace(0.0, 1.0, 5), None, None, [])


# ---------------------------------------------------------------- the command line


def test_a_negative_range_start_is_parsed_and_refused_as_a_length(tmp_path, capsys):
    out = tmp_path / "library.h5"
    assert cli.main(["library", "--lengths", "-0.02:0.12:3", "--out", str(out)]) == 2
    error = _one_line_error(capsys)
    assert error == "biped: error: --lengths: Step.length = -0.02 is out of range: allowed (0, 2] m"
    assert not out.exists()


@pytest.fixture(scope="module")
def files_without_walks(tmp_path_factory):
    """A gait library and a calibration study, each in a results file of its own."""
    folder = tmp_path_factory.mktemp("no_walks")
    gait_library = folder / "library.h5"
    library.save_library(gait_library, library.sweep([0.06, 0.07], [0.7, 0.8], ("torque_change",)))
    calibration = folder / "calibration.h5"
    save_calibration(calibration, calibrate(1, seeds=[0], heights=[0.1, 0.25], generations=2,
                                            batch=2))
    return {"a gait library": gait_library, "a calibration study": calibration}


@pytest.mark.parametrize("kind", ["a gait library", "a calibration study"])
def test_simulate_of_a_file_without_walks_says_so(files_without_walks, kind, capsys):
    path = files_without_walks[kind]
    assert cli.main(["simulate", str(path)]) == 2
    assert _one_line_error(capsys) == (f"biped: error: {path} is {kind}: it holds no walks to "
                                       f"simulate (see 'biped show {path}')")


def test_every_flag_of_every_command_has_help():
    parser = cli.build_parser()
    (commands,) = [action for action in parser._actions
                   if isinstance(action, argparse._SubParsersAction)]
    missing = [f"{name} {action.option_strings or action.dest}"
               for name, command in commands.choices.items() for action in command._actions
               if not (action.help or "").strip()]
    assert not missing


def test_the_library_command_refuses_a_huge_grid_unless_told_yes(tmp_path, capsys, monkeypatch):
    class Swept(Exception):
        pass

    def sweep(*args, **kwargs):
        raise Swept

    monkeypatch.setattr(library, "sweep", sweep)
    real_check_grid = library.check_grid
    monkeypatch.setattr(library, "check_grid",
                        lambda *a, **k: pytest.fail("the grid was built before the cap"))
    out = tmp_path / "library.h5"
    huge = ["library", "--lengths", "0.02:0.12:100000", "--cost", "energy", "--out", str(out)]
    assert cli.main(huge) == 2
    assert _one_line_error(capsys) == (
        "biped: error: the grid --lengths 0.02:0.12:100000 x --durations 0.4:1.2:9 has 900,000 "
        "points per cost (100000 x 9), more than 10,000: pass --yes to sweep it")
    assert not out.exists()
    monkeypatch.setattr(library, "check_grid", real_check_grid)
    with pytest.raises(Swept):
        cli.main(["library", "--lengths", "0.02:0.12:1100", "--out", str(out)])   # 9,900
    with pytest.raises(Swept):
        cli.main([*huge[:2], "0.02:0.12:2000", *huge[3:], "--yes"])


# ---------------------------------------------------------------- Dask


def test_a_scheduler_without_the_distributed_extra_says_how_to_install_it(tmp_path, capsys,
                                                                          monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)     # import distributed fails
    out = tmp_path / "library.h5"
    assert cli.main(["library", "--lengths", "0.06:0.07:2", "--durations", "0.7:0.8:2",
                     "--scheduler", "local", "--out", str(out)]) == 2
    assert "pip install '.[distributed]'" in _one_line_error(capsys)
    with pytest.raises(ImportError, match=r"pip install '\.\[distributed\]'"):
        with workers.open_executor(2, "local"):
            pass


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="Dask is the optional extra: pip install '.[distributed]'")
def test_a_scheduler_nobody_listens_on_fails_in_seconds_naming_it(tmp_path, capsys, monkeypatch):
    assert getattr(workers, "CONNECT_TIMEOUT", 30) <= 5
    monkeypatch.setattr(workers, "CONNECT_TIMEOUT", 1.0, raising=False)
    out = tmp_path / "library.h5"
    started = time.perf_counter()
    assert cli.main(["library", "--lengths", "0.06:0.07:2", "--durations", "0.7:0.8:2",
                     "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]) == 2
    assert time.perf_counter() - started < 10
    assert "scheduler 'tcp://127.0.0.1:1': no Dask scheduler answered within 1 s" in \
        _one_line_error(capsys)
