"""Which grid points of a refinement NLP's path constraints it imposes: a working set (docs/model.md §12).

The phase NLP (:mod:`ga.phase_refinement`) imposes each path constraint and the friction's sign
on a grid of thousands of times, a few dozen of them near active at an optimum. Its screened
form imposes every row on a few *slots* per series (one constraint in one phase, in time order),
whose grid points are NLP parameters: the grid's rows are the same expressions, so any choice of
slots is a relaxation of the full grid's NLP, and a solution of it at which no other grid row
exceeds the imposed ones solves the full grid's NLP too (the exchange method of semi-infinite
programming). :func:`select` chooses the slots; :func:`dropped_violation` is the check.

:class:`RefinementNLP` is what the exchange rounds (``ga.gene_refinement``) ask of a refinement
NLP, the smooth one (:class:`ga.smooth_refinement.SmoothNLP`) and the phase one
(:class:`ga.phase_refinement.PhaseNLP`) alike.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ocp import ipopt


@dataclass(frozen=True)
class Series:
    """The rows of one path constraint (or of the sign condition) in one phase, in time order.

    Attributes
    ----------
    rows : ndarray of int, shape (n,)
        Their indices in the full grid's vector of inequality rows.
    fractions : ndarray, shape (n,)
        Their times as fractions of the phase, in ``[0, 1]``.
    """

    rows: np.ndarray
    fractions: np.ndarray


class RefinementNLP(ABC):
    """A refinement NLP of one structure (its grid, variables and parameters fixed), as the
    exchange rounds solve it: the full grid's NLP, the same on a working set of slots, and the
    full grid's inequality rows as series.

    An implementation is a frozen dataclass of the structure, whose value is the key of the
    caches of its CasADi graphs: each is built once per structure (and capacity), whatever the
    values of the fixed genes and of the slots (NLP parameters). Variables: the free genes, then
    the switch times. Rows: inequalities ``g <= 0`` (the grid's rows of :meth:`series` first),
    then equalities ``g = 0``.
    """

    @abstractmethod
    def graph(self) -> tuple[ipopt.SharedNLP, int, int]:
        """The full grid's NLP, its count of inequalities and of rows."""

    @abstractmethod
    def screened(self, capacity: int) -> tuple[ipopt.SharedNLP, int, int]:
        """The NLP on ``capacity`` slots of every series (all its points if fewer), whose
        times are parameters after the full grid's (:func:`slot_fractions`); its count of
        inequalities and of rows."""

    @abstractmethod
    def series(self) -> list[Series]:
        """The full grid's inequality rows as series (:class:`Series`)."""

    @abstractmethod
    def grid_rows(self) -> ca.Function:
        """``rows(w, p)``: the full grid's rows of :meth:`series` (no derivatives), to choose
        and check a working set (:func:`grid_rows_function`)."""

    def solver(self, options: tuple[tuple[str, Any], ...]) -> tuple[ca.Function, int, int]:
        """The Ipopt solver of the full grid's NLP with ``options`` (``nlpsol`` options), its
        count of inequalities and of rows; a solver of other options shares its derivative
        functions (:class:`ocp.ipopt.SharedNLP`)."""
        shared, inequalities, total = self.graph()
        return shared.solver(dict(options)), inequalities, total


def grid_rows_function(shared: ipopt.SharedNLP, series: list[Series]) -> ca.Function:
    """``rows(w, p)``: the first rows of ``shared``'s ``g``, those of ``series``."""
    count = sum(one.rows.size for one in series)
    return ca.Function("grid_rows", [shared.nlp["x"], shared.nlp["p"]],
                       [shared.nlp["g"][:count]])


def local_maxima(values: np.ndarray) -> np.ndarray:
    """Indices where ``values`` is no lower than either neighbour (the ends against their one
    neighbour), highest value first."""
    values = np.asarray(values, dtype=float)
    padded = np.concatenate([[-np.inf], values, [-np.inf]])
    peak = (values >= padded[:-2]) & (values >= padded[2:])
    indices = np.flatnonzero(peak)
    return indices[np.argsort(-values[indices], kind="stable")]


def select(values: np.ndarray, series: list[Series], capacity: int,
           forced: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """``capacity`` grid points of every series: ``forced`` ones, then its local maxima and then
    its other points, each highest value first.

    Parameters
    ----------
    values : ndarray
        The full grid's inequality rows (``g <= 0``) at the current point.
    series : list of Series
    capacity : int
        Slots per series (:func:`slot_counts`: all points of a shorter series).
    forced : list of ndarray of int, optional
        Per series, positions (into ``series[i].rows``) that must be kept (an earlier round's
        slots and this round's violated rows).

    Returns
    -------
    list of ndarray of int
        Per series, ``min(capacity, points)`` distinct positions.

    Raises
    ------
    ValueError
        A series has more forced positions than ``capacity``.
    """
    chosen = []
    for index, one in enumerate(series):
        series_values = np.asarray(values)[one.rows]
        keep = [] if forced is None else [int(i) for i in forced[index]]
        if len(set(keep)) > capacity:
            raise ValueError(f"capacity = {capacity} is out of range: series {index} has "
                             f"{len(set(keep))} forced positions")
        order = np.concatenate([local_maxima(series_values),
                                np.argsort(-series_values, kind="stable")])
        picked = list(dict.fromkeys(keep + [int(i) for i in order]))[:capacity]
        chosen.append(np.asarray(picked, dtype=int))
    return chosen


def slot_counts(series: list[Series], capacity: int) -> tuple[int, ...]:
    """Slots of every series: ``capacity``, or all the points of a shorter series."""
    return tuple(min(capacity, one.rows.size) for one in series)


def slot_fractions(series: list[Series], chosen: list[np.ndarray]) -> np.ndarray:
    """The NLP parameters of the slots: the chosen points' phase fractions, series by series."""
    return np.concatenate([one.fractions[picked] for one, picked in zip(series, chosen)]) \
        if series else np.empty(0)


def dropped_violation(values: np.ndarray, series: list[Series], chosen: list[np.ndarray],
                      tolerance: float) -> list[np.ndarray]:
    """Per series, the rows a next round must impose: of the rows not imposed whose value
    exceeds every imposed row's of that series (and zero) by more than ``tolerance`` [the
    rows' SI units], those at a local maximum of the series (the peak of each violated
    stretch). None anywhere: the full grid holds as the imposed rows do."""
    violated = []
    for one, picked in zip(series, chosen):
        series_values = np.asarray(values)[one.rows]
        limit = max(0.0, float(series_values[picked].max())) + tolerance
        mask = np.zeros(series_values.size, dtype=bool)
        mask[local_maxima(series_values)] = True
        mask &= series_values > limit
        mask[picked] = False
        violated.append(np.flatnonzero(mask))
    return violated


__all__ = ["RefinementNLP", "Series", "dropped_violation", "grid_rows_function", "local_maxima", "select", "slot_counts",
           "slot_fractions"]
