"""compare.figures: the PNG files of the paper's figures, skipping what the data lacks; what a
reader sees in them (titles, legends, labels, markers, ticks)."""

import dataclasses
import itertools
import subprocess
import sys
import types

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgba

import compare
import ocp
from compare import figures
from compare.figures import common as figures_common
from compare.figures import gait as figures_gait
from compare.calibration import Calibration
from compare.figures import calibration as calibration_figures
from compare.figures import library as figures_library
from compare.reproduction import comparison_of, run_both, run_names
from compare.settings import Study

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ALL_FIGURES = ["convergence.png", "torques.png", "paths.png", "zmp.png", "energy_bars.png",
               "sensitivity.png", "gait.png", "forces.png"]
CONSISTENT = [f"consistent_{stem}.png" for stem in figures.CONSISTENT_FIGURES]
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
    study = Study.preset("paper").with_problem(step=step, robot=robot)
    runs = run_both(study, heights, intervals=20)
    return compare.Reproduction(robot, step, runs, comparison_of(runs, run_names(heights), study),
                                sensitivity=_sensitivity())


def _is_png(path) -> bool:
    return path.read_bytes()[:8] == PNG_SIGNATURE


@pytest.fixture
def unrendered(monkeypatch) -> list:
    """``make_figures`` with each figure built and its file named but not rendered (Agg's
    drawing is most of a figure's time; the consistent part's test renders every figure): the
    figures it was given, in order."""
    given = []

    def save(figure, path):
        given.append(figure)
        path.write_bytes(b"")

    monkeypatch.setattr(figures.comparison, "save", save)
    return given


def test_writes_every_figure(reproduction, tmp_path, unrendered):
    written = figures.make_figures(reproduction, tmp_path / "new" / "folder", samples=SAMPLES)
    assert [p.name for p in written] == ALL_FIGURES
    assert all(p.is_file() for p in written) and len(unrendered) == len(written)
    assert plt.get_fignums() == []  # no pyplot figure left open
    # the gait and the forces of one problem (one row of panels) are drawn here only
    for figure, path in zip(unrendered[-2:], written[-2:]):
        figures_common.save(figure, path)
        assert path.stat().st_size > 1000 and _is_png(path)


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


def test_missing_sensitivity_skips_its_figure(reproduction, tmp_path, unrendered):
    results = dataclasses.replace(reproduction, sensitivity=None)
    written = figures.make_figures(results, tmp_path, samples=SAMPLES)
    assert [p.name for p in written] == [n for n in ALL_FIGURES if n != "sensitivity.png"]
    assert not (tmp_path / "sensitivity.png").exists()
    assert len(unrendered) == len(written) and all(f.axes for f in unrendered)


def test_runs_only_skip_the_tables(reproduction, tmp_path, unrendered):
    """Duck typing: an object with robot, step and runs only gives the trajectory figures."""
    results = types.SimpleNamespace(robot=reproduction.robot, step=reproduction.step,
                                    runs={k: v for k, v in reproduction.runs.items()
                                          if k[0] == "ga"})
    written = figures.make_figures(results, tmp_path, samples=SAMPLES)
    assert [p.name for p in written] == ["convergence.png", "torques.png", "paths.png",
                                         "zmp.png", "gait.png", "forces.png"]
    assert len(unrendered) == len(written) and all(f.axes for f in unrendered)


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
    assert np.allclose(figures_common.intervals(t, mask), [(0.0, 0.1), (0.5, 0.7)])
    assert figures_common.intervals(t, np.zeros(11, dtype=bool)) == []


# ---------------------------------------------------------------- what a reader sees


def _sampled(results) -> figures_common.Samples:
    return figures_common.sample_runs(
        results, (*figures_common.COST_LABELS, figures_common.reference_name(results)), SAMPLES)


def _titles(figure) -> list[str]:
    suptitle = figure._suptitle.get_text() if figure._suptitle is not None else ""
    return [suptitle, *(axes.get_title() for axes in figure.axes)]


def _overlap(a, b) -> bool:
    """Whether two display boxes share area (touching edges do not count)."""
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.fixture(scope="module")
def consistent(reproduction) -> compare.Reproduction:
    """The paper's runs posing as a consistent part: its robot and comparison preset."""
    return dataclasses.replace(
        reproduction, robot=ocp.Robot.consistent(), sensitivity=None,
        comparison=dataclasses.replace(reproduction.comparison, preset="consistent"))


@pytest.mark.slow
def test_a_consistent_part_adds_its_figures_and_a_row_of_gait_and_forces(reproduction,
                                                                         consistent, tmp_path):
    results = dataclasses.replace(reproduction, consistent=consistent)
    written = figures.make_figures(results, tmp_path, samples=SAMPLES)
    assert [p.name for p in written] == [*ALL_FIGURES[:6], *CONSISTENT, "gait.png", "forces.png"]
    assert all(p.stat().st_size > 1000 and _is_png(p) for p in written)   # every figure drawn
    gait = figures_gait.gait_figure(results)
    titles = [a.get_title() for a in gait.axes if a.get_title()]
    assert len(titles) == 6                       # two problems × (min CE, min TC, best height)
    assert sum("consistent problem" in t for t in titles) == 3
    assert len(figures_gait.forces_figure(results, SAMPLES).axes) == 6
    assert plt.get_fignums() == []


