"""Figures of the paper's comparison (Capi et al. 2002, Figs. 6–11) and of the sensitivity study.

Every figure puts the collocation result beside the GA one where both exist (GA solid,
collocation dashed). The code reads only the attributes ``robot``, ``runs``, ``comparison``,
``crossval`` and ``sensitivity``, so it draws a :class:`compare.Reproduction` and a
:class:`compare.Results` read back from a file alike; a figure whose data is absent is skipped.

The figures are :class:`matplotlib.figure.Figure` objects drawn with the object API: no pyplot
state, no figure left open and the user's backend untouched (a notebook's stays as it was); the
PNG bytes are rendered in memory and written by :func:`compare.atomic.atomic_write_bytes`.

>>> import compare, compare.figures
>>> compare.figures.make_figures(compare.load("results.h5"), "figures")   # doctest: +SKIP
[PosixPath('figures/convergence.png'), PosixPath('figures/torques.png'), ...]
"""

from __future__ import annotations

import io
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

from .atomic import atomic_write_bytes, writable_folder
from .crossval import CONTACT_FRACTION
from .reproduction import BASELINE_TEXT, METHODS, height_name

Samples = dict[tuple[str, str], dict[str, np.ndarray]]
"""Sampled trajectories by ``(method, run name)``."""

COST_LABELS = {"energy": "min CE", "torque_change": "min TC"}
"""Short names of the two optimized costs, as the paper writes them."""

COST_COLORS = {"energy": "tab:blue", "torque_change": "tab:orange"}
REFERENCE_COLOR = "tab:gray"
"""Colour of the constant-height reference trajectory."""

METHOD_LABELS = {"ga": "GA", "collocation": "collocation"}
METHOD_LINES = {"ga": "-", "collocation": "--"}
METHOD_COLORS = {"ga": "tab:green", "collocation": "tab:purple"}
"""Colour of each method where the colour does not already encode the cost."""

COST_UNITS = {"energy": "N² m² s", "torque_change": "N² m²/s"}
"""Units of ``J_CE = ½ ∫ (τ² + τ_f²) dt`` and ``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt``."""

MM = 1e3
"""Metres to millimetres (positions and ZMP are drawn in mm, as in the paper)."""

DPI = 130


# ---------------------------------------------------------------- shared helpers


def _cost_symbol(cost: str) -> str:
    return "J_CE" if cost == "energy" else "J_TC"


def _run_label(name: str) -> str:
    """``energy -> "min CE"``, ``height_100mm -> "y = 100 mm"``."""
    if name in COST_LABELS:
        return COST_LABELS[name]
    return "y = " + name.removeprefix("height_").replace("mm", " mm")


def _reference_name(results: Any) -> str:
    """The constant-height run at the lowest allowed height (the paper's 100 mm)."""
    return height_name(results.robot.height_min)


def _sample_runs(results: Any, names: tuple[str, ...], samples: int) -> Samples:
    """Dense samples of the runs ``names`` of every method that has them."""
    runs = getattr(results, "runs", None) or {}
    return {(method, name): runs[(method, name)].sample(samples)
            for method in METHODS for name in names if (method, name) in runs}


def _plot_pair(axes: Axes, sampled: Samples, name: str, x_key: str, y_key: str, *,
               color: str, x_scale: float = 1.0, y_scale: float = 1.0,
               mask: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None) -> bool:
    """Draw run ``name`` by the GA (solid) and by collocation (dashed), as far as they exist.

    Parameters
    ----------
    axes : Axes
    sampled : Samples
        Sampled trajectories.
    name : str
        Run name, e.g. ``"energy"``.
    x_key, y_key : str
        Sample fields of the two axes.
    color : str
        Line colour of both methods.
    x_scale, y_scale : float
        Factors applied to the fields (e.g. :data:`MM`).
    mask : callable, optional
        ``samples -> bool array``; masked samples are not drawn (gaps in the line).

    Returns
    -------
    bool
        Whether anything was drawn.
    """
    drawn = False
    for method in METHODS:
        samples = sampled.get((method, name))
        if samples is None:
            continue
        values = samples[y_key] * y_scale
        if mask is not None:
            values = np.where(mask(samples), np.nan, values)
        axes.plot(samples[x_key] * x_scale, values, color=color, linestyle=METHOD_LINES[method],
                  label=f"{_run_label(name)}, {METHOD_LABELS[method]}")
        drawn = True
    return drawn


def _new_figure(columns: int = 1, width: float = 6.4, height: float = 4.4
                ) -> tuple[Figure, list[Axes]]:
    figure = Figure(figsize=(width, height), layout="constrained")
    axes = figure.subplots(1, columns, squeeze=False)
    return figure, list(axes[0])


