"""The calibration study: which unpublished values reproduce the paper?

>>> from compare import calibration
>>> study = calibration.calibrate(64, out="calibration.h5")                  # doctest: +SKIP
>>> print(calibration.table_text(calibration.load_calibration("calibration.h5")))  # doctest: +SKIP

The modules: :mod:`compare.calibration.problem` (the observables, the unknowns, one parameter
set's GA runs and its distance), :mod:`compare.calibration.result` (:class:`Calibration`, what a
study file holds), :mod:`compare.calibration.store` (its file), :mod:`compare.calibration.study`
(the study: design, CMA-ES, resume; its docstring tells how it searches),
this one (every public name of the others); its figure is :mod:`compare.figures.calibration`.
"""

from __future__ import annotations

from .problem import (KINDS, PHASES, RAW_FIELDS, RISE_MAX, SCORED, Observable, Unknown,
                      Unknowns, distance, evaluate_set, k_halfwidth, load_observables,
                      load_unknowns, observed, per_seed, residuals, run_names,
                      torque_change_run)
from .result import Calibration, unknowns_of
from .store import is_calibration_file, load_calibration, save_calibration
from .study import (EXTENSIBLE, calibrate, latin_hypercube, pareto_front, preset_observables,
                    stored_observables, study_settings, table_text)

__all__ = ["Calibration", "EXTENSIBLE", "KINDS", "Observable", "PHASES", "RAW_FIELDS",
           "RISE_MAX", "SCORED", "Unknown", "Unknowns", "calibrate", "distance", "evaluate_set",
           "is_calibration_file", "k_halfwidth", "latin_hypercube", "load_calibration",
           "load_observables", "load_unknowns", "observed", "pareto_front", "per_seed",
           "preset_observables", "residuals", "run_names", "save_calibration",
           "stored_observables", "study_settings", "table_text", "torque_change_run",
           "unknowns_of"]
