"""A preset read once: the comparison's settings and the study they make with the problem and GA.

``compare.reproduce``, ``compare.crossvalidate``, the comparison, the sensitivity study, the
calibration and the gait library take a :class:`Study` (or the pieces of it they need): the
preset file is read at the edge (:meth:`Study.preset`, the ``biped`` command) and nowhere
below.

>>> from compare.settings import Study
>>> study = Study.preset("consistent")          # data/consistent.toml, read once
>>> study.comparison.starts, study.comparison.torque_change_baseline
(2, 'constant_torque')
>>> study.problem.friction_sign, study.ga.gene_ranges["y0"]
('exact', [0.1, 0.398])
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import ga
import ocp
from ocp.checks import check_choice, check_flag, check_int, check_real, shown
from ga.genes import GENE_NAMES
from ga.settings import GENE_KEYS
from ocp.collocation import MAX_CONSTRAINT_POINTS
from ocp.parameters import (ANY_NAME, COSTS, FRICTION_MODELS, check_table, integer_in, list_of,
                            load_preset, number_above, one_of, text_value)

TORQUE_CHANGE_BASELINES = ("own", "ga_polynomial", "constant_torque")
"""``[comparison] torque_change_baseline``: each method's own minimum-TC run (the paper's
problem); the GA's minimum-TC polynomial for both; or, for both, the cheapest walk of zero
torque change (:func:`ocp.constant_torque.constant_torque_walk`, docs/model.md §11: the
well-posed minimum-TC reference of the consistent problem, whose free minimum TC is a family)."""


COMPARISON_KEYS: dict[str, Any] = {
    "heights": list_of(number_above(0.0, low_open=True)),
    "paper_reduction_vs_torque_change": number_above(),
    "paper_reduction_vs_constant_height": number_above(),
    "paper_best_height": number_above(0.0, low_open=True),
    "starts": integer_in(1), "torque_change_baseline": text_value,
    "free_continuation_paths": list_of(list_of(number_above(0.0, low_open=True))),
    "crossval_costs": list_of(one_of(COSTS)),
    "crossval_constraint_points": integer_in(0),
    "sensitivity_friction": list_of(one_of(FRICTION_MODELS)),
    "sensitivity_pinion_radius": list_of(number_above(0.0, low_open=True)),
    "refine_runs": check_flag,
    "gene_ranges": {ANY_NAME: GENE_KEYS}}
"""The schema of a preset's ``[comparison]`` (:func:`ocp.parameters.check_table`), checked by
:meth:`ComparisonSettings.from_table` before the settings are built (which check the ranges that
depend on other values)."""


def _numbers(name: str, value: Any, low: float = 0.0) -> tuple[float, ...]:
    """A sequence of finite numbers above ``low`` (open), as a tuple of float."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"{name} = {shown(value)} is not allowed: a list of numbers > {low:g}")
    return tuple(check_real(f"{name}[{i}]", item, low, low_open=True)
                 for i, item in enumerate(value))


def _choices(name: str, value: Any, allowed: tuple[str, ...]) -> tuple[str, ...]:
    """A sequence of strings, each one of ``allowed``, as a tuple."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"{name} = {shown(value)} is not allowed: a list of {allowed}")
    return tuple(check_choice(f"{name}[{i}]", item, allowed) for i, item in enumerate(value))


def _gene_ranges(name: str, value: Any) -> dict[str, dict[str, list[float]]]:
    """Variant name → gene → ``[low, high]``, each gene one of :data:`GENE_NAMES`."""
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} = {shown(value)} is not allowed: a table of variants, each a "
                         f"table gene = [low, high]")
    variants = {}
    for variant, genes in value.items():
        if not isinstance(variant, str) or not isinstance(genes, Mapping):
            raise ValueError(f"{name}[{variant!r}] = {shown(genes)} is not allowed: a table "
                             f"gene = [low, high]")
        ranges = {}
        for gene, bounds in genes.items():
            check_choice(f"{name}[{variant!r}] gene", gene, GENE_NAMES)
            low, high = _pair(f"{name}[{variant!r}][{gene!r}]", bounds)
            ranges[gene] = [low, high]
        variants[variant] = ranges
    return variants


def _pair(name: str, value: Any) -> tuple[float, float]:
    """``[low, high]``: two finite numbers, ``low <= high``."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2:
        raise ValueError(f"{name} = {shown(value)} is not allowed: a list [low, high]")
    low, high = (check_real(f"{name}[{i}]", item) for i, item in enumerate(value))
    if low > high:
        raise ValueError(f"{name} = {shown(list(value))} is not allowed: low <= high")
    return low, high