def _finish(axes: Axes, title: str, x_label: str, y_label: str) -> None:
    axes.set_title(title)
    axes.set_xlabel(x_label)
    axes.set_ylabel(y_label)
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small")


# ---------------------------------------------------------------- Figs. 6–7: convergence


def _convergence_panel(axes: Axes, results: Any, cost: str) -> bool:
    runs = getattr(results, "runs", None) or {}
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
    _finish(axes, f"{COST_LABELS[cost]} (paper Fig. {figure_number})", "generation",
            f"{_cost_symbol(cost)} [{COST_UNITS[cost]}] (GA: penalty included)")
    return True


def convergence_figure(results: Any, sampled: Samples) -> Figure | None:
    """GA best and mean cost per generation for min CE and min TC (paper Figs. 6–7).

    The collocation optimum of the same cost is a dashed line, the gradient refinement of the
    GA's polynomial (cross-validation, when present) a dotted one.
    """
    costs = [c for c in COST_LABELS if ("ga", c) in (getattr(results, "runs", None) or {})]
    if not costs:
        return None
    figure, panels = _new_figure(len(costs), width=5.6 * len(costs))
    for axes, cost in zip(panels, costs):
        _convergence_panel(axes, results, cost)
    figure.suptitle("GA convergence")
    return figure


# ---------------------------------------------------------------- Fig. 8: torques


def torques_figure(results: Any, sampled: Samples) -> Figure | None:
    """Ankle torque and prismatic (motor) torque against time for min CE and min TC (Fig. 8)."""
    keys = {"ankle_torque": "ankle torque τ",
            "prismatic_torque": "prismatic joint torque τ_f = f r"}
    figure, panels = _new_figure(2, width=11.5)
    drawn = [_plot_pair(axes, sampled, cost, "t", key, color=COST_COLORS[cost])
             for axes, key in zip(panels, keys) for cost in COST_LABELS]
    if not any(drawn):
        return None
    for axes, title in zip(panels, keys.values()):
        axes.axhline(0.0, color="black", linewidth=0.6)
        _finish(axes, title, "time t [s]", "torque [N m]")
    figure.suptitle("Torques (paper Fig. 8); GA solid, collocation dashed")
    return figure


# ---------------------------------------------------------------- Fig. 9: paths


def paths_figure(results: Any, sampled: Samples) -> Figure | None:
    """The point mass's path ``y`` against ``x`` for min CE, min TC and y = 100 mm (Fig. 9)."""
    figure, (axes,) = _new_figure(width=7.0, height=5.0)
    drawn = False
    for cost in COST_LABELS:
        drawn |= _plot_pair(axes, sampled, cost, "x", "y", color=COST_COLORS[cost],
                            x_scale=MM, y_scale=MM)
    if not drawn:
        return None
    _plot_pair(axes, sampled, _reference_name(results), "x", "y", color=REFERENCE_COLOR,
               x_scale=MM, y_scale=MM)
    _leg_reach(axes, results)
    _finish(axes, "Point-mass path (paper Fig. 9; axes not to scale)", "horizontal position x [mm]",
            "vertical position y [mm]")
    axes.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5))
    return figure


def _leg_reach(axes: Axes, results: Any) -> None:
    """The leg-length limit ``x² + y² = l_max²`` over the step, as a broad light band."""
    x = np.linspace(-0.5, 0.5, 201) * results.step.length
    y = np.sqrt(results.robot.leg_length_max ** 2 - x ** 2)
    axes.plot(x * MM, y * MM, color=REFERENCE_COLOR, alpha=0.35, linewidth=5.0, zorder=1,
              label=f"leg length limit l_max = {results.robot.leg_length_max * MM:g} mm")


# ---------------------------------------------------------------- Fig. 10: ZMP


def _no_contact(samples: dict[str, np.ndarray], gravity: float) -> np.ndarray:
    """Where the normal force nearly vanishes, ``ÿ + g < 0.01 g``: the ZMP is undefined there."""
    return samples["ydd"] + gravity < CONTACT_FRACTION * gravity


