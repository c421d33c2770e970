"""Figures of the paper's comparison (Capi et al. 2002, Figs. 6–11) and of the sensitivity study.

Every figure puts the collocation result beside the GA one where both exist (GA solid,
collocation dashed). The code reads only the attributes ``robot``, ``runs``, ``comparison``,
``crossval``, ``sensitivity`` and ``consistent``, so it draws a :class:`compare.Reproduction` and
a :class:`compare.Results` read back from a file alike; a figure whose data is absent is skipped.
The figures of a reproduction's consistent part (``consistent_*.png``) carry titles of their own
that say so and what that problem is (:func:`compare.figures.common.problem_title`). The stick
figures of the leg and the forces (``gait.png``, ``forces.png``) are drawn by
:mod:`compare.figures.gait`, the gait library's by :mod:`compare.figures.library`.

The figures are :class:`matplotlib.figure.Figure` objects drawn with the object API: no pyplot
state, no figure left open and the user's backend untouched (a notebook's stays as it was); the
PNG bytes are rendered in memory and written by :func:`compare.atomic.atomic_write_bytes`.

(:func:`make_figures`, exported by :mod:`compare.figures`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import PercentFormatter

from ocp.checks import check_int

from ..atomic import writable_folder
from ..crossval import CONTACT_FRACTION
from .common import (COST_COLORS, COST_LABELS, COST_UNITS, METHOD_COLORS,
                             METHOD_LABELS, MM, PAPER, REFERENCE_COLOR, Samples, cost_symbol,
                             figure_legend, finish, intervals, new_figure, plot_pair, problem_of,
                             problem_title, reference_name, run_label, runs_of, sample_runs, save)
from .gait import WHOLE_FIGURES
from .library import LIBRARY_FIGURES, library_figures
from ..tables import BASELINE_TEXT, METHODS, height_name

__all__ = ["CONSISTENT_FIGURES", "FIGURES", "LIBRARY_FIGURES", "WHOLE_FIGURES",
           "convergence_figure", "energy_bars_figure", "library_figures", "make_figures",
           "paths_figure", "sensitivity_figure", "torques_figure", "zmp_figure"]

# ---------------------------------------------------------------- Figs. 6–7: convergence


def _convergence_panel(axes: Axes, results: Any, cost: str) -> bool:
    runs = runs_of(results)
    best = runs.get(("ga", cost))
    if best is None:
        return False
    generation, minimum, mean = best.history[:, 0], best.history[:, 1], best.history[:, 2]
    color = COST_COLORS[cost]
    axes.plot(generation, minimum, color=color, label="GA best")
    axes.plot(generation, mean, color=color, alpha=0.45, linewidth=1.0, label="GA mean")
    free = runs.get(("collocation", cost))
    if free is not None:
        optimum = float(getattr(free, cost))  # the run's J_CE or J_TC, by the cost's name
        axes.axhline(optimum, color="black", linestyle="--",
                     label=f"collocation optimum {optimum:.3g}")
    report = (getattr(results, "crossval", None) or {}).get(cost)
    if report is not None and "refined" in report.values:
        axes.axhline(report.values["refined"], color="black", linestyle=":",
                     label=f"GA refined by gradient {report.values['refined']:.3g}")
    axes.set_yscale("log")
    figure_number = 6 if cost == "energy" else 7
    paper = problem_of(results) == PAPER
    finish(axes, f"{COST_LABELS[cost]}" + (f" (paper Fig. {figure_number})" if paper else ""),
           "generation", f"{cost_symbol(cost)} [{COST_UNITS[cost]}] (GA: penalty included)")
    return True


def convergence_figure(results: Any, sampled: Samples) -> Figure | None:
    """GA best and mean cost per generation for min CE and min TC (paper Figs. 6–7).

    The collocation optimum of the same cost is a dashed line, the gradient refinement of the
    GA's polynomial (cross-validation, when present) a dotted one.
    """
    costs = [c for c in COST_LABELS if ("ga", c) in runs_of(results)]
    if not costs:
        return None
    figure, panels = new_figure(len(costs), width=5.6 * len(costs))
    for axes, cost in zip(panels, costs):
        _convergence_panel(axes, results, cost)
    figure.suptitle(problem_title(results, "GA convergence (paper Figs. 6–7)",
                                  "GA convergence, best and mean cost per generation"))
    return figure


# ---------------------------------------------------------------- Fig. 8: torques


TORQUE_LIMITS = {"ankle_torque": "ankle_torque_max", "prismatic_torque": "prismatic_torque_max"}
"""The robot's limit of each torque (``inf`` in the paper's problem: not drawn)."""


def _switch_lines(axes: Axes, results: Any, label: bool) -> None:
    """The friction switch times of each collocation run with exact friction, dotted."""
    runs = runs_of(results)
    for cost in COST_LABELS:
        times = np.asarray(getattr(runs.get(("collocation", cost)), "switch_times", ()))
        for i, time in enumerate(times):
            axes.axvline(time, color=COST_COLORS[cost], linestyle=":", linewidth=1.2,
                         label=(f"friction switch, {COST_LABELS[cost]}, collocation"
                                if label and i == 0 else None))


def torques_figure(results: Any, sampled: Samples) -> Figure | None:
    """Ankle torque and prismatic (motor) torque against time for min CE and min TC (Fig. 8).

    The friction switches of exact friction are dotted vertical lines, finite torque limits
    dash-dotted horizontal ones; the legend sits below the panels, where it hides nothing.
    """
    keys = {"ankle_torque": "ankle torque τ",
            "prismatic_torque": "prismatic joint torque τ_f = f r"}
    figure, panels = new_figure(2, width=11.5, height=4.8)
    drawn = [plot_pair(axes, sampled, cost, "t", key, color=COST_COLORS[cost])
             for axes, key in zip(panels, keys) for cost in COST_LABELS]
    if not any(drawn):
        return None
    for i, (axes, (key, title)) in enumerate(zip(panels, keys.items())):
        axes.axhline(0.0, color="black", linewidth=0.6)
        limit = getattr(results.robot, TORQUE_LIMITS[key], np.inf)
        if np.isfinite(limit) and limit > 1.5 * np.max(np.abs(axes.get_ylim())):
            title += f" (limit ±{limit:g} N m off the scale)"   # drawn, it would squash τ
        elif np.isfinite(limit):
            for sign in (1.0, -1.0):
                axes.axhline(sign * limit, color="black", linestyle="-.", linewidth=1.0,
                             label=f"torque limit ±{limit:g} N m" if sign > 0 else None)
        _switch_lines(axes, results, label=i == 1)
        finish(axes, title, "time t [s]", "torque [N m]", legend=False)
    figure_legend(figure, panels, ncol=4)
    figure.suptitle(problem_title(results, "Torques (paper Fig. 8); GA solid, collocation dashed",
                                  "torques of min CE and min TC; GA solid, collocation "
                                  "dashed"))
    return figure


# ---------------------------------------------------------------- Fig. 9: paths


PATH_MARKERS = {"energy": "o", "torque_change": "s", "reference": "^"}
"""Markers of the collocation paths, one per run: curves on the same band stay apart."""

ZOOM_BAND = 0.010
"""A path this close below the leg's reach [m] gets the zoom panel of :func:`paths_figure`."""


