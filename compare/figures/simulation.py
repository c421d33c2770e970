"""The figure of ``biped simulate --figure PATH``: tracking error and ZMP of closed-loop runs.

One column per problem (the paper's, and the physically consistent one when the results file
has it), two rows: the tracking error ``|(x, y) − (x_ref, y_ref)|`` [mm] and the ZMP ``ξ`` [mm]
against the sole ``±zmp_limit``, over the step's time [s]. The colour names the run, the line
style the method. The ZMP axis is linear inside the sole and logarithmic beyond it (``symlog``),
so a ZMP a few millimetres outside and one metres outside (the paper's law near ``N → 0``) are
both readable. Built with Matplotlib's object API (no pyplot state) and written as a PNG,
atomically (:func:`compare.figures.common.save`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FixedLocator, FuncFormatter

from ocp.simulation import Simulation

from .common import METHOD_LABELS, METHOD_LINES, MM, run_label, save

DPI = 120


@dataclass(frozen=True)
class SimulatedProblem:
    """The simulated runs of one problem, as one column of the figure.

    Attributes
    ----------
    title : str
        Which problem, e.g. ``"the paper's problem (runs/)"``.
    simulations : sequence of ((method, name), Simulation)
        The runs in the order of the table.
    """

    title: str
    simulations: Sequence[tuple[tuple[str, str], Simulation]]


COLORS_10 = [f"C{k}" for k in range(10)]
COLORS_20 = [colormaps["tab20"](k) for k in range(20)]


def _zmp_scale(axes, sole: float, zmps: list[np.ndarray]) -> None:
    """Linear inside the sole ``±sole`` [mm], logarithmic beyond it, ticks in plain mm; the axis
    spans the sole and every finite ZMP of ``zmps`` [mm]."""
    values = np.concatenate([z[np.isfinite(z)] for z in zmps] + [np.zeros(1)])
    low, high = max(-float(values.min()), sole), max(float(values.max()), sole)
    ticks = [-sole, -sole / 2, 0.0, sole / 2, sole]
    decade = 10.0 ** np.ceil(np.log10(1.5 * sole))
    while decade <= 10 * max(low, high):
        ticks += [-decade, decade]
        decade *= 10
    axes.set_yscale("symlog", linthresh=sole, linscale=1.5)
    axes.set_ylim(-1.25 * low, 1.25 * high)          # the sole's edges always in sight
    axes.yaxis.set_major_locator(FixedLocator(sorted(ticks)))
    axes.yaxis.set_minor_locator(FixedLocator([]))
    axes.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))


def _law(problems: Sequence[SimulatedProblem]) -> str:
    laws = {simulation.feed_forward for problem in problems for _, simulation in problem.simulations}
    if laws == {True}:
        return "with feed-forward (--feed-forward)"
    if laws == {False}:
        return "the paper's law (eqs. 8-9, no feed-forward)"
    return "paper's law and feed-forward"


def simulation_figure(problems: Sequence[SimulatedProblem]) -> Figure:
    """Tracking error and ZMP against the sole over time, one column per problem.

    Parameters
    ----------
    problems : sequence of SimulatedProblem
        At least one, each with at least one simulation.

    Returns
    -------
    matplotlib.figure.Figure
    """
    problems = [problem for problem in problems if problem.simulations]
    if not problems:
        raise ValueError("simulation_figure needs at least one simulated run")
    names = sorted({key[1] for problem in problems for key, _ in problem.simulations},
                   key=lambda name: (not name.startswith(("energy", "torque")), name))
    palette = COLORS_10 if len(names) <= len(COLORS_10) else COLORS_20
    colors = {name: palette[k % len(palette)] for k, name in enumerate(names)}
    law = _law(problems)

    figure = Figure(figsize=(6.4 * len(problems) + 0.6, 9.6), dpi=DPI, layout="constrained")
    figure.suptitle(f"Closed-loop tracking by the ZMP controller, {law}")
    grid = figure.subplots(2, len(problems), squeeze=False, sharex="col")
    for column, problem in enumerate(problems):
        error_axes, zmp_axes = grid[0, column], grid[1, column]
        limits = sorted({simulation.robot.zmp_limit for _, simulation in problem.simulations})
        for (method, name), simulation in problem.simulations:
            style = {"color": colors[name], "linestyle": METHOD_LINES.get(method, ":"),
                     "linewidth": 1.2}
            error_axes.plot(simulation.t, MM * simulation.tracking_error, **style)
            zmp_axes.plot(simulation.t, MM * simulation.zmp, **style)
        for limit in limits:
            zmp_axes.axhspan(-MM * limit, MM * limit, color="tab:green", alpha=0.08, linewidth=0)
            for sign in (-1, 1):
                zmp_axes.axhline(sign * MM * limit, color="black", linestyle=":", linewidth=1.0)
        _zmp_scale(zmp_axes, MM * limits[0], [MM * s.zmp for _, s in problem.simulations])
        error_axes.set_title(f"{problem.title}: tracking error", fontsize="medium")
        zmp_axes.set_title(f"{problem.title}: ZMP against the sole "
                           f"(±{MM * limits[0]:g} mm)", fontsize="medium")
        error_axes.set_ylabel("|(x, y) − (x_ref, y_ref)| [mm]")
        zmp_axes.set_ylabel("ZMP ξ [mm] (symlog beyond the sole)")
        zmp_axes.set_xlabel("time t [s]")
        for axes in (error_axes, zmp_axes):
            axes.grid(True, alpha=0.3)

        shown = [name for name in names if any(key[1] == name for key, _ in problem.simulations)]
        methods = [m for m in METHOD_LINES if any(key[0] == m for key, _ in problem.simulations)]
        handles = [Line2D([], [], color=colors[name], label=run_label(name)) for name in shown]
        handles += [Line2D([], [], color="black", linestyle=METHOD_LINES[m], label=METHOD_LABELS[m])
                    for m in methods]
        handles.append(Line2D([], [], color="black", linestyle=":", label="sole edge ±zmp_limit"))
        handles.append(Line2D([], [], linestyle="none", label="gaps: foot unloaded, no ZMP"))
        zmp_axes.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12),
                        ncol=4, fontsize="small", frameon=False)
    return figure


def write_simulation_figure(path: str | Path, problems: Sequence[SimulatedProblem]) -> Path:
    """Render :func:`simulation_figure` as a PNG and write it to ``path`` atomically."""
    save(simulation_figure(problems), Path(path), dpi=DPI)
    return Path(path)


__all__ = ["SimulatedProblem", "simulation_figure", "write_simulation_figure"]