def _intervals(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """The ``[start, end]`` times of each run of ``True`` in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def _shade_ballistic(axes: Axes, sampled: Samples, name: str, gravity: float) -> None:
    for method in METHODS:
        samples = sampled.get((method, name))
        if samples is None:
            continue
        phases = _intervals(samples["t"], _no_contact(samples, gravity))
        for i, (start, end) in enumerate(phases):
            axes.axvspan(start, end, color=METHOD_COLORS[method], alpha=0.15, linewidth=0,
                         label=(f"ballistic phase, {METHOD_LABELS[method]}: ÿ + g < "
                                f"{CONTACT_FRACTION:g} g, ZMP undefined") if i == 0 else None)


def zmp_figure(results: Any, sampled: Samples) -> Figure | None:
    """ZMP against time for min CE with the sole limits ``±zmp_limit`` (paper Fig. 10)."""
    gravity, limit = results.robot.gravity, results.robot.zmp_limit
    figure, (axes,) = _new_figure(width=7.5, height=4.6)
    if not _plot_pair(axes, sampled, "energy", "t", "zmp", color=COST_COLORS["energy"],
                      y_scale=MM, mask=lambda s: _no_contact(s, gravity)):
        return None
    _shade_ballistic(axes, sampled, "energy", gravity)
    for sign in (1.0, -1.0):
        axes.axhline(sign * limit * MM, color="black", linestyle=":",
                     label=f"sole edges ±{limit * MM:g} mm" if sign > 0 else None)
    axes.set_ylim(-1.25 * limit * MM, 1.25 * limit * MM)
    _finish(axes, "Zero moment point of min CE (paper Fig. 10)", "time t [s]",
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
                     f"({_run_label(r.best_height)})")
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
    axes.bar_label(bars, fmt="%.3f", fontsize="x-small", padding=1)


def energy_bars_figure(results: Any, sampled: Samples) -> Figure | None:
    """``J_CE`` of every trajectory, GA and collocation side by side (paper Fig. 11); with a
    cross-validation of min CE, its gradient refinement of the GA's polynomial as a black bar
    over the GA's min-CE bar, and with :attr:`Reproduction.refined` every refined GA row."""
    comparison = getattr(results, "comparison", None)
    if comparison is None:
        return None
    figure, (axes,) = _new_figure(width=9.0, height=5.2)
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
            label = None
    if marks and not all(success for _, _, success in marks):
        axes.plot([], [], color="black", linestyle=":", label="dotted: refinement failed")
    axes.set_xticks(np.arange(len(comparison.names)),
                    [_run_label(n) for n in comparison.names], rotation=20)
    axes.set_ylim(0, 1.45 * max(float(np.max(comparison.energy[m])) for m in METHODS))
    axes.text(0.01, 0.98, _reduction_text(comparison, refined), transform=axes.transAxes,
              va="top",
              ha="left", family="monospace", fontsize="small",
              bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9})
    problem = ("" if getattr(comparison, "preset", "paper") == "paper"
               else ", the physically consistent problem")
    _finish(axes, f"Consumed energy of each trajectory (paper Fig. 11){problem}", "trajectory",
            f"J_CE [{COST_UNITS['energy']}]")
    axes.legend(fontsize="small", loc="upper right")
    return figure


# ---------------------------------------------------------------- sensitivity


def _paper_height(comparison: Any) -> str:
    """The paper's cheapest constant height, ``"y = 100 mm"``."""
    return _run_label(height_name(comparison.paper_best_height))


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
    figure, panels = _new_figure(2, width=12.0, height=5.6)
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


def _save(figure: Figure, path: Path) -> None:
    try:
        image = io.BytesIO()  # drawn in memory, then written whole: no partial PNG on failure
        figure.savefig(image, format="png", dpi=DPI)
        atomic_write_bytes(path, image.getbuffer())
    except OSError as error:
        raise ValueError(f"folder = {str(path.parent)!r}: cannot write {path.name} ({error})"
                         ) from None


