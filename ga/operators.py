"""GAOT's crossover and mutation operators (Houck, Joines, Kay 1995; docs/model.md §4).

Each operator is a small frozen object called as ``operator(rng, parents, context)``:

- ``rng``: the run's one :class:`numpy.random.Generator`;
- ``parents``: ndarray ``(arity, n)`` of float genes (``arity`` 2 for crossovers, 1 for mutations);
- ``context``: :class:`Context` with the box bounds, the parents' costs (only the heuristic
  crossover reads them) and the generation counter;

and returns the children as ndarray ``(arity, n)``. The random draws follow GAOT's ``.m`` files
one for one (same draws, same order); MATLAB's ``round(rand * (n - 1)) + 1`` index picks, which
give the two end genes half the probability of the others, are kept as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from ocp.checks import check_int, check_real


@dataclass(frozen=True)
class Context:
    """What an operator may read besides its parents.

    Attributes
    ----------
    lower, upper : ndarray, shape (n,)
        Box bounds of the evolved genes.
    costs : ndarray, shape (arity,)
        The parents' costs (lower is better); ``nan`` where not evaluated yet.
    generation : int
        Current generation ``G`` (1 for the initial population).
    generations : int
        Last generation ``G_max``.
    """

    lower: np.ndarray
    upper: np.ndarray
    costs: np.ndarray
    generation: int
    generations: int


class Operator(Protocol):
    """What the engine needs of an operator.

    Attributes
    ----------
    name : str
        The name :class:`ga.Schedule` knows it by.
    arity : int
        Parents in, children out: 2 for a crossover, 1 for a mutation.
    reads_costs : bool
        Whether it reads ``context.costs`` (the engine then evaluates the parents first).
    """

    # read-only members: the operators below hold them as class variables
    @property
    def name(self) -> str: ...

    @property
    def arity(self) -> int: ...

    @property
    def reads_costs(self) -> bool: ...

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        """Children of the parents (every operator below has this signature).

        Parameters
        ----------
        rng : numpy.random.Generator
            The run's generator; the draws follow GAOT's ``.m`` file.
        parents : ndarray, shape (arity, n)
            Evolved genes [SI]; not modified.
        context : Context
            Bounds, the parents' costs and the generation.

        Returns
        -------
        ndarray, shape (arity, n)
            The children, inside the bounds.
        """


def matlab_round(value: np.ndarray | float) -> np.ndarray:
    """MATLAB's ``round``: halves away from zero (numpy's ``round`` goes to even).

    Parameters
    ----------
    value : float or ndarray
        Numbers to round.

    Returns
    -------
    ndarray
        Whole numbers, as floats.
    """
    return np.sign(value) * np.floor(np.abs(value) + 0.5)


def pick_index(rng: np.random.Generator, count: int) -> int:
    """GAOT's ``round(rand * (count - 1) + 1)`` as a 0-based index.

    Parameters
    ----------
    rng : numpy.random.Generator
        One uniform draw.
    count : int
        Number of items.

    Returns
    -------
    int
        In ``[0, count)``; the two ends are drawn half as often as the others.
    """
    return math.floor(rng.random() * (count - 1) + 0.5)   # matlab_round of a number >= 0


@dataclass(frozen=True)
class Arithmetic:
    """Arithmetic crossover: ``a ~ U(0, 1)``, children ``a p1 + (1 − a) p2``, ``(1 − a) p1 + a p2``."""

    name: ClassVar[str] = "arithmetic"
    arity: ClassVar[int] = 2
    reads_costs: ClassVar[bool] = False

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        p1, p2 = parents
        a = rng.random()
        return np.stack([a * p1 + (1 - a) * p2, (1 - a) * p1 + a * p2])


@dataclass(frozen=True)
class Heuristic:
    """Heuristic crossover: ``c1 = best + a (best − worst)``, ``a ~ U(0, 1)``, redrawn up to
    ``retries`` times until ``c1`` is inside the bounds, else ``c1 = worst``; ``c2 = best``.

    ``best`` is the parent of lower cost (the second one on a tie, as GAOT's ``>`` test gives).
    """

    retries: int = 3
    name: ClassVar[str] = "heuristic"
    arity: ClassVar[int] = 2
    reads_costs: ClassVar[bool] = True

    def __post_init__(self) -> None:
        check_int("Heuristic.retries", self.retries, 1)

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        p1, p2 = parents
        if np.any(np.isnan(context.costs)):
            raise ValueError("Heuristic crossover needs the costs of both parents")
        best, worst = (p1, p2) if context.costs[0] < context.costs[1] else (p2, p1)
        for _ in range(self.retries):
            child = best + rng.random() * (best - worst)
            if np.all((child >= context.lower) & (child <= context.upper)):
                return np.stack([child, best])
        return np.stack([worst, best])


@dataclass(frozen=True)
class Simple:
    """Simple (one-point) crossover: cut after gene ``round(U (n − 2)) + 1``, swap the tails."""

    name: ClassVar[str] = "simple"
    arity: ClassVar[int] = 2
    reads_costs: ClassVar[bool] = False

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        p1, p2 = parents
        cut = math.floor(rng.random() * (p1.size - 2) + 0.5) + 1
        return np.stack([np.concatenate([p1[:cut], p2[cut:]]),
                         np.concatenate([p2[:cut], p1[cut:]])])


def _pick_gene(rng: np.random.Generator, child: np.ndarray) -> int:
    """GAOT's gene choice ``round(U (n − 1))`` (0-based)."""
    return math.floor(rng.random() * (child.shape[1] - 1) + 0.5)


@dataclass(frozen=True)
class Boundary:
    """Boundary mutation: one gene (``round(U (n − 1))``) set to its lower or upper bound (½ each)."""

    name: ClassVar[str] = "boundary"
    arity: ClassVar[int] = 1
    reads_costs: ClassVar[bool] = False

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        child = parents.copy()
        gene = _pick_gene(rng, child)
        child[0, gene] = context.lower[gene] if rng.random() < 0.5 else context.upper[gene]
        return child


@dataclass(frozen=True)
class Uniform:
    """Uniform mutation: one gene (``round(U (n − 1))``) redrawn uniformly in its bounds."""

    name: ClassVar[str] = "uniform"
    arity: ClassVar[int] = 1
    reads_costs: ClassVar[bool] = False

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        child = parents.copy()
        gene = _pick_gene(rng, child)
        low, high = context.lower[gene], context.upper[gene]
        child[0, gene] = low + rng.random() * (high - low)
        return child


def delta(rng: np.random.Generator, generation: int, generations: int, span: np.ndarray | float,
          shape: float) -> np.ndarray | float:
    """GAOT's ``delta.m``: ``span (U (1 − r))^b``, ``r = G / G_max`` (0.99 when above 1).

    Parameters
    ----------
    rng : numpy.random.Generator
        One uniform draw per entry of ``span``.
    generation, generations : int
        ``G`` and ``G_max``.
    span : float or ndarray
        Distance to the bound the move goes toward [unit of the gene].
    shape : float
        ``b`` [-].

    Returns
    -------
    float or ndarray
        The move, in ``[0, span]``.
    """
    ratio = generation / generations
    if ratio > 1:
        ratio = 0.99
    draw = rng.random() if np.ndim(span) == 0 else rng.random(np.shape(span))
    return span * (draw * (1 - ratio)) ** shape


def _non_uniform_move(rng: np.random.Generator, context: Context, gene: int, value: float,
                      up: bool, shape: float) -> float:
    """Move ``value`` toward the upper (``up``) or lower bound of ``gene`` by :func:`delta`."""
    if up:
        return value + delta(rng, context.generation, context.generations,
                             context.upper[gene] - value, shape)
    return value - delta(rng, context.generation, context.generations,
                         value - context.lower[gene], shape)


@dataclass(frozen=True)
class NonUniform:
    """Non-uniform mutation (GAOT's form): one gene ``x`` moved toward a random bound (``round(U)``,
    1 = upper) by ``(bound − x) (U (1 − G/G_max))^b``: steps shrink to 0 as ``G → G_max``."""

    shape: float = 3.0
    name: ClassVar[str] = "non_uniform"
    arity: ClassVar[int] = 1
    reads_costs: ClassVar[bool] = False

    def __post_init__(self) -> None:
        check_real("NonUniform.shape", self.shape, 0.0, math.inf, low_open=True)

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        child = parents.copy()
        gene = _pick_gene(rng, child)
        up = math.floor(rng.random() + 0.5) == 1                    # bool(matlab_round(rand))
        child[0, gene] = _non_uniform_move(rng, context, gene, child[0, gene], up, self.shape)
        return child


@dataclass(frozen=True)
class MultiNonUniform:
    """Multi-non-uniform mutation: :class:`NonUniform`'s move applied to every gene, each with its
    own direction ``round(U)`` (drawn first, all at once) and its own ``U`` in the step."""

    shape: float = 3.0
    name: ClassVar[str] = "multi_non_uniform"
    arity: ClassVar[int] = 1
    reads_costs: ClassVar[bool] = False

    def __post_init__(self) -> None:
        check_real("MultiNonUniform.shape", self.shape, 0.0, math.inf, low_open=True)

    def __call__(self, rng: np.random.Generator, parents: np.ndarray, context: Context,
                 ) -> np.ndarray:
        child = parents.copy()
        up = matlab_round(rng.random(child.shape[1])).astype(bool)
        for gene in range(child.shape[1]):
            child[0, gene] = _non_uniform_move(rng, context, gene, child[0, gene], up[gene],
                                               self.shape)
        return child
