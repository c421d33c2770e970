"""What every figure module shares: names, colours and units of the runs, the figure and the
PNG writer, the titles that say which problem a figure draws.

The figures themselves live in :mod:`compare.figures` (the paper's, Figs. 6–11, and the
sensitivity study), :mod:`compare.figures.gait` (the leg's stick figures and the forces),
:mod:`compare.figures.library` (the gait library) and :mod:`compare.figures.calibration`.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..atomic import atomic_write_bytes
from ..tables import METHODS, height_name

if TYPE_CHECKING:                     # for the type checker only (matplotlib.typing: 3.8 on)
    from matplotlib.typing import LegendLocType, LineStyleType

Samples = dict[tuple[str, str], dict[str, np.ndarray]]
"""Sampled trajectories by ``(method, run name)``."""

COST_LABELS = {"energy": "min CE", "torque_change": "min TC"}
"""Short names of the two optimized costs, as the paper writes them."""

COST_COLORS = {"energy": "tab:blue", "torque_change": "tab:orange"}
REFERENCE_COLOR = "tab:gray"
"""Colour of the constant-height reference trajectory."""

METHOD_LABELS = {"ga": "GA", "collocation": "collocation"}
METHOD_LINES: dict[str, LineStyleType] = {"ga": "-", "collocation": "--"}
METHOD_COLORS = {"ga": "tab:green", "collocation": "tab:purple"}
"""Colour of each method where the colour does not already encode the cost."""

COST_UNITS = {"energy": "N² m² s", "torque_change": "N² m²/s"}
"""Units of ``J_CE = ½ ∫ (τ² + τ_f²) dt`` and ``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt``."""

MM = 1e3
"""Metres to millimetres (positions and ZMP are drawn in mm, as in the paper)."""

DPI = 130

PAPER, CONSISTENT = "paper", "consistent"
"""The two problems a reproduction draws: the paper's and the physically consistent one."""


def cost_symbol(cost: str) -> str:
    """``"J_CE"`` or ``"J_TC"``."""
    return "J_CE" if cost == "energy" else "J_TC"


def run_label(name: str) -> str:
    """``energy -> "min CE"``, ``height_100mm -> "y = 100 mm"``, any other name as it is."""
    if name in COST_LABELS:
        return COST_LABELS[name]
    if name.startswith("height_"):
        return "y = " + name.removeprefix("height_").replace("mm", " mm")
    return name


def reference_name(results: Any) -> str:
    """The constant-height run at the lowest allowed height (the paper's 100 mm)."""
    return height_name(results.robot.height_min)


def runs_of(results: Any) -> dict[tuple[str, str], Any]:
    """The ``(method, name) -> run`` table of a results object (empty when absent)."""
    return getattr(results, "runs", None) or {}


def sample_runs(results: Any, names: tuple[str, ...], samples: int) -> Samples:
    """Samples (``samples`` of them, equally spaced) of the runs ``names`` of every method."""
    runs = runs_of(results)
    return {(method, name): runs[(method, name)].sample(samples)
            for method in METHODS for name in names if (method, name) in runs}


def problem_of(results: Any) -> str:
    """:data:`CONSISTENT` for the consistent part of a reproduction, else :data:`PAPER`.

    Told by the comparison's preset, else by the robot (a contact margin or a torque limit: the
    paper's problem has neither)."""
    comparison = getattr(results, "comparison", None)
    if comparison is not None:
        return CONSISTENT if getattr(comparison, "preset", PAPER) == CONSISTENT else PAPER
    robot = getattr(results, "robot", None)
    if robot is None:
        return PAPER
    limited = (getattr(robot, "contact_margin", 0.0) > 0
               or np.isfinite(getattr(robot, "ankle_torque_max", np.inf))
               or np.isfinite(getattr(robot, "prismatic_torque_max", np.inf)))
    return CONSISTENT if limited else PAPER


