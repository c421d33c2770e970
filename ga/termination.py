"""When the GA stops (GAOT's ``maxGenTerm``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MaxGenerations:
    """Stop at generation ``generations`` (the initial population is generation 1).

    The GA then makes ``generations − 1`` new populations and records ``generations`` history
    rows; ``generations`` is also the ``G_max`` of the non-uniform mutations (GAOT's ``termOps``).
    """

    generations: int

    def __post_init__(self) -> None:
        value = self.generations
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"generations = {value!r} is out of range: allowed integers >= 1")

    def done(self, generation: int) -> bool:
        """Whether the population of ``generation`` is the last."""
        return generation >= self.generations
