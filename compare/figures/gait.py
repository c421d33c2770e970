"""The walk as a roboticist reads it: stick figures of the leg, and the forces on the joint and
the ground.

``gait.png``: the leg over the step at equal time spacing (:data:`SNAPSHOTS` snapshots), a line
from the ankle at the stance foot's origin ``(0, 0)`` to the hip (the point mass) at ``(x, y)``,
the hip a dot, for min CE, min TC and the best constant height; ``forces.png``: the leg force
along the joint ``f = τ_f / r``, the Coulomb friction ``f_f`` against ``±F_c`` with the phases
where the joint rests shaded, and the normal force ``m (ÿ + g)`` against its margin
``δ m g``, over time. Both have a row of panels per problem: the paper's, and the physically
consistent one when the results hold it.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from ocp.model import STATE, for_robot

from .common import (COST_COLORS, COST_LABELS, METHOD_LABELS, METHOD_LINES, MM,
                             PAPER, figure_legend, finish, intervals, new_figure, problem_of,
                             run_label, runs_of)
from ..tables import METHODS

SNAPSHOTS = 9
"""Stick figures per step in ``gait.png``, at equal time spacing from ``t = 0`` to ``T``."""

GAIT_CMAP = "viridis"
REST_SPEED_FACTOR = 2.0
"""The joint counts as resting where its friction velocity is below this many times the
friction smoothing ``ε`` (``tanh`` then gives less than 96 % of ``F_c``)."""


def problems(results: Any) -> list[tuple[str, Any]]:
    """``(row title, part)`` of each problem the results hold runs of: the paper's, then the
    consistent one (``results.consistent``) when present."""
    parts = [results, getattr(results, "consistent", None)]
    return [("consistent problem" if problem_of(part) != PAPER else "paper's problem", part)
            for part in parts if part is not None and runs_of(part)]


def best_height(part: Any, method: str) -> str | None:
    """The constant-height run of least ``J_CE`` of ``method``: the comparison's choice when
    there is one, else the cheapest stored height run (``None``: no height run)."""
    comparison = getattr(part, "comparison", None)
    if comparison is not None and method in comparison.reductions:
        return comparison.reductions[method].best_height
    heights = {name: run.energy for (m, name), run in runs_of(part).items()
               if m == method and name.startswith("height_")}
    return min(heights, key=heights.__getitem__) if heights else None


def _preferred(part: Any, name: str | Callable[[str], str | None]) -> tuple[str, str] | None:
    """``(method, name)`` of the run drawn for ``name``: collocation's (the optimum of the
    transcription) where it exists, else the GA's."""
    runs = runs_of(part)
    for method in reversed(METHODS):            # collocation first
        key = name(method) if callable(name) else name
        if key is not None and (method, key) in runs:
            return method, key
    return None


# ---------------------------------------------------------------- gait.png


def _stick_panel(axes: Axes, part: Any, method: str, name: str, norm: Normalize,
                 title: str) -> None:
    """The leg at :data:`SNAPSHOTS` times, the hip's path and the sole."""
    run, robot = runs_of(part)[(method, name)], part.robot
    path = run.sample(201)
    axes.plot(path["x"] * MM, path["y"] * MM, color="0.6", linewidth=0.8, zorder=1,
              label="hip path")
    sticks, colors = run.sample(SNAPSHOTS), ScalarMappable(norm, GAIT_CMAP)
    for t, x, y in zip(sticks["t"], sticks["x"], sticks["y"]):
        color = colors.to_rgba(t)
        axes.plot([0.0, x * MM], [0.0, y * MM], color=color, linewidth=1.6, zorder=2)
        axes.plot([x * MM], [y * MM], "o", color=color, markersize=6, zorder=3,
                  markeredgecolor="black", markeredgewidth=0.5)
    axes.plot([-robot.zmp_limit * MM, robot.zmp_limit * MM], [0.0, 0.0], color="black",
              linewidth=4.0, solid_capstyle="butt", zorder=2, label="sole")
    axes.plot([0.0], [0.0], "^", color="black", markersize=6, zorder=3, label="ankle (0, 0)")
    axes.axhline(0.0, color="0.3", linewidth=0.6, zorder=0)
    reach = robot.leg_length_max * MM
    half = max(0.3 * reach, part.step.length / 2 * MM + 0.1 * reach)
    axes.set_xlim(-half, half)
    axes.set_ylim(-0.05 * reach, 1.06 * reach)
    axes.set_aspect("equal")
    what = run_label(name) if name in COST_LABELS else f"best constant height {run_label(name)}"
    finish(axes, f"{title}, {METHOD_LABELS[method]}\n{what}", "horizontal position x [mm]",
           "vertical position y [mm]", legend=False)
    axes.title.set_fontsize("medium")


def gait_figure(results: Any, samples: int = 2001) -> Figure | None:
    """Stick figures of the leg over the step (see the module's docstring); ``None`` without
    runs. ``samples`` is not used: the snapshots are :data:`SNAPSHOTS`."""
    rows = [(title, part, [key for key in (_preferred(part, "energy"),
                                           _preferred(part, "torque_change"),
                                           _preferred(part, partial(best_height, part)))
                           if key is not None])
            for title, part in problems(results)]
    rows = [row for row in rows if row[2]]
    if not rows:
        return None
    columns = max(len(keys) for _, _, keys in rows)
    figure, panels = new_figure(columns, width=3.0 * columns + 1.4, height=4.4 * len(rows) + 0.6,
                                rows=len(rows))
    norm = Normalize(0.0, max(part.step.duration for _, part, _ in rows))
    for r, (title, part, keys) in enumerate(rows):
        row = panels[r * columns:(r + 1) * columns]
        for axes, (method, name) in zip(row, keys):
            _stick_panel(axes, part, method, name, norm, title)
        for axes in row[len(keys):]:
            axes.set_visible(False)
    figure.colorbar(ScalarMappable(norm, GAIT_CMAP), ax=panels, label="time t [s]",
                    shrink=0.8)
    figure_legend(figure, panels[:1], ncol=3)
    figure.suptitle(f"The leg (ankle to hip) at {SNAPSHOTS} equally spaced times of the step")
    return figure


