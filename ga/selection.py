"""GAOT's normalized geometric selection (``normGeomSelect.m``; docs/model.md §4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocp.checks import check_real


@dataclass(frozen=True)
class NormalizedGeometric:
    """Rank-based selection: rank 1 (lowest cost) is drawn with probability ``q'``, rank ``r``
    with ``q' (1 − q)^(r − 1)``, ``q' = q / (1 − (1 − q)^P)`` so the ``P`` probabilities sum to 1.

    Parameters
    ----------
    q : float
        Probability of the best individual before normalization, in ``(0, 1)`` (paper: 0.08).
    """

    q: float

    def __post_init__(self) -> None:
        check_real("NormalizedGeometric.q", self.q, 0.0, 1.0, low_open=True, high_open=True)

    def ranks(self, costs: np.ndarray) -> np.ndarray:
        """Rank of each individual, 1 = lowest cost.

        Ties keep GAOT's order: a stable ascending sort of the fitness ``−cost``, ranks counted
        from its end, so of two equal costs the later individual ranks better.

        Parameters
        ----------
        costs : ndarray, shape (P,)
            Costs, lower is better.

        Returns
        -------
        ndarray of int, shape (P,)
            Ranks ``1 .. P``.
        """
        costs = np.asarray(costs, dtype=float)
        order = np.argsort(-costs, kind="stable")
        ranks = np.empty(costs.size, dtype=int)
        ranks[order] = costs.size - np.arange(costs.size)
        return ranks

    def probabilities(self, costs: np.ndarray) -> np.ndarray:
        """Selection probability ``q' (1 − q)^(r − 1)`` of each individual, ``r`` its rank.

        Parameters
        ----------
        costs : ndarray, shape (P,)
            As for :meth:`ranks`.

        Returns
        -------
        ndarray, shape (P,)
            In the population's order; they sum to 1.
        """
        count = np.size(costs)
        scale = self.q / (1 - (1 - self.q) ** count)
        return scale * (1 - self.q) ** (self.ranks(costs) - 1)

    def __call__(self, rng: np.random.Generator, costs: np.ndarray) -> np.ndarray:
        """Draw ``P`` indices with replacement.

        Parameters
        ----------
        rng : numpy.random.Generator
            The run's generator (``P`` uniform draws).
        costs : ndarray, shape (P,)
            Costs, lower is better; every one evaluated.

        Returns
        -------
        ndarray of int, shape (P,)
            Selected indices in ascending order, as GAOT's walk over sorted draws returns them.
        """
        costs = np.asarray(costs, dtype=float)
        if np.any(np.isnan(costs)):
            raise ValueError("selection needs every cost evaluated (found nan)")
        cumulative = np.cumsum(self.probabilities(costs))
        draws = np.sort(rng.random(costs.size))
        return np.minimum(np.searchsorted(cumulative, draws, side="right"), costs.size - 1)