def make_figures(results: Any, folder: str | os.PathLike, *, samples: int = 2001) -> list[Path]:
    """Write the paper's figures (Figs. 6–11) and the sensitivity plot as PNG files.

    Parameters
    ----------
    results : compare.Reproduction or compare.Results
        Anything with ``robot``, ``step``, ``runs`` and optionally ``comparison``, ``crossval``,
        ``sensitivity`` (absent or ``None`` parts skip the figures that need them).
    folder : path-like
        Output folder, created if needed.
    samples : int
        Samples of each trajectory from ``t = 0`` to ``T`` (at least 2).

    Returns
    -------
    list of Path
        The files written, in the order of :data:`FIGURES`: ``convergence.png``,
        ``torques.png``, ``paths.png``, ``zmp.png``, ``energy_bars.png``, ``sensitivity.png``;
        then, for a reproduction with a consistent part, ``consistent_torques.png`` ...
        (:data:`CONSISTENT_FIGURES`).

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
    for prefix, part, stems in parts:
        names = (*COST_LABELS, _reference_name(part))
        sampled = _sample_runs(part, names, samples)
        for stem in stems:
            figure = FIGURES[stem](part, sampled)
            if figure is None:
                continue
            path = target / f"{prefix}{stem}.png"
            _save(figure, path)
            written.append(path)
    return written


# ---------------------------------------------------------------- the gait library


def _library_axes(axes: Axes, library: Any, values: np.ndarray, label: str, cmap: str,
                  contours: bool = True) -> None:
    """A heat map of ``values`` (shape ``(nL, nT)``, NaN not drawn) over T (x) and L (y)."""
    durations, lengths = library.durations, library.lengths
    mesh = axes.pcolormesh(durations, lengths * MM, values, shading="nearest", cmap=cmap)
    axes.figure.colorbar(mesh, ax=axes, label=label)
    finite = np.isfinite(values)
    if contours and finite.sum() >= 4 and np.ptp(values[finite]) > 0:
        lines = axes.contour(durations, lengths * MM, np.ma.masked_invalid(values), levels=6,
                             colors="k", linewidths=0.7)
        axes.clabel(lines, fontsize="x-small", fmt="%.3g")
    axes.set_xlabel("step time T [s]")
    axes.set_ylabel("step length L [mm]")


def library_energy_figure(library: Any) -> Figure:
    """``J_CE`` over ``(L, T)`` for each cost of a library: heat maps with contours."""
    figure, panels = _new_figure(len(library.sweeps), width=5.2 * len(library.sweeps))
    for axes, (cost, sweep) in zip(panels, library.sweeps.items()):
        _library_axes(axes, library, sweep.metric("energy"), f"J_CE [{COST_UNITS['energy']}]",
                      "viridis")
        axes.set_title(f"J_CE of the {COST_LABELS[cost]} optima")
    return figure


def library_height_figure(library: Any) -> Figure:
    """The optimal height range ``max y − min y`` over ``(L, T)``, per cost, with the lowest
    height as contours."""
    figure, panels = _new_figure(len(library.sweeps), width=5.2 * len(library.sweeps))
    for axes, (cost, sweep) in zip(panels, library.sweeps.items()):
        spread = (sweep.metric("height_max") - sweep.metric("height_min")) * MM
        _library_axes(axes, library, spread, "height range max y − min y [mm]", "magma",
                      contours=False)
        low = sweep.metric("height_min") * MM
        finite = np.isfinite(low)
        if finite.sum() >= 4 and np.ptp(low[finite]) > 0:
            lines = axes.contour(library.durations, library.lengths * MM,
                                 np.ma.masked_invalid(low), levels=5, colors="w", linewidths=0.7)
            axes.clabel(lines, fontsize="x-small", fmt="min y %.0f mm")
        axes.set_title(f"height range of the {COST_LABELS[cost]} optima")
    return figure


def library_failures_figure(library: Any) -> Figure:
    """Where each cost's sweep failed (red), solved (green) or has not yet solved (grey)."""
    from matplotlib.colors import ListedColormap

    figure, panels = _new_figure(len(library.sweeps), width=5.2 * len(library.sweeps))
    codes = {"solved": 0.0, "failed": 1.0, "": 2.0}
    for axes, (cost, sweep) in zip(panels, library.sweeps.items()):
        status = sweep.status()
        values = np.vectorize(codes.get)(status).astype(float)
        axes.pcolormesh(library.durations, library.lengths * MM, values, shading="nearest",
                        cmap=ListedColormap(["tab:green", "tab:red", "lightgray"]), vmin=-0.5,
                        vmax=2.5, edgecolors="w", linewidth=0.5)
        counts = library.counts()[cost]
        axes.set_title(f"{COST_LABELS[cost]}: {counts['solved']} solved, {counts['failed']} "
                       f"failed (red), {counts['missing']} not yet")
        axes.set_xlabel("step time T [s]")
        axes.set_ylabel("step length L [mm]")
    return figure


LIBRARY_FIGURES: dict[str, Callable[[Any], Figure]] = {
    "library_energy": library_energy_figure, "library_height": library_height_figure,
    "library_failures": library_failures_figure}
"""File stem of each figure of a gait library and the function drawing it."""


def library_figures(library: Any, folder: str | os.PathLike) -> list[Path]:
    """Write the figures of a :class:`compare.library.Library` as PNG files.

    Returns
    -------
    list of Path
        ``library_energy.png`` (J_CE heat maps with contours), ``library_height.png`` (the
        optimal height range), ``library_failures.png`` (where each cost failed).

    Raises
    ------
    ValueError
        ``folder`` cannot be created or written.
    """
    target = writable_folder(folder)
    written = []
    for stem, draw in LIBRARY_FIGURES.items():
        path = target / f"{stem}.png"
        _save(draw(library), path)
        written.append(path)
    return written
