"""Cross-validation, the paper's comparison, HDF5 results, figures and the ``biped`` command.

>>> import ocp, compare
>>> study = compare.Study.preset("paper").with_problem(step=ocp.Step(0.07, 0.8))
>>> report = compare.crossvalidate(study, "energy")               # doctest: +SKIP
>>> everything = compare.reproduce(study)                         # doctest: +SKIP
>>> compare.save("results.h5", everything)                        # doctest: +SKIP
>>> compare.load("results.h5").comparison.reductions              # doctest: +SKIP

The modules (``compare.crossval``, ``compare.reproduction``, ``compare.tables``,
``compare.store``, ``compare.figures``, ``compare.cli``) hold the rest; only what a user calls or reads is exported
here.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "crossval": ("CrossValidation", "crossvalidate", "margins", "summary"),
    "reproduction": ("Comparison", "Reductions", "Reproduction", "Sensitivity", "reproduce",
                     "sensitivity"),
    "tables": ("sensitivity_text", "table_text"),
    "settings": ("ComparisonSettings", "Study"),
    "progress": ("Progress", "Update"),
    "store": ("NotOurFile", "Results", "load", "save"),
}
"""Where each exported name lives. They are imported on first use, so that ``compare.cli``
(the ``biped`` command) starts without CasADi or h5py and a Ctrl-C during those imports is the
command's to handle."""

__all__ = sorted(name for names in _EXPORTS.values() for name in names)

if TYPE_CHECKING:
    from .crossval import CrossValidation, crossvalidate, margins, summary
    from .reproduction import (Comparison, Reductions, Reproduction, Sensitivity, reproduce,
                               sensitivity)
    from .tables import sensitivity_text, table_text
    from .settings import ComparisonSettings, Study
    from .progress import Progress, Update
    from .store import NotOurFile, Results, load, save


def __getattr__(name: str) -> Any:
    for module, names in _EXPORTS.items():
        if name in names:
            value = getattr(importlib.import_module(f".{module}", __name__), name)
            globals()[name] = value
            return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
