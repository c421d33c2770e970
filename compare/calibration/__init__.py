"""The calibration study: which unpublished values reproduce the paper?

>>> from compare import calibration
>>> study = calibration.calibrate(64, out="calibration.h5")                  # doctest: +SKIP
>>> print(calibration.table_text(calibration.load_calibration("calibration.h5")))  # doctest: +SKIP

The modules: :mod:`compare.calibration.problem` (the observables, the unknowns, one parameter
set's GA runs and its distance), :mod:`compare.calibration.result` (:class:`Calibration`, what a
study file holds), :mod:`compare.calibration.store` (its file), :mod:`compare.calibration.study`
(the study: design, CMA-ES, resume; its docstring tells how it searches),
:mod:`compare.calibration.figures` (``calibration.png``, imported on its own: it needs
matplotlib), this one (every public name of the others but the figures').
"""

from __future__ import annotations

from .problem import (RAW_FIELDS, RISE_MAX, Observable, Unknown, Unknowns, distance,
                      evaluate_set, k_halfwidth, load_observables, load_unknowns, observed,
                      residuals)
from .result import Calibration
from .store import is_calibration_file, load_calibration, save_calibration
from .study import (calibrate, latin_hypercube, pareto_front, preset_observables, study_settings,
                    table_text)

__all__ = ["Calibration", "Observable", "RAW_FIELDS", "RISE_MAX", "Unknown", "Unknowns",
           "calibrate", "distance", "evaluate_set", "is_calibration_file", "k_halfwidth",
           "latin_hypercube", "load_calibration", "load_observables", "load_unknowns",
           "observed", "pareto_front", "preset_observables", "residuals", "save_calibration",
           "study_settings", "table_text"]