@pytest.mark.parametrize("stem", figures.CONSISTENT_FIGURES)
def test_consistent_figures_have_their_own_titles(reproduction, consistent, stem):
    paper = figures.FIGURES[stem](reproduction, _sampled(reproduction))
    own = figures.FIGURES[stem](consistent, _sampled(consistent))
    assert any("paper Fig." in t for t in _titles(paper))
    assert not any("paper Fig." in t for t in _titles(own))
    text = " ".join(_titles(own))
    assert "Consistent problem" in text and "normal force ≥ 0.1 m g" in text
    assert "|τ_f| ≤ 1.2 N m" in text


class _Switching:
    """A run with exact-friction switch times (the paper fixture's runs have none)."""

    def __init__(self, run, switch_times):
        self.run, self.switch_times = run, np.asarray(switch_times)

    def __getattr__(self, name):
        return getattr(self.run, name)


def test_torques_legend_hides_no_switch_line(reproduction):
    runs = dict(reproduction.runs)
    runs[("collocation", "energy")] = _Switching(runs[("collocation", "energy")], [0.3])
    results = types.SimpleNamespace(robot=reproduction.robot, step=reproduction.step, runs=runs)
    figure = figures.torques_figure(results, _sampled(results))
    switch = [line for axes in figure.axes for line in axes.lines
              if np.allclose(line.get_xdata(), 0.3) and line.get_linestyle() == ":"]
    assert len(switch) == 2                                  # one per panel
    assert all(axes.get_legend() is None for axes in figure.axes)
    figure.draw_without_rendering()
    (legend,) = figure.legends
    box = legend.get_window_extent()
    assert not any(_overlap(box, axes.get_window_extent()) for axes in figure.axes)


def test_paths_tell_the_collocation_runs_apart_and_zoom_onto_the_reach(reproduction):
    figure = figures.paths_figure(reproduction, _sampled(reproduction))
    overview, zoom = figure.axes
    markers = {line.get_label(): line.get_marker() for line in overview.lines}
    ce, tc = markers["min CE, collocation"], markers["min TC, collocation"]
    assert ce not in ("None", "", None) and tc not in ("None", "", None) and ce != tc
    assert markers["min CE, GA"] in ("None", "")
    low, high = zoom.get_ylim()
    reach = reproduction.robot.leg_length_max * figures_common.MM
    assert high - low < 30 and low < reach < high       # a band at the leg's reach


def test_energy_bar_labels_do_not_touch(reproduction):
    figure = figures.energy_bars_figure(reproduction, _sampled(reproduction))
    figure.draw_without_rendering()
    (axes,) = figure.axes
    labels = [t for t in axes.texts if t.get_text().startswith("0.")]
    assert len(labels) == 2 * len(reproduction.comparison.names)
    assert all(t.get_rotation() == 90 for t in labels)
    boxes = [t.get_window_extent() for t in labels]
    assert not any(_overlap(a, b) for a, b in itertools.combinations(boxes, 2))


def test_forces_show_the_coulomb_level_and_the_normal_force_margin(consistent):
    figure = figures_gait.forces_figure(consistent, SAMPLES)
    leg, friction, normal = figure.axes[:3]
    robot = consistent.robot
    dashed = sorted(float(line.get_ydata()[0]) for line in friction.lines
                    if line.get_linestyle() == "--" and np.ptp(line.get_ydata()) == 0)
    assert dashed == [-robot.friction_force, robot.friction_force]
    margin = robot.contact_margin * robot.mass * robot.gravity
    assert any(np.allclose(line.get_ydata(), margin) for line in normal.lines)
    for axes in (leg, friction, normal):
        assert axes.get_xlabel() == "time t [s]" and "[N]" in axes.get_ylabel()
    # the drawn normal force is m (ÿ + g) of the run
    run = consistent.runs[("collocation", "energy")]
    drawn = next(line for line in normal.lines if line.get_label() == "min CE, collocation")
    samples = run.sample(SAMPLES)
    assert np.allclose(drawn.get_ydata(), robot.mass * (samples["ydd"] + robot.gravity))


def test_gait_draws_the_leg_from_the_ankle_to_the_hip(reproduction):
    figure = figures_gait.gait_figure(reproduction)
    panels = [a for a in figure.axes if a.get_title()]
    assert len(panels) == 3
    run = reproduction.runs[("collocation", "energy")]
    hips = run.sample(figures_gait.SNAPSHOTS)
    legs = [line for line in panels[0].lines
            if len(line.get_xdata()) == 2 and line.get_xdata()[0] == 0 == line.get_ydata()[0]
            and line.get_ydata()[1] > 0]                     # not the ground line y = 0
    assert len(legs) == figures_gait.SNAPSHOTS
    ends = np.array([[line.get_xdata()[1], line.get_ydata()[1]] for line in legs])
    assert np.allclose(ends, np.column_stack([hips["x"], hips["y"]]) * figures_common.MM)
    assert "best constant height" in panels[2].get_title()
    assert all(a.get_xlabel().endswith("[mm]") and a.get_ylabel().endswith("[mm]")
               for a in panels)