def _path_styles(key: str, offset: int, samples: int) -> dict[str, dict[str, Any]]:
    """Hollow markers on the collocation line of one run, staggered between runs."""
    every = max(samples // 12, 1)
    return {"collocation": {"marker": PATH_MARKERS[key], "markerfacecolor": "white",
                            "markersize": 5.5, "markevery": (offset * every // 3, every)}}


def _draw_paths(axes: Axes, results: Any, sampled: Samples) -> bool:
    samples = len(next(iter(sampled.values()))["t"]) if sampled else 2
    drawn = False
    for offset, cost in enumerate(COST_LABELS):
        drawn |= plot_pair(axes, sampled, cost, "x", "y", color=COST_COLORS[cost],
                           x_scale=MM, y_scale=MM, styles=_path_styles(cost, offset, samples))
    if drawn:
        plot_pair(axes, sampled, reference_name(results), "x", "y", color=REFERENCE_COLOR,
                  x_scale=MM, y_scale=MM, styles=_path_styles("reference", 2, samples))
    return drawn


def _near_reach(results: Any, sampled: Samples) -> np.ndarray:
    """The heights [m] of every sample within :data:`ZOOM_BAND` below the leg's reach."""
    reach = results.robot.leg_length_max
    near = [s["y"][s["y"] >= np.sqrt(np.maximum(reach ** 2 - s["x"] ** 2, 0.0)) - ZOOM_BAND]
            for s in sampled.values()]
    return np.concatenate(near) if near else np.zeros(0)


def paths_figure(results: Any, sampled: Samples) -> Figure | None:
    """The point mass's path ``y`` against ``x`` for min CE, min TC and y = 100 mm (Fig. 9).

    Collocation paths carry hollow markers, one shape per run. When a path runs along the leg's
    reach (within :data:`ZOOM_BAND`), a second panel zooms onto that band, where the broad
    band of the overview would hide the paths.
    """
    near = _near_reach(results, sampled)
    figure, panels = new_figure(2 if near.size else 1, width=12.0 if near.size else 7.0,
                                height=5.0)
    if not _draw_paths(panels[0], results, sampled):
        return None
    _leg_reach(panels[0], results)
    paper = "Point-mass path (paper Fig. 9; axes not to scale)"
    own = "Point-mass path (axes not to scale)"
    finish(panels[0], paper if problem_of(results) == PAPER else own,
           "horizontal position x [mm]", "vertical position y [mm]", legend=False)
    if near.size:
        zoom = panels[1]
        _draw_paths(zoom, results, sampled)
        _leg_reach(zoom, results, broad=False)
        low, high = near.min() * MM - 0.5, results.robot.leg_length_max * MM + 0.5
        zoom.set_ylim(low, high)
        panels[0].axhspan(low, high, facecolor="none", edgecolor="black", linewidth=0.8,
                          linestyle="-", label="zoomed (right)")
        finish(zoom, f"zoom onto the leg's reach: y from {low:.1f} to {high:.1f} mm",
               "horizontal position x [mm]", "vertical position y [mm]", legend=False)
    figure_legend(figure, panels, ncol=1, loc="outside right center")
    if problem_of(results) != PAPER:
        figure.suptitle(problem_title(results, paper, "point-mass path; GA solid, collocation "
                                      "dashed with markers"))
    return figure


def _leg_reach(axes: Axes, results: Any, broad: bool = True) -> None:
    """The leg-length limit ``x² + y² = l_max²`` over the step: a broad light band
    (``broad``), or a thin black line for a zoom."""
    x = np.linspace(-0.5, 0.5, 201) * results.step.length
    y = np.sqrt(results.robot.leg_length_max ** 2 - x ** 2)
    style: dict[str, Any] = ({"color": REFERENCE_COLOR, "alpha": 0.35, "linewidth": 5.0} if broad
             else {"color": "black", "linewidth": 0.8})
    limit = f"leg length limit l_max = {results.robot.leg_length_max * MM:g} mm"
    axes.plot(x * MM, y * MM, zorder=1, **style, label=limit if broad else f"{limit} (zoom)")


# ---------------------------------------------------------------- Fig. 10: ZMP


def _no_contact(samples: dict[str, np.ndarray], gravity: float) -> np.ndarray:
    """Where the normal force nearly vanishes, ``ÿ + g < 0.01 g``: the ZMP is undefined there."""
    return samples["ydd"] + gravity < CONTACT_FRACTION * gravity


def _shade_ballistic(axes: Axes, sampled: Samples, name: str, gravity: float) -> None:
    for method in METHODS:
        samples = sampled.get((method, name))
        if samples is None:
            continue
        phases = intervals(samples["t"], _no_contact(samples, gravity))
        for i, (start, end) in enumerate(phases):
            axes.axvspan(start, end, color=METHOD_COLORS[method], alpha=0.15, linewidth=0,
                         label=(f"ballistic phase, {METHOD_LABELS[method]}: ÿ + g < "
                                f"{CONTACT_FRACTION:g} g, ZMP undefined") if i == 0 else None)


def zmp_figure(results: Any, sampled: Samples) -> Figure | None:
    """ZMP against time for min CE with the sole limits ``±zmp_limit`` (paper Fig. 10)."""
    gravity, limit = results.robot.gravity, results.robot.zmp_limit
    figure, (axes,) = new_figure(width=7.5, height=4.6)
    if not plot_pair(axes, sampled, "energy", "t", "zmp", color=COST_COLORS["energy"],
                     y_scale=MM, mask=lambda s: _no_contact(s, gravity)):
        return None
    _shade_ballistic(axes, sampled, "energy", gravity)
    for sign in (1.0, -1.0):
        axes.axhline(sign * limit * MM, color="black", linestyle=":",
                     label=f"sole edges ±{limit * MM:g} mm" if sign > 0 else None)
    axes.set_ylim(-1.25 * limit * MM, 1.25 * limit * MM)
    finish(axes, problem_title(results, "Zero moment point of min CE (paper Fig. 10)",
                               "zero moment point of min CE", width=70), "time t [s]",
           "ZMP x_zmp [mm] (ankle at 0)")
    axes.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    return figure


# ---------------------------------------------------------------- Fig. 11: J_CE bars


def _reduction_text(comparison: Any, refined: Any = None) -> str:
    lines = ["reduction of J_CE by min CE:"]
    rows = [(METHOD_LABELS[m], comparison.reductions[m]) for m in METHODS]
    if refined is not None:
        rows.insert(1, ("GA refined", refined.reductions))
    for label, r in rows:
        lines.append(f"{label:>11}: {100 * r.vs_torque_change:5.1f} % vs TC, "
                     f"{100 * r.vs_constant_height:5.1f} % vs best height "
                     f"({run_label(r.best_height)})")
    paper_tc = comparison.paper_reduction_vs_torque_change
    paper_height = comparison.paper_reduction_vs_constant_height
    lines.append(f"{'paper':>11}: {100 * paper_tc:5.1f} % vs TC, "
                 f"{100 * paper_height:5.1f} % vs {_paper_height(comparison)}")
    baseline = getattr(comparison, "torque_change_baseline", "own")
    if baseline != "own":
        lines.append(f"TC baseline of both: {BASELINE_TEXT[baseline]}")
    return "\n".join(lines)


def _bars(axes: Axes, comparison: Any, method: str, offset: float, width: float) -> None:
    """One method's ``J_CE`` bars, labelled with their values; failed runs hatched."""
    positions = np.arange(len(comparison.names)) + offset
    bars = axes.bar(positions, comparison.energy[method], width, color=METHOD_COLORS[method],
                    label=METHOD_LABELS[method])
    for bar, success in zip(bars, comparison.success[method]):
        if not success:
            bar.set_hatch("//")
    # upright labels of neighbouring bars touch (0.288 beside 0.292): turned, they never do
    axes.bar_label(bars, fmt="%.3f", fontsize="x-small", padding=2, rotation=90)


def energy_bars_figure(results: Any, sampled: Samples) -> Figure | None:
    """``J_CE`` of every trajectory, GA and collocation side by side (paper Fig. 11); with a
    cross-validation of min CE, its gradient refinement of the GA's polynomial as a black bar
    over the GA's min-CE bar, and with :attr:`Reproduction.refined` every refined GA row."""
    comparison = getattr(results, "comparison", None)
    if comparison is None:
        return None
    figure, (axes,) = new_figure(width=9.0, height=5.2)
    width = 0.38
    for offset, method in zip((-width / 2, width / 2), METHODS):
        _bars(axes, comparison, method, offset, width)
    if not all(np.all(comparison.success[m]) for m in METHODS):
        axes.add_patch(Rectangle((0, 0), 0, 0, facecolor="white", edgecolor="black",
                                 hatch="//", label="hatched: run failed or infeasible"))
    baseline = getattr(comparison, "torque_change_baseline", "own")
    if baseline != "own" and comparison.torque_change_baseline_energy is not None:
        axes.axhline(comparison.torque_change_baseline_energy, color="0.3", linestyle="--",
                     linewidth=1.0, label=f"TC baseline of both "
                     f"({comparison.torque_change_baseline_energy:.3f})")
    refined = getattr(results, "refined", None)
    report = (getattr(results, "crossval", None) or {}).get("energy")
    if refined is not None:          # every GA row refined: a black bar over each GA bar
        marks = list(zip(refined.names, refined.energy, refined.success))
        label = (f"GA run refined by gradient (min CE "
                 f"{refined.energy[refined.names.index('energy')]:.3f})")
    elif report is not None and "refined" in report.values:
        marks = [("energy", report.values["refined"], report.refinement.success)]
        label = f"GA min CE refined by gradient ({report.values['refined']:.3f})"
    else:
        marks = []
    for name, value, success in marks:
        if name in comparison.names:
            where = comparison.names.index(name) - width / 2
            axes.hlines(value, where - width / 2, where + width / 2, color="black",
                        linewidth=2.0, linestyle="-" if success else ":", label=label)
            label = ""                # no legend entry: the first mark's names them all
    if marks and not all(success for _, _, success in marks):
        axes.plot([], [], color="black", linestyle=":", label="dotted: refinement failed")
    axes.set_xticks(np.arange(len(comparison.names)),
                    [run_label(n) for n in comparison.names], rotation=20)
    # headroom: the turned value labels of the highest bars stay below the reductions box
    axes.set_ylim(0, 1.7 * max(float(np.max(comparison.energy[m])) for m in METHODS))
    axes.text(0.01, 0.98, _reduction_text(comparison, refined), transform=axes.transAxes,
              va="top",
              ha="left", family="monospace", fontsize="small",
              bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9})
    finish(axes, problem_title(results, "Consumed energy of each trajectory (paper Fig. 11)",
                               "consumed energy J_CE of each trajectory"), "trajectory",
           f"J_CE [{COST_UNITS['energy']}]", legend=False)
    axes.legend(fontsize="small", loc="upper right")
    return figure


# ---------------------------------------------------------------- sensitivity


def _paper_height(comparison: Any) -> str:
    """The paper's cheapest constant height, ``"y = 100 mm"``."""
    return run_label(height_name(comparison.paper_best_height))


FRICTION_LINES = ("-", "--", "-.", ":")
VARIANT_MARKERS = ("s", "^", "D", "v", "P", "X")


def _sensitivity_panel(axes: Axes, study: Any, values: dict[str, np.ndarray],
                       paper: float | None, title: str, paper_label: str) -> None:
    """One reduction against the pinion radius.

    One line per method and friction model over the rows with the preset gene ranges; the
    gene-range variants as separate markers, for the GA only (collocation has no genes: its
    rows of a variant repeat the preset one); the paper's value dotted (``None``: not drawn).
    """
    radius = np.asarray(study.pinion_radius, dtype=float)
    variant = [str(v) for v in study.gene_ranges]
    friction = [str(f) for f in study.friction]
    preset = [i for i, v in enumerate(variant) if v == "preset"]
    for method in METHODS:
        color = METHOD_COLORS[method]
        for line, model in zip(FRICTION_LINES, dict.fromkeys(friction[i] for i in preset)):
            rows = np.array([i for i in preset if friction[i] == model])
            rows = rows[np.argsort(radius[rows])]
            axes.plot(radius[rows], values[method][rows], color=color, linestyle=line,
                      marker="o", label=f"{METHOD_LABELS[method]}, friction '{model}'")
    variants = [v for v in dict.fromkeys(variant) if v != "preset"]
    for marker, name in zip(VARIANT_MARKERS, variants):
        rows = np.array([i for i, v in enumerate(variant) if v == name])
        axes.scatter(radius[rows], values["ga"][rows], color=METHOD_COLORS["ga"], marker=marker,
                     s=70, edgecolor="black", zorder=3,
                     label=f"GA, gene ranges '{name}' (friction '{friction[rows[0]]}')")
    if paper is not None:
        axes.axhline(paper, color="black", linestyle=":", label=paper_label)
    axes.axhline(0.0, color="black", linewidth=0.6)
    axes.yaxis.set_major_formatter(PercentFormatter(1.0))
    axes.set_title(title)
    axes.set_xlabel("pinion radius r [m]")
    axes.set_ylabel("reduction 1 − J_CE(min CE) / J_CE(other)")
    axes.grid(True, alpha=0.3)


def sensitivity_figure(results: Any, sampled: Samples) -> Figure | None:
    """The two reductions against the pinion radius, per friction model, method and gene range.

    The paper's reductions are drawn from the comparison's (absent without a comparison).
    """
    study = getattr(results, "sensitivity", None)
    if study is None or not study.labels:
        return None
    comparison = getattr(results, "comparison", None)
    vs_tc = vs_height = None
    paper_label = ""
    if comparison is not None:
        vs_tc = comparison.paper_reduction_vs_torque_change
        vs_height = comparison.paper_reduction_vs_constant_height
        paper_label = (f"paper: {100 * vs_tc:g} % vs TC, {100 * vs_height:g} % vs "
                       f"{_paper_height(comparison)}")
    figure, panels = new_figure(2, width=12.0, height=5.6)
    _sensitivity_panel(panels[0], study, study.reduction_vs_torque_change, vs_tc,
                       "vs minimum TC", paper_label)
    _sensitivity_panel(panels[1], study, study.reduction_vs_constant_height, vs_height,
                       "vs best constant height", paper_label)
    handles, labels = panels[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncol=3, fontsize="small")
    figure.suptitle("Sensitivity of the reductions by min CE to the unpublished parameters")
    return figure


# ---------------------------------------------------------------- all of them


FIGURES: dict[str, Callable[[Any, Samples], Figure | None]] = {
    "convergence": convergence_figure,
    "torques": torques_figure,
    "paths": paths_figure,
    "zmp": zmp_figure,
    "energy_bars": energy_bars_figure,
    "sensitivity": sensitivity_figure,
}
"""File stem of each figure and the function drawing it (``None`` when its data is absent)."""

CONSISTENT_FIGURES = ("convergence", "torques", "paths", "zmp", "energy_bars")
"""The figures drawn again, as ``consistent_<stem>.png``, for a reproduction's consistent part."""


def make_figures(results: Any, folder: str | os.PathLike, *, samples: int = 2001) -> list[Path]:
    """Write the paper's figures (Figs. 6–11), the sensitivity plot, the leg's stick figures and
    the forces as PNG files.

    Parameters
    ----------
    results : compare.Reproduction or compare.Results
        Anything with ``robot``, ``step``, ``runs`` and optionally ``comparison``, ``crossval``,
        ``sensitivity``, ``consistent`` (absent or ``None`` parts skip the figures that need
        them).
    folder : path-like
        Output folder, created if needed.
    samples : int
        Samples of each trajectory from ``t = 0`` to ``T`` (at least 2).

    Returns
    -------
    list of Path
        The files written, in the order of :data:`FIGURES`: ``convergence.png``,
        ``torques.png``, ``paths.png``, ``zmp.png``, ``energy_bars.png``, ``sensitivity.png``;
        then, for a reproduction with a consistent part, ``consistent_convergence.png`` ...
        (:data:`CONSISTENT_FIGURES`); last those of :data:`WHOLE_FIGURES`, each with a row of
        panels per problem: ``gait.png`` (stick figures of the leg), ``forces.png`` (leg,
        friction and normal force).

    Raises
    ------
    ValueError
        ``folder`` cannot be created or written, or ``samples`` is not an integer >= 2.
    """
    samples = check_int("samples", samples, 2)
    target = writable_folder(folder)
    parts = [("", results, tuple(FIGURES))]
    if getattr(results, "consistent", None) is not None:
        parts.append(("consistent_", results.consistent, CONSISTENT_FIGURES))
    written = []

    def write(stem: str, figure: Figure | None) -> None:
        if figure is not None:
            path = target / f"{stem}.png"
            save(figure, path)
            written.append(path)

    for prefix, part, stems in parts:
        sampled = sample_runs(part, (*COST_LABELS, reference_name(part)), samples)
        for stem in stems:
            write(f"{prefix}{stem}", FIGURES[stem](part, sampled))
    for stem, draw in WHOLE_FIGURES.items():
        write(stem, draw(results, samples))
    return written
