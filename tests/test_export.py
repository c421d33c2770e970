"""A walk taken out: the CSV of ``biped export`` / ``compare.export`` against the walk itself."""

from __future__ import annotations

import numpy as np
import pytest

import compare
import ocp
from compare import cli
from compare.export import COLUMNS, header, read_csv, walk_table, write_csv


@pytest.fixture(scope="module")
def walk():
    return ocp.solve(ocp.Problem.paper(cost="energy", height=0.2),
                     ocp.DirectCollocation(intervals=12))


def test_the_csv_reads_back_as_the_walk_at_the_rate(walk, tmp_path):
    table = walk_table(walk, rate=250.0)
    path = write_csv(tmp_path / "walk.csv", table)
    back = read_csv(path)
    assert list(back) == list(COLUMNS)
    t = back["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(walk.step.duration, abs=1e-15)
    assert np.allclose(np.diff(t)[:-1], 1 / 250.0, rtol=0, atol=1e-12)   # the rate, then T
    state, _ = walk.states_at(t)
    for k, name in enumerate(ocp.STATE):
        assert np.array_equal(back[name], state[k]), name                 # 17 digits: exact
    assert path.read_text().splitlines()[0] == header()


def test_the_joint_coordinates_and_forces_are_the_walk_s(walk):
    robot = walk.robot
    table = walk_table(walk, rate=20000.0)
    x, y, xdd, ydd = table["x"], table["y"], table["xdd"], table["ydd"]
    assert np.allclose(table["leg_length"] ** 2, x**2 + y**2, rtol=1e-12)
    assert np.allclose(np.sin(table["leg_angle"]) * table["leg_length"], x, atol=1e-12)
    dt = np.diff(table["t"])
    for coordinate, rate in (("leg_angle", "leg_angle_rate"), ("leg_length", "leg_length_rate")):
        slope = np.diff(table[coordinate]) / dt                            # central, 2nd order
        middle = (table[rate][1:] + table[rate][:-1]) / 2
        assert np.allclose(slope, middle, atol=1e-4 * np.max(np.abs(table[rate]))), coordinate
    assert np.allclose(table["prismatic_torque"], table["prismatic_force"] * robot.pinion_radius,
                       rtol=1e-12)
    # the ZMP of a point mass on a massless leg: where the ground's force passes through the sole
    zmp = x - y * xdd / (ydd + robot.gravity)
    assert np.allclose(table["zmp"], zmp, atol=1e-10)
    assert np.max(np.abs(table["zmp"])) <= robot.zmp_limit * (1 + 1e-6)


def test_the_command_exports_a_run_and_a_library_point(walk, tmp_path, capsys):
    results = compare.save(tmp_path / "walk.h5", walk)
    out = tmp_path / "walk.csv"
    assert cli.main(["export", str(results), "--run", "collocation/height_200mm", "--rate",
                     "100", "--out", str(out)]) == 0
    assert read_csv(out)["t"].size == int(walk.step.duration * 100) + 1
    assert cli.main(["export", str(results), "--run", "collocation/height_200mm", "--out",
                     str(out)]) == 0                                  # its own export: replaced
    error = capsys.readouterr().err
    assert cli.main(["export", str(results), "--out", str(out)]) == 2
    assert "--run is needed" in capsys.readouterr().err
    assert cli.main(["export", str(results), "--run", "ga/energy", "--out", str(out)]) == 2
    assert "choose from collocation/height_200mm" in capsys.readouterr().err
    assert cli.main(["export", str(results), "--run", "collocation/height_200mm", "--rate", "0",
                     "--out", str(out)]) == 2
    assert "--rate = 0.0 is out of range" in capsys.readouterr().err
    notes = tmp_path / "notes.csv"
    notes.write_text("mine\n")
    assert cli.main(["export", str(results), "--run", "collocation/height_200mm", "--out",
                     str(notes)]) == 2
    assert notes.read_text() == "mine\n" and not error


def test_a_library_walk_is_exported_at_its_step(tmp_path):
    import compare.library as library

    path = tmp_path / "library.h5"
    library.sweep((0.06, 0.07, 2), (0.7, 0.8, 2), ("torque_change",), out=path, progress=False)
    out = tmp_path / "walk.csv"
    assert cli.main(["export", str(path), "--step", "0.065", "0.75", "--rate", "200", "--out",
                     str(out)]) == 0
    table = read_csv(out)
    assert table["t"][-1] == pytest.approx(0.75) and table["x"][0] == pytest.approx(-0.0325)
    assert cli.main(["export", str(path), "--out", str(out)]) == 2           # no step given


def test_bad_rates_are_named():
    with pytest.raises(ValueError, match=r"rate = -1.0 is out of range"):
        walk_table(object(), -1.0)


def test_the_version_and_the_packaging_files(capsys):
    from importlib import metadata
    from pathlib import Path

    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"biped (prismatic-biped) {metadata.version('prismatic-biped')}"
    root = Path(__file__).resolve().parents[1]
    if (root / "pyproject.toml").exists():          # a checkout: the files the build ships
        assert "MIT License" in (root / "LICENSE").read_text()
        for package in ("ocp", "ga", "compare"):
            assert (root / package / "py.typed").exists()


def test_an_animation_has_its_frames_and_stays_small(walk, tmp_path, capsys):
    from PIL import Image

    from compare.figures.animation import COMMENT, is_animation, write_gif

    path = write_gif(tmp_path / "walk.gif", [("min CE", walk), ("again", walk)], frames=12)
    with Image.open(path) as image:
        assert image.n_frames == 12 and image.info["comment"] == COMMENT
        assert image.size == (480, 240)                    # two panels side by side
    assert is_animation(path) and path.stat().st_size < 500_000
    results = compare.save(tmp_path / "walk.h5", walk)
    out = tmp_path / "cli.gif"
    assert cli.main(["animate", str(results), "--run", "collocation/height_200mm", "--frames",
                     "5", "--out", str(out)]) == 0
    assert cli.main(["animate", str(results), "--run", "collocation/height_200mm", "--frames",
                     "5", "--out", str(out)]) == 0            # its own animation: replaced
    capsys.readouterr()
    assert cli.main(["animate", str(results), "--run", "collocation/height_200mm", "--frames",
                     "1", "--out", str(out)]) == 2
    assert "--frames = 1 is out of range" in capsys.readouterr().err
    notes = tmp_path / "notes.gif"
    notes.write_bytes(b"GIF89a mine")
    assert cli.main(["animate", str(results), "--run", "collocation/height_200mm", "--out",
                     str(notes)]) == 2
    assert notes.read_bytes() == b"GIF89a mine"
