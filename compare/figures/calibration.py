"""The calibration study's figure: the two reductions over every evaluated set, and the search.

Left: each evaluated parameter set at its (reduction against TC, reduction against 100 mm),
coloured by its discrete combination, the paper's point with its ±3-point box, and the sets no
other set beats on both gaps to the paper (the Pareto front). Right: the distance of each
evaluation in order (integer ticks), the design and the CMA-ES phase. The set of the smallest
distance is a large haloed cross drawn above every other mark, in both panels.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from ..atomic import writable_folder
from ..calibration.result import Calibration
from ..calibration.study import pareto_front, stored_observables
from .common import save

MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def reduction_columns(study: Calibration) -> tuple[np.ndarray, np.ndarray, int]:
    """``(vs TC, vs 100 mm, reading)`` of every evaluation, in the best set's reading
    (:meth:`Calibration.reading`: ``penalty_in_j``, the way of computing ``J_TC``)."""
    _, reading = study.best()
    names = list(study.observable_names)
    return (study.observed[:, reading, names.index("reduction_vs_torque_change")],
            study.observed[:, reading, names.index("reduction_vs_100mm")], reading)


def calibration_figure(study: Calibration) -> Figure:
    """The figure of a study (see the module's docstring)."""
    observables = {o.name: o for o in stored_observables(study.settings)}
    paper_tc = observables["reduction_vs_torque_change"].paper
    paper_h = observables["reduction_vs_100mm"].paper
    vs_tc, vs_h, reading = reduction_columns(study)
    shown = ", ".join(f"{key} {value}" for key, value in study.reading(reading).items())
    figure = Figure(figsize=(12.0, 4.8), layout="constrained")
    left, right = figure.subplots(1, 2)
    for k, label in enumerate(study.combinations):
        mask = study.combination == k
        if mask.any():
            left.scatter(100 * vs_tc[mask], 100 * vs_h[mask], s=18, alpha=0.7,
                         marker=MARKERS[k % len(MARKERS)], label=label)
    gaps = np.column_stack([np.abs(vs_tc - paper_tc), np.abs(vs_h - paper_h)])
    front = pareto_front(gaps)
    left.plot(100 * vs_tc[front], 100 * vs_h[front], "k.-", lw=0.8,
              label="Pareto front of the two gaps to the paper")
    left.add_patch(Rectangle((100 * paper_tc - 3, 100 * paper_h - 3), 6, 6, fill=False,
                             edgecolor="red", linestyle="--", label="paper ±3 points"))
    left.plot([100 * paper_tc], [100 * paper_h], "r*", ms=14,
              label=f"paper ({100 * paper_tc:g} %, {100 * paper_h:g} %)")
    index, _ = study.best()
    # on top of every other mark (the scatter, the front, the paper's star), large and haloed
    left.plot([100 * vs_tc[index]], [100 * vs_h[index]], "X", ms=15, mew=1.5, color="black",
              markeredgecolor="white", zorder=10, label=f"smallest distance (evaluation {index})")
    left.set_xlabel("reduction of J_CE by minimum CE against minimum TC [%]")
    left.set_ylabel("reduction against y = 100 mm [%]")
    left.set_title(f"{study.evaluations} parameter sets (GA, median of seeds "
                   f"{study.settings['seeds']})\nread with {shown}", fontsize="medium")
    left.grid(True, alpha=0.3)
    # below the panels: inside, the legend of up to 8 combinations would cover evaluated sets
    figure.legend(*left.get_legend_handles_labels(), loc="outside lower center", ncol=4,
                  fontsize="small")
    order = np.arange(study.evaluations)
    best = study.distance.min(axis=1)
    for phase, (name, colour) in enumerate((("design (Latin hypercube)", "tab:blue"),
                                            ("CMA-ES", "tab:orange"))):
        mask = study.phase == phase
        if mask.any():
            right.plot(order[mask], best[mask], ".", color=colour, label=name)
    right.plot(order, np.minimum.accumulate(best), "k-", lw=1, label="best so far")
    right.plot([index], [best[index]], "X", ms=13, mew=1.5, color="black",
               markeredgecolor="white", zorder=10, label="smallest distance")
    right.set_yscale("log")
    right.xaxis.set_major_locator(MaxNLocator(integer=True))   # evaluations are counted
    right.set_xlabel("evaluation (index, from 0)")
    right.set_ylabel("distance D to the paper's observables")
    right.set_title("the search (D = 1: one tolerance off on average)")
    right.grid(True, alpha=0.3)
    right.legend(fontsize="small")
    return figure


def make_calibration_figures(study: Calibration, folder: str | os.PathLike) -> list[Path]:
    """Write ``calibration.png`` into ``folder`` (created if needed); the paths written.

    Raises
    ------
    ValueError
        ``folder`` cannot be created or written, or the study has no evaluation.
    """
    if study.evaluations == 0:
        raise ValueError("study has no evaluation to draw")
    target = writable_folder(folder)
    path = target / "calibration.png"
    save(calibration_figure(study), path)
    return [path]


__all__ = ["calibration_figure", "make_calibration_figures", "reduction_columns"]
