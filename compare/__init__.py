"""Cross-validation, the paper's comparison, HDF5 results, figures and the ``biped`` command.

>>> import ocp, compare
>>> report = compare.crossvalidate(ocp.Step.paper(), ocp.Robot.paper(), cost="energy")
>>> everything = compare.reproduce()                              # doctest: +SKIP
>>> compare.save("results.h5", everything)                        # doctest: +SKIP
>>> compare.load("results.h5").comparison.reductions              # doctest: +SKIP

The modules (``compare.crossval``, ``compare.reproduction``, ``compare.store``,
``compare.figures``, ``compare.cli``) hold the rest; only what a user calls or reads is exported
here.
"""

from .crossval import CrossValidation, crossvalidate, margins, summary
from .reproduction import (Comparison, Reductions, Reproduction, Sensitivity, reproduce,
                           sensitivity, sensitivity_text, table_text)
from .store import NotOurFile, Results, load, save

__all__ = [
    "Comparison", "CrossValidation", "NotOurFile", "Reductions", "Reproduction", "Results",
    "Sensitivity", "crossvalidate", "load", "margins", "reproduce", "save", "sensitivity",
    "sensitivity_text", "summary", "table_text",
]
