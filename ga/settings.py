"""``ga.GASettings``: how the GA searches (population, operators, fitness grid, penalty, gene box).

Settings of the method, not of the problem (:class:`ocp.Problem`); validated on construction.
:meth:`GASettings.preset` reads the ``[ga]`` and ``[genes]`` sections of a preset file once.

>>> import ocp, ga
>>> settings = ga.GASettings.preset("consistent").replace(population=40)
>>> ga.optimize(ocp.Problem.consistent(), settings, seed=0)          # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ocp.checks import check_int, check_real
from ocp.parameters import check_table, integer_in, list_of, load_preset, number_above
from ocp.problem import Problem

from .genes import GENE_NAMES, GeneBounds
from .quadrature import QuadratureRule, check_torque_change_cells
from .schedule import Schedule
from .selection import NormalizedGeometric

POPULATION_RANGE = (2, 10**7)
"""Allowed GA population sizes, wherever one is given (a preset, ``ga.optimize``, the
command's ``--population``)."""

GENERATIONS_RANGE = (1, 10**6)
"""Allowed numbers of GA generations, wherever one is given."""

GENE_KEYS: dict[str, Any] = {gene: list_of(number_above(), 2) for gene in GENE_NAMES}
"""The schema of a preset's ``[genes]`` (:func:`ocp.parameters.check_table`): one ``[low, high]``
per gene, in the units of :meth:`GeneBounds.from_ranges`."""

GA_KEYS: dict[str, Any] = {
    "population": integer_in(*POPULATION_RANGE), "generations": integer_in(*GENERATIONS_RANGE),
    "selection_q": number_above(0.0, low_open=True),
    **{name: integer_in(0) for name in (
        "arithmetic_crossover", "heuristic_crossover", "simple_crossover", "boundary_mutation",
        "multi_non_uniform_mutation", "non_uniform_mutation", "uniform_mutation")},
    "heuristic_retries": integer_in(1), "non_uniform_shape": number_above(0.0, low_open=True),
    "penalty": number_above(0.0), "quadrature_points": integer_in(1),
    "switch_width": number_above(0.0, low_open=True),
    "switch_max_window": number_above(0.0, low_open=True), "switch_detect": integer_in(2),
    "torque_change_cells": check_torque_change_cells,
    "dense_check": integer_in(2), "refine_constraint_points": integer_in(2),
    "refine_rounds": integer_in(0), "refine_max_iter": integer_in(1),
    "refine_ipopt_tol": number_above(0.0, low_open=True),
    "refine_continuation": list_of(number_above(0.0, low_open=True)),
    "refine_tolerance": number_above(0.0)}
"""The schema of a preset's ``[ga]`` (:func:`ocp.parameters.check_table`), checked by
:meth:`GASettings.preset` when it reads it (ranges that depend on other values are checked where
they meet: :class:`GASettings`, :class:`RefinementSettings`)."""


@dataclass(frozen=True)
class RefinementSettings:
    """The gene refinement's settings (:func:`ga.refine_genes`): the ``refine_*`` keys of a
    preset's ``[ga]``, validated on construction. The defaults are ``data/paper.toml``'s.

    Parameters
    ----------
    refine_constraint_points : int
        Equally spaced times on which the NLP imposes the path constraints (2 to 100 000).
    refine_rounds : int
        Most NLPs per friction smoothing, a new one where the switch structure changed (with
        the exact sign: most phase structures), 0 to 100.
    refine_max_iter : int
        Ipopt's ``max_iter`` per solve (1 to 100 000).
    refine_ipopt_tol : float
        Ipopt's ``tol`` on the scaled NLP (``J ~ 1``), in ``(0, 1)``.
    refine_continuation : tuple of float
        Friction smoothings ``ε`` [m/s] solved before the robot's own (those above it), each
        ``> 0``.
    refine_tolerance : float
        Largest constraint value ``g`` on the dense check that a successful refinement has
        [SI units of ``g``], ``> 0``.

    Raises
    ------
    ValueError
        A value out of its range, named ``refinement[key]`` with the key of ``[ga]``.
    """

    refine_constraint_points: int = 801
    refine_rounds: int = 3
    refine_max_iter: int = 500
    refine_ipopt_tol: float = 1e-7
    refine_continuation: tuple[float, ...] = (0.1, 0.01)
    refine_tolerance: float = 1e-6

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        integers = {"refine_constraint_points": (2, 100_000), "refine_rounds": (0, 100),
                    "refine_max_iter": (1, 100_000)}
        for key, (low, high) in integers.items():
            set_(self, key, check_int(f"refinement[{key!r}]", getattr(self, key), low, high))
        set_(self, "refine_ipopt_tol", check_real(
            "refinement['refine_ipopt_tol']", self.refine_ipopt_tol, 0.0, 1.0, low_open=True,
            high_open=True))
        set_(self, "refine_tolerance", check_real(
            "refinement['refine_tolerance']", self.refine_tolerance, 0.0, low_open=True))
        stages = self.refine_continuation
        if isinstance(stages, (str, bytes)) or not hasattr(stages, "__iter__"):
            raise ValueError(f"refinement['refine_continuation'] = {stages!r} is not allowed: "
                             f"a list of friction smoothings [m/s]")
        set_(self, "refine_continuation", tuple(
            check_real("refinement['refine_continuation'] entry", value, 0.0, low_open=True,
                       unit="m/s") for value in stages))

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> "RefinementSettings":
        """The settings of the :data:`REFINE_KEYS` in ``table`` (a ``[ga]`` section; its other
        keys are not the refinement's), the defaults for those it lacks."""
        return cls(**{key: table[key] for key in REFINE_KEYS if key in table})


REFINE_KEYS = tuple(spec.name for spec in dataclasses.fields(RefinementSettings))
"""The ``[ga]`` keys of the gene refinement (:class:`RefinementSettings`)."""


@dataclass(frozen=True)
class GASettings:
    """The GA's settings (paper §5, Table 1; the ``[ga]`` and ``[genes]`` of a preset).

    Parameters
    ----------
    population : int
        Population size ``P`` (2 to 10**7).
    generations : int
        ``G_max``, populations including the initial one (1 to 10**6).
    schedule : Schedule
        Operators and their counts per generation.
    selection : callable
        ``(rng, costs) -> indices``, e.g. :class:`NormalizedGeometric`.
    quadrature : QuadratureRule
        The fitness grid.
    penalty : float
        ``c`` of the constraint penalty ``C(t) = c × (violated constraints at t)``, ``>= 0``.
    gene_ranges : mapping
        ``[low, high]`` per gene in the step's units (``[genes]`` of a preset: ``x`` in ``L``,
        ``t`` in ``T``, ``ẋ0`` in ``L/T``, ``y0`` in m, ``k`` in 1).
    bounds : GeneBounds, optional
        A gene box in SI units used as it is instead of ``gene_ranges`` (it must fit the step).
    dense_check : int
        Samples of the final constraint check that decides ``success``.
    refinement : RefinementSettings or mapping
        The gene refinement's settings; a mapping of some of :data:`REFINE_KEYS` is read as
        :class:`RefinementSettings` (the defaults for the others).
    name : str
        The preset the settings were read from (recorded in every result).
    """

    population: int
    generations: int
    schedule: Schedule
    selection: Callable[..., Any]
    quadrature: QuadratureRule
    penalty: float
    gene_ranges: Mapping[str, Any]
    bounds: GeneBounds | None = None
    dense_check: int = 4001
    refinement: RefinementSettings = field(default_factory=RefinementSettings)
    name: str = "paper"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "population", check_int("population", self.population, *POPULATION_RANGE))
        set_(self, "generations", check_int("generations", self.generations,
                                            *GENERATIONS_RANGE))
        if not isinstance(self.schedule, Schedule):
            raise ValueError(f"schedule = {self.schedule!r} is not allowed: pass a ga.Schedule")
        if not callable(self.selection):
            raise ValueError(f"selection = {self.selection!r} is not allowed: pass a callable "
                             f"(rng, costs) -> indices, e.g. ga.NormalizedGeometric(q)")
        if not isinstance(self.quadrature, QuadratureRule):
            raise ValueError(f"quadrature = {self.quadrature!r} is not allowed: pass a "
                             f"ga.QuadratureRule")
        set_(self, "penalty", check_real("penalty", self.penalty, 0.0, np.inf, high_open=True))
        if self.bounds is not None and not isinstance(self.bounds, GeneBounds):
            raise ValueError(f"bounds = {self.bounds!r} is not allowed: pass a ga.GeneBounds "
                             f"or None")
        missing = [gene for gene in GENE_NAMES if gene not in self.gene_ranges]
        if missing:
            raise ValueError(f"gene_ranges is missing {missing}: it needs one [low, high] per "
                             f"gene of {GENE_NAMES}")
        for gene in GENE_NAMES:
            pair = self.gene_ranges[gene]
            try:
                low, high = (float(v) for v in pair)
            except (TypeError, ValueError):
                low, high = math.nan, math.nan
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ValueError(f"gene_ranges[{gene!r}] = {pair!r} is not allowed: a pair "
                                 f"[low, high] of finite numbers with low <= high")
        set_(self, "dense_check", check_int("dense_check", self.dense_check, 2))
        if isinstance(self.refinement, Mapping):
            unknown = sorted(set(self.refinement) - set(REFINE_KEYS))
            if unknown:
                raise ValueError(f"refinement keys {unknown} are not known: use {REFINE_KEYS}")
            set_(self, "refinement", RefinementSettings.from_table(self.refinement))
        elif not isinstance(self.refinement, RefinementSettings):
            raise ValueError(f"refinement = {self.refinement!r} is not allowed: pass a "
                             f"ga.RefinementSettings or a mapping of {REFINE_KEYS}")

    @classmethod
    def preset(cls, name: str = "paper", **changes: Any) -> "GASettings":
        """The settings of ``data/<name>.toml`` (its ``[ga]`` and ``[genes]``).

        Parameters
        ----------
        name : str
            Preset file stem (``"paper"``, ``"consistent"``).
        **changes
            Settings to use instead (``population=40``, ``penalty=100.0`` ...).

        Returns
        -------
        GASettings
        """
        table = load_preset(name)
        check_table("genes", table.get("genes", {}), GENE_KEYS, name)
        check_table("ga", table.get("ga", {}), GA_KEYS, name)
        config = table["ga"]
        fields = dict(
            population=int(config["population"]), generations=int(config["generations"]),
            schedule=Schedule.gaot(section=config),
            selection=NormalizedGeometric(float(config["selection_q"])),
            quadrature=QuadratureRule.from_config(config), penalty=float(config["penalty"]),
            gene_ranges=dict(table["genes"]), dense_check=int(config["dense_check"]),
            refinement=RefinementSettings.from_table(config), name=name)
        return cls(**{**fields, **changes})

    def replace(self, **changes: Any) -> "GASettings":
        """A copy with some settings changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def require_integral_torque_change(self, where: str) -> None:
        """Refuse settings whose ``J_TC`` is the finite difference, where the GA's ``J_TC``
        must be the one the collocation integrates (``where`` names the caller).

        Raises
        ------
        ValueError
            ``quadrature.torque_change_cells`` is not 0.
        """
        cells = self.quadrature.torque_change_cells
        if cells:
            raise ValueError(f"quadrature.torque_change_cells = {cells} (GA settings "
                             f"{self.name!r}) is not allowed in {where}: it compares the GA's "
                             f"J_TC with the collocation's integral; use 0 (the integral)")

    def bounds_for(self, problem: Problem) -> GeneBounds:
        """The gene box of ``problem``: :attr:`bounds`, or :attr:`gene_ranges` scaled to its step
        (``y0 = height``, ``k1 = k2 = 1`` fixed for a constant height)."""
        if self.bounds is not None:
            return self.bounds
        return GeneBounds.from_ranges(self.gene_ranges, problem.step, problem.height)


__all__ = ["GA_KEYS", "GENERATIONS_RANGE", "GENE_KEYS", "POPULATION_RANGE", "REFINE_KEYS", "GASettings",
           "RefinementSettings"]
