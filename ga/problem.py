"""The optimization problem the engine sees: evolved genes in a box, a batch cost, a runner."""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from .fitness import CHUNK, Fitness, FitnessValues
from .genes import GeneBounds


@dataclass(frozen=True)
class Problem:
    """Gene bounds and the fitness of one step, robot and cost.

    The engine evolves only the free genes (:attr:`GeneBounds.free`); :meth:`costs` fills in the
    fixed ones. With an ``executor``, a batch is cut into chunks of :data:`ga.fitness.CHUNK`
    individuals evaluated by ``executor.map`` and put back in order, so the run is the same as
    serial.

    Attributes
    ----------
    bounds : GeneBounds
    fitness : Fitness
    executor : concurrent.futures.Executor or None
    """

    bounds: GeneBounds
    fitness: Fitness
    executor: Executor | None = None

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the evolved genes."""
        return self.bounds.free_lower

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the evolved genes."""
        return self.bounds.free_upper

    def evaluate(self, genes: np.ndarray) -> FitnessValues:
        """Fitness of full gene vectors, through the executor when there is one.

        Parameters
        ----------
        genes : ndarray, shape (k, 8)
            Full gene vectors [SI].

        Returns
        -------
        FitnessValues
            In the order of ``genes``, the same as a serial evaluation.
        """
        genes = np.atleast_2d(genes)
        if self.executor is None or genes.shape[0] <= 1:
            return self.fitness(genes)
        parts = [genes[i:i + CHUNK] for i in range(0, genes.shape[0], CHUNK)]
        if len(parts) == 1 and genes.shape[0] >= 2:           # let two workers share a batch
            half = (genes.shape[0] + 1) // 2
            parts = [genes[:half], genes[half:]]
        return FitnessValues.concatenate(list(self.executor.map(self.fitness, parts)))

    def costs(self, free_genes: np.ndarray) -> np.ndarray:
        """The engine's batch cost: ``J`` plus the penalty of evolved-gene vectors.

        Parameters
        ----------
        free_genes : ndarray, shape (k, n_free)
            The free genes [SI]; the fixed ones are filled in.

        Returns
        -------
        ndarray, shape (k,)
            The fitness cost (units of the minimized ``J``).
        """
        return self.evaluate(self.bounds.expand(free_genes)).cost
