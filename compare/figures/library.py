"""Figures of a gait library (:class:`compare.library.Library`): heat maps over ``(L, T)``.

``library_energy.png``: each cost's own optimum value (``J_CE`` of the min-CE sweep, ``J_TC``
of the min-TC sweep, the numbers ``biped show`` prints) with contours; ``library_height.png``:
the height range of the optima with the lowest height as contours; ``library_failures.png``:
where each sweep solved, failed or has not yet solved, with a legend. Contour labels take the
text colour that reads on the cell under them (dark on pale cells, white on dark ones).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import QuadMesh
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.text import Text
from matplotlib.ticker import LogLocator

from ..atomic import writable_folder
from .common import (COST_LABELS, COST_UNITS, MM, cost_symbol, new_figure, save,
                              text_color_on)

LOG_SPAN = 100.0
"""A map whose largest value exceeds its smallest positive one this many times is coloured on
a log scale (``J_TC`` spans decades over the grid)."""


def readable_labels(texts: Iterable[Text], mesh: QuadMesh, library: Any,
                    values: np.ndarray) -> None:
    """Give each label the text colour that reads on the heat-map cell under it.

    ``values`` (shape ``(nL, nT)``) are the cells' values as drawn by ``mesh``; a label over a
    cell not drawn (NaN: the white background) is black.
    """
    durations, lengths = np.asarray(library.durations), np.asarray(library.lengths) * MM
    for text in texts:
        x, y = text.get_position()
        value = values[int(np.argmin(np.abs(lengths - y))), int(np.argmin(np.abs(durations - x)))]
        background = (1.0, 1.0, 1.0) if not np.isfinite(value) else mesh.cmap(mesh.norm(value))
        text.set_color(text_color_on(background))


def _norm(values: np.ndarray) -> LogNorm | None:
    positive = values[np.isfinite(values) & (values > 0)]
    if positive.size >= 2 and positive.max() > LOG_SPAN * positive.min():
        return LogNorm(positive.min(), positive.max())
    return None


def _library_axes(axes: Axes, library: Any, values: np.ndarray, label: str, cmap: str,
                  contours: bool = True) -> QuadMesh:
    """A heat map of ``values`` (shape ``(nL, nT)``, NaN not drawn) over T (x) and L (y)."""
    durations, lengths = library.durations, library.lengths
    norm = _norm(values) if contours else None
    mesh = axes.pcolormesh(durations, lengths * MM, values, shading="nearest", cmap=cmap,
                           norm=norm)
    axes.figure.colorbar(mesh, ax=axes, label=label)
    finite = np.isfinite(values)
    if contours and finite.sum() >= 4 and np.ptp(values[finite]) > 0:
        levels: Any = 6
        if norm is not None:                 # round values, 1 and 3 per decade
            assert norm.vmin is not None and norm.vmax is not None   # _norm gives both
            levels = LogLocator(subs=(1.0, 3.0)).tick_values(norm.vmin, norm.vmax)
            levels = levels[(levels > norm.vmin) & (levels < norm.vmax)]
        lines = axes.contour(durations, lengths * MM, np.ma.masked_invalid(values),
                             levels=levels, colors="k", linewidths=0.7)
        readable_labels(axes.clabel(lines, fontsize="x-small", fmt="%.3g"), mesh, library,
                        values)
    axes.set_xlabel("step time T [s]")
    axes.set_ylabel("step length L [mm]")
    return mesh


def library_energy_figure(library: Any) -> Figure:
    """Each cost's own optimum value over ``(L, T)``: ``J_CE`` of the min-CE optima, ``J_TC``
    of the min-TC optima (what ``biped show`` prints), heat maps with contours."""
    figure, panels = new_figure(len(library.sweeps), width=5.2 * len(library.sweeps))
    for axes, (cost, sweep) in zip(panels, library.sweeps.items()):
        symbol = cost_symbol(cost)
        _library_axes(axes, library, sweep.metric(cost), f"{symbol} [{COST_UNITS[cost]}]",
                      "viridis")
        axes.set_title(f"{symbol} of the {COST_LABELS[cost]} optima")
    return figure


def library_height_figure(library: Any) -> Figure:
    """The optimal height range ``max y − min y`` over ``(L, T)``, per cost, with the lowest
    height as contours."""
    figure, panels = new_figure(len(library.sweeps), width=5.2 * len(library.sweeps))
    for axes, (cost, sweep) in zip(panels, library.sweeps.items()):
        spread = (sweep.metric("height_max") - sweep.metric("height_min")) * MM
        mesh = _library_axes(axes, library, spread, "height range max y − min y [mm]", "magma",
                             contours=False)
        low = sweep.metric("height_min") * MM
        finite = np.isfinite(low)
        if finite.sum() >= 4 and np.ptp(low[finite]) > 0:
            lines = axes.contour(library.durations, library.lengths * MM,
                                 np.ma.masked_invalid(low), levels=5, colors="0.6",
                                 linewidths=0.9)
            digits = 0 if np.ptp(low[finite]) >= 5 else 1 if np.ptp(low[finite]) >= 0.5 else 2
            readable_labels(axes.clabel(lines, fontsize="x-small", fmt=f"min y %.{digits}f mm"),
                            mesh, library, spread)
        axes.set_title(f"height range of the {COST_LABELS[cost]} optima\n"
                       f"(grey contours: lowest height min y)")
    return figure


FAILURE_CODES = {"solved": ("tab:green", "solved"), "failed": ("tab:red", "failed"),
                 "": ("lightgray", "not yet solved")}
"""Colour and legend text of each point status (``""``: not finished)."""


def library_failures_figure(library: Any) -> Figure:
    """Where each cost's sweep failed (red), solved (green) or has not yet solved (grey)."""
    figure, panels = new_figure(len(library.sweeps), width=5.2 * len(library.sweeps),
                                height=4.8)
    codes = {status: float(i) for i, status in enumerate(FAILURE_CODES)}
    colors = [color for color, _ in FAILURE_CODES.values()]
    for axes, (cost, sweep) in zip(panels, library.sweeps.items()):
        values = np.vectorize(codes.get)(sweep.status()).astype(float)
        axes.pcolormesh(library.durations, library.lengths * MM, values, shading="nearest",
                        cmap=ListedColormap(colors), vmin=-0.5, vmax=len(colors) - 0.5,
                        edgecolors="w", linewidth=0.5)
        counts = library.counts()[cost]
        axes.set_title(f"{COST_LABELS[cost]}: {counts['solved']} solved, {counts['failed']} "
                       f"failed, {counts['missing']} not yet")
        axes.set_xlabel("step time T [s]")
        axes.set_ylabel("step length L [mm]")
    figure.legend([Patch(facecolor=color, edgecolor="0.4") for color in colors],
                  [text for _, text in FAILURE_CODES.values()], loc="outside lower center",
                  ncol=len(colors), fontsize="small", title="grid point")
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
        ``library_energy.png`` (each cost's own J as heat maps with contours),
        ``library_height.png`` (the optimal height range), ``library_failures.png`` (where
        each cost solved or failed).

    Raises
    ------
    ValueError
        ``folder`` cannot be created or written.
    """
    target = writable_folder(folder)
    written = []
    for stem, draw in LIBRARY_FIGURES.items():
        path = target / f"{stem}.png"
        save(draw(library), path)
        written.append(path)
    return written