# ---------------------------------------------------------------- forces.png


def forces(run: Any, robot: Any, samples: int) -> dict[str, np.ndarray]:
    """``t`` [s], the leg force along the joint ``leg`` [N] (``f = τ_f / r``), the friction
    ``friction`` [N], its velocity ``velocity`` [m/s] and the normal force ``normal`` [N] of a
    run, with the friction sign its samples use (a collocation run's own with exact friction)."""
    sampled = run.sample(samples)
    state = np.vstack([sampled[name] for name in STATE])
    sign_at = getattr(run, "friction_sign_at", None)
    sign = sign_at(sampled["t"]) if sign_at is not None else None
    values = for_robot(robot).evaluate(state, None, robot, sign)
    return {"t": sampled["t"], "leg": values["prismatic_force"],
            "friction": values["friction_force"], "velocity": values["friction_velocity"],
            "normal": robot.mass * (sampled["ydd"] + robot.gravity)}


REST_STRIPS = {"energy": (0.93, 1.0), "torque_change": (0.86, 0.93)}
"""Where (axes fraction, bottom to top) the friction panel marks each cost's rest phases: a
strip above the ``+F_c`` line, so that the marks cover no curve."""


def _rest_strips(axes: Axes, values: dict[str, np.ndarray], robot: Any, cost: str,
                 method: str) -> None:
    """Mark where the friction velocity ``v`` of one run (:func:`forces`) nearly vanishes."""
    threshold = REST_SPEED_FACTOR * robot.friction_smoothing
    low, high = REST_STRIPS[cost]
    for i, (start, end) in enumerate(intervals(values["t"],
                                               np.abs(values["velocity"]) < threshold)):
        axes.axvspan(start, max(end, start + 1e-3 * values["t"][-1]), low, high,
                     color=COST_COLORS[cost], alpha=0.45, linewidth=0,
                     label=(f"strip: at rest, friction velocity |v| < {threshold * MM:g} mm/s "
                            f"({COST_LABELS[cost]}, {METHOD_LABELS[method]}); sliding elsewhere"
                            if i == 0 else None))


def _force_panels(panels: list[Axes], title: str, part: Any, samples: int) -> None:
    """One problem's row: the three forces of min CE and min TC, with their bounds; the rest
    phases of each cost's collocation run (else its GA run) as strips."""
    runs, robot = runs_of(part), part.robot
    leg, friction, normal = panels
    for cost in COST_LABELS:
        drawn = {}
        for method in METHODS:
            if (method, cost) not in runs:
                continue
            drawn[method] = values = forces(runs[(method, cost)], robot, samples)
            style: dict[str, Any] = {"color": COST_COLORS[cost], "linestyle": METHOD_LINES[method],
                     "label": f"{COST_LABELS[cost]}, {METHOD_LABELS[method]}"}
            for axes, key in zip(panels, ("leg", "friction", "normal")):
                axes.plot(values["t"], values[key], **style)
        if drawn and robot.friction != "none":
            method = "collocation" if "collocation" in drawn else "ga"
            _rest_strips(friction, drawn[method], robot, cost, method)
    leg.axhline(0.0, color="black", linewidth=0.6)
    finish(leg, f"{title}: leg force along the joint f = τ_f / r", "time t [s]",
           "force f [N]", legend=False)
    level = robot.friction_force
    for sign in (1.0, -1.0):
        friction.axhline(sign * level, color="black", linestyle="--", linewidth=1.0,
                         label=f"Coulomb level ±F_c = ±{level:g} N" if sign > 0 else None)
    friction.set_ylim(-1.45 * level, 1.45 * level)
    finish(friction, f"{title}: joint friction f_f", "time t [s]", "friction force [N]",
           legend=False)
    weight = robot.mass * robot.gravity
    margin = robot.contact_margin * weight
    normal.axhline(margin, color="black", linestyle="--", linewidth=1.0,
                   label=f"normal-force margin δ m g = {margin:.3g} N (δ = "
                         f"{robot.contact_margin:g}, {title})")
    normal.axhline(weight, color="0.5", linestyle=":", linewidth=1.0,
                   label=f"weight m g = {weight:.3g} N")
    finish(normal, f"{title}: normal force m (ÿ + g)", "time t [s]", "normal force [N]",
           legend=False)


def forces_figure(results: Any, samples: int = 2001) -> Figure | None:
    """The leg, friction and normal forces over time (see the module's docstring), GA solid,
    collocation dashed; ``None`` without a min-CE or min-TC run."""
    rows = [(title, part) for title, part in problems(results)
            if any((m, c) in runs_of(part) for m in METHODS for c in COST_LABELS)]
    if not rows:
        return None
    figure, panels = new_figure(3, width=15.0, height=3.8 * len(rows) + 1.0, rows=len(rows))
    for r, (title, part) in enumerate(rows):
        _force_panels(panels[3 * r:3 * r + 3], title, part, samples)
    figure_legend(figure, panels, ncol=3)
    figure.suptitle("Forces over the step; GA solid, collocation dashed")
    return figure


WHOLE_FIGURES: dict[str, Callable[[Any, int], Figure | None]] = {
    "gait": gait_figure, "forces": forces_figure}
"""Figures of both problems of a reproduction at once: file stem and drawing function
``(results, samples)`` (``None`` when the data is absent)."""
