"""Which operators run, and how many times per generation (the paper's Table 1 by default)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ocp.checks import check_int
from .operators import (Arithmetic, Boundary, Heuristic, MultiNonUniform, NonUniform, Operator,
                        Simple, Uniform)


@dataclass(frozen=True)
class Application:
    """One operator and how many times it is applied per generation.

    Attributes
    ----------
    operator : Operator
        A crossover (``arity`` 2) or mutation (``arity`` 1) of :mod:`ga.operators`, or any object
        with the same interface.
    count : int
        Applications per generation (not a probability), ``>= 0``.
    """

    operator: Operator
    count: int

    def __post_init__(self) -> None:
        name = getattr(self.operator, "name", repr(self.operator))
        check_int(f"count of operator {name}", self.count, 0)
        if getattr(self.operator, "arity", None) not in (1, 2) or not callable(self.operator):
            raise ValueError(f"operator {name} is not allowed: it needs arity 1 or 2, name, "
                             f"reads_costs and __call__(rng, parents, context)")


@dataclass(frozen=True)
class Schedule:
    """Operators in the order they run within a generation.

    GAOT runs every crossover first, then every mutation, each in the order listed.
    """

    applications: tuple[Application, ...]

    @classmethod
    def gaot(cls, section: Mapping[str, Any]) -> "Schedule":
        """GAOT's operators with the counts of a preset's ``[ga]`` section.

        The paper's preset gives its Table 1: arithmetic ×2, heuristic ×2 (3 retries), simple ×2;
        boundary ×4, multi-non-uniform ×6, non-uniform ×4 (both ``b = 3``), uniform ×4.

        Parameters
        ----------
        section : mapping
            A ``[ga]`` section (its operator counts, ``heuristic_retries`` and
            ``non_uniform_shape``).

        Returns
        -------
        Schedule
        """
        c = dict(section)
        shape = float(c["non_uniform_shape"])
        return cls((
            Application(Arithmetic(), int(c["arithmetic_crossover"])),
            Application(Heuristic(int(c["heuristic_retries"])), int(c["heuristic_crossover"])),
            Application(Simple(), int(c["simple_crossover"])),
            Application(Boundary(), int(c["boundary_mutation"])),
            Application(MultiNonUniform(shape), int(c["multi_non_uniform_mutation"])),
            Application(NonUniform(shape), int(c["non_uniform_mutation"])),
            Application(Uniform(), int(c["uniform_mutation"])),
        ))

    @property
    def names(self) -> tuple[str, ...]:
        """Operator names, in the order they run."""
        return tuple(a.operator.name for a in self.applications)

    @property
    def counts(self) -> dict[str, int]:
        """``{operator name: applications per generation}``."""
        return {a.operator.name: a.count for a in self.applications}

    def replace(self, name: str, operator: Operator | None = None, count: int | None = None,
                ) -> "Schedule":
        """A copy with the operator called ``name`` swapped and/or re-weighted.

        Parameters
        ----------
        name : str
            One of :attr:`names`.
        operator : Operator, optional
            The new operator (same place in the order).
        count : int, optional
            The new number of applications per generation (0 switches it off).

        Returns
        -------
        Schedule
            The copy; this one is unchanged.

        Raises
        ------
        ValueError
            ``name`` is not in the schedule, or a bad count or operator.
        """
        if name not in self.names:
            raise ValueError(f"operator name = {name!r} is not in this schedule: use one of "
                             f"{self.names}")
        return Schedule(tuple(
            Application(operator if operator is not None else a.operator,
                        count if count is not None else a.count)
            if a.operator.name == name else a for a in self.applications))