def consistent_text(results: Any) -> str:
    """What the consistent problem is, in a few words from its robot and runs: ``"friction on
    the joint's dl/dt, normal force ≥ 0.1 m g, |τ| ≤ 1 N m, |τ_f| ≤ 1.2 N m, ẏ(0) = ẏ(T)"``."""
    robot = results.robot
    parts = []
    friction = getattr(robot, "friction", "paper")
    parts.append({"joint": "friction on the joint's dl/dt", "none": "no friction"}.get(
        friction, "friction on ẏ cos θ"))
    if robot.contact_margin > 0:
        parts.append(f"normal force ≥ {robot.contact_margin:g} m g")
    if np.isfinite(robot.ankle_torque_max):
        parts.append(f"|τ| ≤ {robot.ankle_torque_max:g} N m")
    if np.isfinite(robot.prismatic_torque_max):
        parts.append(f"|τ_f| ≤ {robot.prismatic_torque_max:g} N m")
    if any(getattr(run, "periodic_vertical_velocity", False) for run in runs_of(results).values()):
        parts.append("ẏ(0) = ẏ(T)")
    return ", ".join(parts)


def problem_title(results: Any, paper_title: str, consistent_title: str, width: int = 100
                  ) -> str:
    """``paper_title`` for the paper's problem; for the consistent one ``"Consistent problem:
    <consistent_title>"`` and below it what that problem is (:func:`consistent_text`), in lines
    of at most ``width`` characters."""
    if problem_of(results) == PAPER:
        return paper_title
    return "\n".join([f"Consistent problem: {consistent_title}",
                      *textwrap.wrap(f"({consistent_text(results)})", width)])


def plot_pair(axes: Axes, sampled: Samples, name: str, x_key: str, y_key: str, *,
              color: str, x_scale: float = 1.0, y_scale: float = 1.0,
              mask: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None,
              styles: dict[str, dict[str, Any]] | None = None) -> bool:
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
    styles : dict, optional
        Extra line properties per method (e.g. markers), overriding the defaults.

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
        style = {"color": color, "linestyle": METHOD_LINES[method],
                 "label": f"{run_label(name)}, {METHOD_LABELS[method]}",
                 **(styles or {}).get(method, {})}
        axes.plot(samples[x_key] * x_scale, values, **style)
        drawn = True
    return drawn


def new_figure(columns: int = 1, width: float = 6.4, height: float = 4.4, rows: int = 1
               ) -> tuple[Figure, list[Axes]]:
    """A constrained-layout figure of ``rows × columns`` axes, listed row by row."""
    figure = Figure(figsize=(width, height), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False)
    return figure, [a for row in axes for a in row]


def finish(axes: Axes, title: str, x_label: str, y_label: str, legend: bool = True) -> None:
    """Title, axis labels, a light grid and (``legend``) a small legend."""
    axes.set_title(title)
    axes.set_xlabel(x_label)
    axes.set_ylabel(y_label)
    axes.grid(True, alpha=0.3)
    if legend:
        axes.legend(fontsize="small")


def figure_legend(figure: Figure, panels: list[Axes], ncol: int,
                  loc: LegendLocType = "outside lower center") -> None:
    """One legend outside the panels (below them by default), of every label of any panel
    once: it hides no curve."""
    handles: dict[str, Any] = {}
    for axes in panels:
        for handle, label in zip(*axes.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    figure.legend(handles.values(), handles.keys(), loc=loc, ncol=ncol, fontsize="small")


def save(figure: Figure, path: Path, dpi: float = DPI) -> None:
    """Render ``figure`` as PNG (``dpi`` dots per inch) in memory and write it whole (no
    partial PNG on failure).

    Raises
    ------
    ValueError
        The file cannot be written (naming its folder).
    """
    try:
        image = io.BytesIO()
        figure.savefig(image, format="png", dpi=dpi)
        atomic_write_bytes(path, image.getbuffer())
    except OSError as error:
        raise ValueError(f"folder = {str(path.parent)!r}: cannot write {path.name} ({error})"
                         ) from None


def intervals(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """The ``[start, end]`` times of each run of ``True`` in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def relative_luminance(rgba: Any) -> float:
    """WCAG relative luminance of a colour (0 black, 1 white)."""
    channels = np.asarray(rgba, dtype=float)[:3]
    linear = np.where(channels <= 0.04045, channels / 12.92, ((channels + 0.055) / 1.055) ** 2.4)
    return float(linear @ np.array([0.2126, 0.7152, 0.0722]))


def text_color_on(rgba: Any) -> str:
    """``"black"`` on a pale background, ``"white"`` on a dark one (the better contrast)."""
    # contrast with black (L + 0.05) / 0.05 against white 1.05 / (L + 0.05): equal at L = 0.179
    return "black" if relative_luminance(rgba) > 0.179 else "white"
