"""The figures of every result: matplotlib's object API, PNG (and GIF) bytes written atomically.

>>> import compare, compare.figures
>>> compare.figures.make_figures(compare.load("results.h5"), "figures")   # doctest: +SKIP
[PosixPath('figures/convergence.png'), PosixPath('figures/torques.png'), ...]

The modules: :mod:`compare.figures.comparison` (the paper's Figs. 6–11, the sensitivity study
and :func:`make_figures`, every figure of a reproduction), :mod:`compare.figures.gait` (the leg
at nine times, the forces), :mod:`compare.figures.simulation` (``biped simulate``),
:mod:`compare.figures.mujoco` (``biped mujoco``), :mod:`compare.figures.animation` (``biped
animate``'s GIF), :mod:`compare.figures.library` (the gait library's heat maps),
:mod:`compare.figures.calibration` (``calibration.png``) and :mod:`compare.figures.common`
(colours, labels, sampling, saving). Nothing below imports them: the figures stand on the
results, never the other way.
"""

from .comparison import (CONSISTENT_FIGURES, FIGURES, LIBRARY_FIGURES, WHOLE_FIGURES,
                         convergence_figure, energy_bars_figure, library_figures, make_figures,
                         paths_figure, sensitivity_figure, torques_figure, zmp_figure)

__all__ = ["CONSISTENT_FIGURES", "FIGURES", "LIBRARY_FIGURES", "WHOLE_FIGURES",
           "convergence_figure", "energy_bars_figure", "library_figures", "make_figures",
           "paths_figure", "sensitivity_figure", "torques_figure", "zmp_figure"]
