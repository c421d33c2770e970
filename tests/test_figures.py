"""compare.figures: the PNG files of the paper's figures, skipping what the data lacks."""

import dataclasses
import subprocess
import sys
import types

import matplotlib.pyplot as plt
import numpy as np
import pytest

import compare
from compare import figures
from compare.reproduction import comparison_of, run_both, run_names

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ALL_FIGURES = ["convergence.png", "torques.png", "paths.png", "zmp.png", "energy_bars.png",
               "sensitivity.png"]
SAMPLES = 201


def _sensitivity() -> compare.Sensitivity:
    """A small sensitivity table (values made up): two radii of one friction, one gene variant."""
    rows = [("paper", 0.02, "preset"), ("paper", 0.04, "preset"), ("joint", 0.04, "preset"),
            ("paper", 0.04, "narrow_height")]
    values = {"ga": np.array([0.3, 0.5, 0.4, 0.2]), "collocation": np.array([0.8, 0.8, 0.7, 0.8])}
    return compare.Sensitivity(
        labels=tuple(f"friction={f}, r={r:g} m, genes={g}" for f, r, g in rows),
        friction=tuple(r[0] for r in rows), pinion_radius=tuple(r[1] for r in rows),
        gene_ranges=tuple(r[2] for r in rows),
        reduction_vs_torque_change=values,
        reduction_vs_constant_height={m: v - 0.1 for m, v in values.items()},
        best_height={m: ("height_200mm",) * len(rows) for m in values})


@pytest.fixture(scope="module")
def reproduction(step, robot) -> compare.Reproduction:
    """Both methods on min CE, min TC and two heights (a coarse mesh: about 5 s)."""
    heights = [0.100, 0.200]
    runs = run_both(step, robot, heights, intervals=20)
    return compare.Reproduction(robot, step, runs, comparison_of(runs, run_names(heights)),
                                sensitivity=_sensitivity())


def _is_png(path) -> bool:
    return path.read_bytes()[:8] == PNG_SIGNATURE


def test_writes_every_figure(reproduction, tmp_path):
    written = figures.make_figures(reproduction, tmp_path / "new" / "folder", samples=SAMPLES)
    assert [p.name for p in written] == ALL_FIGURES
    assert all(p.is_file() and p.stat().st_size > 1000 and _is_png(p) for p in written)
    assert plt.get_fignums() == []  # every figure closed


def test_the_users_backend_and_pyplot_are_left_alone():
    """No ``matplotlib.use`` at import, no pyplot: a notebook's backend stays its own (and
    :func:`compare.figures.make_figures` leaves no figure open: test_writes_every_figure)."""
    code = ("import sys, matplotlib\n"
            "matplotlib.use('svg')\n"
            "import compare.figures\n"
            "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()\n"
            "assert 'matplotlib.pyplot' not in sys.modules\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]


def test_missing_sensitivity_skips_its_figure(reproduction, tmp_path):
    results = dataclasses.replace(reproduction, sensitivity=None)
    written = figures.make_figures(results, tmp_path, samples=SAMPLES)
    assert [p.name for p in written] == ALL_FIGURES[:-1]
    assert not (tmp_path / "sensitivity.png").exists()


def test_runs_only_skip_the_tables(reproduction, tmp_path):
    """Duck typing: an object with robot, step and runs only gives the trajectory figures."""
    results = types.SimpleNamespace(robot=reproduction.robot, step=reproduction.step,
                                    runs={k: v for k, v in reproduction.runs.items()
                                          if k[0] == "ga"})
    written = figures.make_figures(results, tmp_path, samples=SAMPLES)
    assert [p.name for p in written] == ["convergence.png", "torques.png", "paths.png",
                                         "zmp.png"]
    assert all(_is_png(p) for p in written)


def test_no_runs_writes_nothing(reproduction, tmp_path):
    results = types.SimpleNamespace(robot=reproduction.robot, step=reproduction.step, runs={})
    assert figures.make_figures(results, tmp_path) == []
    assert plt.get_fignums() == []


def test_unusable_folder_raises_naming_it(reproduction, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for folder in (blocker, blocker / "below"):
        with pytest.raises(ValueError, match="folder"):
            figures.make_figures(reproduction, folder)


@pytest.mark.parametrize("samples", [1, 2.5, True])
def test_bad_samples_raise_naming_it(reproduction, tmp_path, samples):
    with pytest.raises(ValueError, match="samples"):
        figures.make_figures(reproduction, tmp_path, samples=samples)


def test_ballistic_intervals():
    t = np.linspace(0.0, 1.0, 11)
    mask = np.zeros(11, dtype=bool)
    mask[[0, 1, 5, 6, 7]] = True
    assert np.allclose(figures._intervals(t, mask), [(0.0, 0.1), (0.5, 0.7)])
    assert figures._intervals(t, np.zeros(11, dtype=bool)) == []