@dataclass(frozen=True, kw_only=True)
class ComparisonSettings:
    """The ``[comparison]`` section of a preset (docs/model.md §7), validated on construction.

    Parameters
    ----------
    heights : sequence of float
        The constant heights [m] of the comparison, each > 0 (the problem checks them against
        the leg's reach when a run is built).
    paper_reduction_vs_torque_change, paper_reduction_vs_constant_height : float
        The paper's reductions of ``J_CE`` by minimum CE against minimum TC and against the
        best constant height [1] (0.30 and 0.24), printed beside ours.
    paper_best_height : float
        The paper's cheapest constant height [m], > 0.
    starts : int
        Starts of each free collocation run, at least 1 (the default walk, the GA's optimum,
        then spread heights).
    free_continuation_paths : sequence of sequences of float
        Further continuations on ``ε`` [m/s] of each free collocation run
        (:attr:`ocp.DirectCollocation.continuation_paths`), each ending at the robot's ``ε``.
    torque_change_baseline : {"own", "ga_polynomial", "constant_torque"}
        The baseline of the reductions against TC (:data:`TORQUE_CHANGE_BASELINES`).
    crossval_costs : sequence of {"energy", "torque_change"}
        The optima cross-validated by :func:`compare.reproduce`.
    crossval_constraint_points : int
        Interior points per interval where the cross-validation's free collocation imposes the
        path constraints, 0 to :data:`ocp.collocation.MAX_CONSTRAINT_POINTS`.
    sensitivity_friction : sequence of {"paper", "joint", "none"}
        Friction arguments of the sensitivity study.
    sensitivity_pinion_radius : sequence of float
        Pinion radii [m] of the sensitivity study, each > 0.
    refine_runs : bool
        Also refine the GA's minimum-CE and constant-height runs (``ga.refine_genes``).
    gene_ranges : mapping
        Alternative gene ranges of the sensitivity study: variant name → gene → ``[low,
        high]`` in the units of ``[genes]`` (each replaces entries of the GA's gene ranges).

    Raises
    ------
    ValueError
        Naming the field, its value and what is allowed.
    """

    heights: tuple[float, ...]
    paper_reduction_vs_torque_change: float
    paper_reduction_vs_constant_height: float
    paper_best_height: float
    starts: int = 1
    torque_change_baseline: str = "own"
    free_continuation_paths: tuple[tuple[float, ...], ...] = ()
    crossval_costs: tuple[str, ...] = COSTS
    crossval_constraint_points: int = 8
    sensitivity_friction: tuple[str, ...] = ()
    sensitivity_pinion_radius: tuple[float, ...] = ()
    refine_runs: bool = False
    gene_ranges: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "heights", _numbers("heights", self.heights))
        if not self.heights:
            raise ValueError("heights = () is not allowed: at least one constant height [m]")
        for name in ("paper_reduction_vs_torque_change", "paper_reduction_vs_constant_height"):
            set_(self, name, check_real(name, getattr(self, name)))
        set_(self, "paper_best_height", check_real("paper_best_height", self.paper_best_height,
                                                   0.0, low_open=True, unit="m"))
        set_(self, "starts", check_int("starts", self.starts, 1))
        set_(self, "free_continuation_paths",
             tuple(_numbers(f"free_continuation_paths[{k}]", path)
                   for k, path in enumerate(self.free_continuation_paths)))
        check_choice("torque_change_baseline", self.torque_change_baseline,
                     TORQUE_CHANGE_BASELINES)
        set_(self, "crossval_costs", _choices("crossval_costs", self.crossval_costs, COSTS))
        set_(self, "crossval_constraint_points",
             check_int("crossval_constraint_points", self.crossval_constraint_points, 0,
                       MAX_CONSTRAINT_POINTS))
        set_(self, "sensitivity_friction", _choices("sensitivity_friction",
                                                    self.sensitivity_friction, FRICTION_MODELS))
        set_(self, "sensitivity_pinion_radius",
             _numbers("sensitivity_pinion_radius", self.sensitivity_pinion_radius))
        set_(self, "refine_runs", check_flag("refine_runs", self.refine_runs))
        set_(self, "gene_ranges", _gene_ranges("gene_ranges", self.gene_ranges))

    @classmethod
    def preset(cls, name: str = "paper", **changes: Any) -> "ComparisonSettings":
        """The ``[comparison]`` of ``data/<name>.toml``; keyword arguments override fields.

        Raises
        ------
        ValueError
            As :func:`ocp.parameters.load_preset`; a value not allowed here, as
            ``"[comparison] of preset 'name': <field> = <value> is not allowed: ..."``.
        """
        return cls.from_table(load_preset(name).get("comparison", {}), name, **changes)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], name: str = "paper", **changes: Any
                   ) -> "ComparisonSettings":
        """From a ``[comparison]`` table (TOML keys as the fields) of preset ``name``, its keys
        checked first (:data:`COMPARISON_KEYS`)."""
        unknown = sorted(set(table) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise ValueError(f"[comparison] of preset {name!r} has unknown keys {unknown}")
        check_table("comparison", dict(table), COMPARISON_KEYS, name)
        try:
            return cls(**{**table, **changes})
        except TypeError as error:                     # a field without a value
            raise ValueError(f"[comparison] of preset {name!r}: {error}") from None
        except ValueError as error:
            raise ValueError(f"[comparison] of preset {name!r}: {error}") from None

    def replace(self, **changes: Any) -> "ComparisonSettings":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def sensitivity_configurations(self) -> int:
        """Rows of the sensitivity study: friction × pinion radius, and the gene variants."""
        return (len(self.sensitivity_friction) * len(self.sensitivity_pinion_radius)
                + len(self.gene_ranges))


def _digest(table: Any) -> str:
    """SHA-256 of a table's JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(table, sort_keys=True, default=str).encode()).hexdigest()


@dataclass(frozen=True)
class Study:
    """One preset read once: the problem, the GA's settings and the comparison's.

    Parameters
    ----------
    name : str
        The preset's name, a label written into results files as provenance (``Comparison.preset``,
        ``ga.Result.preset`` through :attr:`ga.GASettings.name`, which must equal it, a
        calibration's or a library's ``preset``); nothing below the edge reopens the file by it.
    problem : ocp.Problem
        The problem: robot, step, periodicity and friction sign (cost and height are set per
        run).
    ga : ga.GASettings
        The GA's settings (``[ga]`` and ``[genes]``), also of the refinement and CMA-ES.
    comparison : ComparisonSettings
        The ``[comparison]`` section.
    digest : str
        SHA-256 of the preset's content (a calibration resumes only on the same problem);
        :meth:`preset` sets it; for a study built by hand, :attr:`content_digest` digests its
        fields instead.

    Raises
    ------
    ValueError
        A field of the wrong type, or ``ga.name`` not ``name``, naming it.
    """

    name: str
    problem: ocp.Problem
    ga: ga.GASettings
    comparison: ComparisonSettings
    digest: str = field(default="", compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ValueError(f"name = {shown(self.name)} is not allowed: a string")
        kinds = {"problem": ocp.Problem, "ga": ga.GASettings, "comparison": ComparisonSettings}
        for name, kind in kinds.items():
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} = {getattr(self, name)!r:.80} is not allowed: pass a "
                                 f"{kind.__module__.split('.')[0]}.{kind.__name__}")
        if self.ga.name != self.name:
            raise ValueError(f"ga.name = {self.ga.name!r} is not allowed: the study's name "
                             f"{self.name!r} (its GA runs record it as their preset)")

    @classmethod
    def preset(cls, name: str = "paper") -> "Study":
        """The study of ``data/<name>.toml``: :meth:`ocp.Problem.preset`,
        :meth:`ga.GASettings.preset` and :meth:`ComparisonSettings.preset` of it.

        Raises
        ------
        ValueError
            As :func:`ocp.parameters.load_preset` and the three constructors.
        """
        table = load_preset(name)
        return cls(name, ocp.Problem.preset(name), ga.GASettings.preset(name),
                   ComparisonSettings.from_table(table.get("comparison", {}), name),
                   _digest(table))

    def replace(self, **changes: Any) -> "Study":
        """A copy with some fields changed (validated again; the digest kept only when none of
        ``problem``, ``ga``, ``comparison`` changes)."""
        if not changes.keys().isdisjoint({"problem", "ga", "comparison"}):
            changes.setdefault("digest", "")
        return dataclasses.replace(self, **changes)

    def with_problem(self, **changes: Any) -> "Study":
        """A copy whose problem has some fields changed (``robot=..., step=...``)."""
        return self.replace(problem=self.problem.replace(**changes))

    @property
    def content_digest(self) -> str:
        """:attr:`digest`, or for a study built by hand the SHA-256 of its fields' repr."""
        if self.digest:
            return self.digest
        return _digest(repr((self.name, self.problem, self.ga, self.comparison)))


def check_study(name: str, value: Any, optional: bool = False) -> Any:
    """``value`` when it is a :class:`Study` (or ``None`` where ``optional``), else a
    ``ValueError`` naming ``name``: the first check of every entry that takes a study."""
    if isinstance(value, Study) or (optional and value is None):
        return value
    raise ValueError(f"{name} = {value!r:.80} is not allowed: pass a compare.Study "
                     f"(compare.Study.preset(name), .with_problem(step=..., robot=...))"
                     + (" or None" if optional else ""))


def gene_ranges_with(settings: ga.GASettings, ranges: Mapping[str, Any] | None
                     ) -> dict[str, Any]:
    """The GA's gene ranges with some entries replaced (a sensitivity variant)."""
    section = dict(settings.gene_ranges)
    section.update(ranges or {})
    return section


__all__ = ["COMPARISON_KEYS", "TORQUE_CHANGE_BASELINES", "ComparisonSettings", "check_study", "Study", "gene_ranges_with"]
