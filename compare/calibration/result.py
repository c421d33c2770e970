"""The calibration study's result: :class:`Calibration`, what a study file holds (written and
read by :mod:`compare.calibration.store`, run by :mod:`compare.calibration.study`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .problem import Unknown, Unknowns, load_unknowns


@dataclass(frozen=True, eq=False)
class Calibration:
    """A calibration study, done or under way.

    Attributes
    ----------
    settings : dict
        What fixes the sequence of points: ``budget``, ``seed``, ``seeds``, ``heights`` [m],
        ``generations`` (0: the preset's), ``design_size``, ``batch``, ``local_sigma``,
        ``preset``, and the data files' ``ranges``, ``choices`` and ``observables`` (a study
        resumes only on the same ones).
    unknown_names : tuple of str
        The continuous unknowns, columns of ``unit``.
    combinations : tuple of str
        The discrete combinations, e.g. ``"friction=paper, friction_sign=smooth"``.
    observable_names : tuple of str
    run_names : tuple of str
        Columns of the raw arrays.
    unit : ndarray, shape (n, d)
        Each evaluated point in the unit cube of the continuous unknowns.
    combination : ndarray of int, shape (n,)
    phase : ndarray of int, shape (n,)
        0 design, 1 local (:data:`PHASES`).
    raw : dict of str to ndarray, shape (n, seeds, runs)
        :data:`RAW_FIELDS` of every evaluation.
    observed : ndarray, shape (n, readings, observables)
        The observables of each reading (:meth:`reading`: ``penalty_in_j`` False or True, and
        with a ``torque_change_cells`` unknown each way of computing ``J_TC``).
    distance : ndarray, shape (n, readings)
    wall_time : float
        [s] spent evaluating, summed over the runs of the study (a resumed run adds its own).
    """

    settings: dict[str, Any]
    unknown_names: tuple[str, ...]
    combinations: tuple[str, ...]
    observable_names: tuple[str, ...]
    run_names: tuple[str, ...]
    unit: np.ndarray
    combination: np.ndarray
    phase: np.ndarray
    raw: dict[str, np.ndarray]
    observed: np.ndarray
    distance: np.ndarray
    wall_time: float = 0.0

    @property
    def evaluations(self) -> int:
        """Evaluations done."""
        return len(self.combination)

    @property
    def complete(self) -> bool:
        """Whether the whole budget is evaluated."""
        return self.evaluations >= int(self.settings["budget"])

    def best(self) -> tuple[int, int]:
        """``(evaluation, reading)`` of the smallest distance."""
        flat = int(np.argmin(self.distance))
        return divmod(flat, self.distance.shape[1])

    def reading(self, reading: int) -> dict[str, Any]:
        """The choices of the scored unknowns (``penalty_in_j``, ``torque_change_cells``) of
        column ``reading`` of :attr:`observed` and :attr:`distance`."""
        return dict(unknowns_of(self.settings).readings()[reading])

    def parameters(self, index: int, reading: int = 0) -> dict[str, Any]:
        """The parameter set of one evaluation and reading, decoded."""
        values = dict(unknowns_of(self.settings).decode(self.unit[index],
                                                      int(self.combination[index])))
        values.update(self.reading(reading))
        return values


def unknowns_of(settings: dict[str, Any]) -> Unknowns:
    """The search space a study was run on: its stored ranges and choices (so that a later edit
    of ``data/calibration.toml`` does not change how an old file decodes)."""
    if "ranges" not in settings:
        return load_unknowns(settings.get("unknowns", "calibration"))
    continuous = tuple(Unknown(str(name), float(low), float(high), str(scale), bool(integer))
                       for name, low, high, scale, integer in settings["ranges"])
    discrete = {str(key): tuple(values) for key, values in settings["choices"]}
    return Unknowns(continuous, discrete, {})


__all__ = ["Calibration", "unknowns_of"]