# ---------------------------------------------------------------- library and calibration


class _Sweep:
    def __init__(self, tables, status):
        self.tables, self._status = tables, status

    def metric(self, name):
        return self.tables[name]

    def status(self):
        return self._status


def _library() -> types.SimpleNamespace:
    """A 4 × 5 library of made-up numbers: J_TC far from J_CE, pale height cells, a failure."""
    lengths, durations = np.linspace(0.03, 0.09, 4), np.linspace(0.5, 1.1, 5)
    grid_t, grid_l = np.meshgrid(durations, lengths)
    spread = np.full(grid_t.shape, 0.200)
    spread[0, 0] = 0.0                           # one dark cell; every other one is pale
    low = 0.10 + 0.2 * grid_t * grid_l / 0.09
    tables = {"energy": 0.02 + 0.03 * grid_t * grid_l / 0.09,
              "torque_change": 1e-5 * (grid_l / 0.03) ** 3 * 10 ** grid_t,
              "height_min": low, "height_max": low + spread}
    status = np.full(grid_t.shape, "solved", dtype=object)
    status[-1, -1], status[-1, -2] = "failed", ""
    sweeps = {cost: _Sweep(tables, status.astype(str)) for cost in ("energy", "torque_change")}
    counts = {"solved": 18, "failed": 1, "missing": 1}
    return types.SimpleNamespace(lengths=lengths, durations=durations, sweeps=sweeps,
                                 counts=lambda: {cost: counts for cost in sweeps})


def test_library_energy_shows_each_costs_own_j():
    library = _library()
    figure = figures_library.library_energy_figure(library)
    ce, tc = figure.axes[:2]
    ce_bar, tc_bar = (axes.collections[0].colorbar.ax for axes in (ce, tc))
    assert ce.get_title().startswith("J_CE") and ce_bar.get_ylabel() == "J_CE [N² m² s]"
    assert tc.get_title().startswith("J_TC") and tc_bar.get_ylabel() == "J_TC [N² m²/s]"
    drawn = tc.collections[0].get_array()
    assert np.allclose(np.asarray(drawn).ravel(),
                       library.sweeps["torque_change"].metric("torque_change").ravel())


def test_library_height_labels_are_dark_on_pale_cells():
    figure = figures_library.library_height_figure(_library())
    axes = figure.axes[0]
    mesh = axes.collections[0]
    labels = [t for t in axes.texts if t.get_text().startswith("min y")]
    assert labels
    for text in labels:
        assert to_rgba(text.get_color()) == to_rgba("black")     # every cell under them is pale
    assert figures_common.text_color_on(mesh.cmap(mesh.norm(0.200 * 1e3))) == "black"
    assert figures_common.text_color_on(mesh.cmap(mesh.norm(0.0))) == "white"


def test_library_failures_has_a_legend_of_every_status():
    figure = figures_library.library_failures_figure(_library())
    (legend,) = figure.legends
    assert [t.get_text() for t in legend.get_texts()] == ["solved", "failed", "not yet solved"]


def _calibration(evaluations: int) -> Calibration:
    observables = [["reduction_vs_torque_change", 0.3, 0.03, 1.0, "equal"],
                   ["reduction_vs_100mm", 0.24, 0.03, 1.0, "equal"]]
    observed = np.random.default_rng(1).uniform(0.1, 0.5, (evaluations, 2, 2))
    observed[1, 0] = (0.30, 0.24)                              # the best: on the paper's point
    distance = np.abs(observed - [0.30, 0.24]).sum(axis=2) / 0.03
    return Calibration(settings={"seeds": [0, 1], "observables": observables},
                       unknown_names=("r",), combinations=("friction=paper", "friction=joint"),
                       observable_names=tuple(o[0] for o in observables),
                       run_names=("energy",), unit=np.zeros((evaluations, 1)),
                       combination=np.arange(evaluations) % 2,
                       phase=(np.arange(evaluations) >= 2).astype(int), raw={},
                       observed=observed, distance=distance)


def test_calibration_counts_evaluations_in_integers_and_shows_the_best_on_top(tmp_path):
    study = _calibration(3)
    figure = calibration_figures.calibration_figure(study)
    left, right = figure.axes
    figure.draw_without_rendering()
    ticks = [t for t in right.get_xticks() if right.get_xlim()[0] <= t <= right.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)
    (best,) = [line for line in left.lines if line.get_label().startswith("smallest distance")]
    others = [a for a in (*left.lines, *left.collections, *left.patches) if a is not best]
    assert best.get_zorder() > max(a.get_zorder() for a in others)
    assert best.get_markersize() >= 14
    assert np.allclose(best.get_xydata(), [[30.0, 24.0]])
    assert [p.name for p in calibration_figures.make_calibration_figures(study, tmp_path)] == [
        "calibration.png"]
