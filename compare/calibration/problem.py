"""The calibration problem: what is searched and how one parameter set is scored.

The paper's observables (``data/observables.toml``, :class:`Observable`) and the values it does
not publish (``data/calibration.toml``, :class:`Unknowns`); :func:`evaluate_set` runs the GA
runs of the comparison for one set of those values, :func:`observed` turns them into the
observables, and :func:`residuals` and :func:`distance` score them against the paper. The
search over these sets is the study of ``compare/calibration/study.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import ga
import ocp

from ..reproduction import height_name
from ..settings import Study

RAW_FIELDS = ("energy", "torque_change", "penalty", "height_min", "height_max", "peak_torque",
              "converged_generation", "success", "wall_time")
"""What an evaluation returns per seed and run (shape ``(seeds, runs)`` each)."""

PHASES = ("design", "local")

SCORED = ("torque_change_cells", "penalty_in_j")
"""Discrete unknowns scored on every evaluation instead of searched: ``penalty_in_j`` changes
only how the runs' J is read, ``torque_change_cells`` only the minimum-TC run (one run per
choice). Each combination of their choices is a *reading* of the evaluation
(:meth:`Unknowns.readings`, ``penalty_in_j`` the faster index)."""


def torque_change_run(cells: int) -> str:
    """The name of the minimum-TC run whose ``J_TC`` is the integral (``cells = 0``) or the
    finite difference on ``cells`` cells (:attr:`ga.QuadratureRule.torque_change_cells`)."""
    return "torque_change" if int(cells) == 0 else f"torque_change_difference{int(cells)}"


def run_names(heights: Sequence[float], torque_change_cells: Sequence[int] = (0,)) -> list[str]:
    """The runs of an evaluation, in order: minimum CE, minimum TC for each way of computing
    ``J_TC``, then each constant height."""
    return (["energy"] + [torque_change_run(c) for c in torque_change_cells]
            + [height_name(h) for h in heights])


# ---------------------------------------------------------------- the data files


@dataclass(frozen=True)
class Observable:
    """One number the paper reports (``data/observables.toml``).

    Attributes
    ----------
    name : str
    paper : float
        The paper's value [``unit``].
    tolerance : float
        The residual's unit [``unit``], > 0.
    weight : float
        Weight in the distance, > 0.
    kind : {"equal", "at_most"}
        ``"equal"``: ``r = (ours − paper) / tolerance``; ``"at_most"``: only an excess counts.
    unit, description, source : str
        Where in the paper it is read from (``source``).
    """

    name: str
    paper: float
    tolerance: float
    weight: float
    kind: str
    unit: str
    description: str
    source: str


KINDS = ("equal", "at_most")


def _positive(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
            or not math.isfinite(value):
        raise ValueError(f"{where} = {value!r} is not allowed: a finite number > 0")
    return float(value)


def load_observables(name: str = "observables") -> tuple[Observable, ...]:
    """The paper's observables from ``data/<name>.toml``, checked.

    Raises
    ------
    ValueError
        A tolerance or weight that is not a finite number > 0, or a kind not in :data:`KINDS`,
        naming the observable.
    """
    table = ocp.parameters.load_preset(name)
    observables = []
    for key, entry in table.items():
        kind = entry.get("kind", "equal")
        if kind not in KINDS:
            raise ValueError(f"[{key}] kind = {kind!r} is not allowed: one of {KINDS}")
        observables.append(Observable(
            key, float(entry["paper"]), _positive(f"[{key}] tolerance", entry["tolerance"]),
            _positive(f"[{key}] weight", entry["weight"]), kind, str(entry.get("unit", "")),
            str(entry.get("description", "")), str(entry["source"])))
    return tuple(observables)


@dataclass(frozen=True)
class Unknown:
    """One continuous unknown: a range in ``data/calibration.toml``."""

    name: str
    low: float
    high: float
    scale: str = "linear"
    integer: bool = False
    unit: str = ""
    reason: str = ""

    def value(self, unit: float) -> float:
        """The value at ``unit`` in [0, 1] of the range (log or linear; rounded if integer)."""
        unit = min(max(float(unit), 0.0), 1.0)
        if self.scale == "log":
            value = self.low * (self.high / self.low) ** unit
        else:
            value = self.low + unit * (self.high - self.low)
        return float(round(value)) if self.integer else float(value)


@dataclass(frozen=True)
class Unknowns:
    """The search space: continuous ranges, discrete choices and the study's settings."""

    continuous: tuple[Unknown, ...]
    discrete: dict[str, tuple[Any, ...]]
    study: dict[str, Any]

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the continuous unknowns, in column order."""
        return tuple(u.name for u in self.continuous)

    def combinations(self) -> list[dict[str, Any]]:
        """The discrete choices that are searched (all but the :data:`SCORED` ones)."""
        return _product([k for k in self.discrete if k not in SCORED], self.discrete)

    def readings(self) -> list[dict[str, Any]]:
        """The choices of the :data:`SCORED` unknowns scored on every evaluation."""
        return _product([k for k in SCORED if k in self.discrete], self.discrete)

    @property
    def torque_change_cells(self) -> tuple[int, ...]:
        """The ways of computing ``J_TC`` each evaluation runs (``(0,)``: the integral only)."""
        return tuple(int(c) for c in self.discrete.get("torque_change_cells", (0,)))

    def decode(self, unit: Sequence[float], combination: int) -> dict[str, Any]:
        """The parameter set at ``unit`` (one coordinate per continuous unknown)."""
        values: dict[str, Any] = {u.name: u.value(x) for u, x in zip(self.continuous, unit)}
        values.update(self.combinations()[combination])
        return values


def _product(keys: Sequence[str], choices: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    combos: list[dict[str, Any]] = [{}]
    for key in keys:
        combos = [{**c, key: choice} for c in combos for choice in choices[key]]
    return combos


_SCALES = ("linear", "log")


def load_unknowns(name: str = "calibration") -> Unknowns:
    """The unknowns and the study's settings from ``data/<name>.toml``, checked.

    Raises
    ------
    ValueError
        A range with ``low >= high``, a log range not above 0, an unknown scale, a discrete
        unknown without choices or with one twice, or a ``torque_change_cells`` choice that is
        not 0 or 2 to :data:`ga.quadrature.TORQUE_CHANGE_CELLS_MAX`, naming it.
    """
    table = ocp.parameters.load_preset(name)
    continuous = []
    for key, entry in table["continuous"].items():
        low, high = float(entry["low"]), float(entry["high"])
        scale = entry.get("scale", "linear")
        if scale not in _SCALES:
            raise ValueError(f"[continuous.{key}] scale = {scale!r} is not allowed: {_SCALES}")
        if not (math.isfinite(low) and math.isfinite(high) and low < high) or \
                (scale == "log" and low <= 0):
            raise ValueError(f"[continuous.{key}] range [{low!r}, {high!r}] is not allowed: "
                             f"finite, low < high (and low > 0 on a log scale)")
        continuous.append(Unknown(key, low, high, scale, bool(entry.get("integer", False)),
                                  str(entry.get("unit", "")), str(entry.get("reason", ""))))
    discrete = {}
    for key, choices in table["discrete"].items():
        if not isinstance(choices, list) or not choices:
            raise ValueError(f"[discrete] {key} = {choices!r} is not allowed: a list of choices")
        if len(set(map(repr, choices))) < len(choices):
            raise ValueError(f"[discrete] {key} = {choices!r} is not allowed: a choice twice")
        if key == "torque_change_cells":
            for choice in choices:
                ga.quadrature.check_torque_change_cells(f"[discrete] {key} choice", choice)
        discrete[key] = tuple(choices)
    return Unknowns(tuple(continuous), discrete, dict(table["study"]))


# ---------------------------------------------------------------- one evaluation (a worker job)


RISE_MAX = 0.1
"""The paper's rule (§6): a waypoint lies at most 0.1 m above ``y0``, i.e. ``k <= 1 + 0.1 / y0``
[m]; the half-width of the ``k`` box is clipped to ``RISE_MAX / y0_max``."""


def k_halfwidth(values: dict[str, Any]) -> float:
    """The half-width of the ``k1``, ``k2`` box of a set: its ``k_halfwidth``, at most what keeps
    the waypoints within :data:`RISE_MAX` of the highest ``y0``."""
    return min(float(values["k_halfwidth"]), RISE_MAX / float(values["y0_max"]))


def _gene_section(values: dict[str, Any], gene_ranges: Any) -> dict[str, Any]:
    section = dict(gene_ranges)
    section["y0"] = [section["y0"][0], values["y0_max"]]
    section["xd0"] = [section["xd0"][0], values["xd0_max"]]
    width = k_halfwidth(values)
    section["k1"] = section["k2"] = [1.0 - width, 1.0 + width]
    return section


def evaluate_set(study: Study, values: dict[str, Any], seeds: tuple[int, ...],
                 heights: tuple[float, ...], generations: int | None = None,
                 torque_change_cells: tuple[int, ...] = (0,)) -> dict[str, np.ndarray]:
    """The GA runs of the comparison for one parameter set (a picklable worker job).

    Parameters
    ----------
    study : Study
        The problem the unknowns change (its step, robot and periodicity) and the GA's settings
        (its gene ranges, the box the set's ``y0``, ``xd0`` and ``k`` ranges replace).
    values : dict
        A parameter set (:meth:`Unknowns.decode`): ``pinion_radius`` [m],
        ``friction_smoothing`` [m/s], ``y0_max`` [m], ``xd0_max`` [L/T], ``k_halfwidth``,
        ``penalty``, ``population``, ``friction``, ``friction_sign``.
    seeds : tuple of int
        GA seeds.
    heights : tuple of float
        Constant heights [m].
    generations : int, optional
        GA generations (default the study's ``ga.generations``, the paper's 50).
    torque_change_cells : tuple of int
        One minimum-TC run for each: ``J_TC`` the integral (0) or the finite difference on that
        many cells (:attr:`ga.QuadratureRule.torque_change_cells`).

    Returns
    -------
    dict of str to ndarray, shape (len(seeds), runs)
        :data:`RAW_FIELDS`, runs in the order of :func:`run_names`: ``energy``
        [N² m² s] and ``torque_change`` [N² m²/s] of the best individual, its ``penalty``
        (½∫C dt), ``height_min``/``height_max`` [m] and ``peak_torque`` [N m] on 401 samples,
        ``converged_generation`` (1 % of the final best), ``success``, ``wall_time`` [s].
    """
    step = study.problem.step
    robot = study.problem.robot.replace(pinion_radius=values["pinion_radius"],
                                        friction=values["friction"],
                                        friction_smoothing=values["friction_smoothing"])
    section = _gene_section(values, study.ga.gene_ranges)
    counts = {} if generations is None else {"generations": generations}
    cases = ([("energy", None, 0)] + [("torque_change", None, c) for c in torque_change_cells]
             + [("energy", h, 0) for h in heights])
    raw = {name: np.zeros((len(seeds), len(cases))) for name in RAW_FIELDS}
    for i, seed in enumerate(seeds):
        for j, (cost, height, cells) in enumerate(cases):
            problem = study.problem.replace(robot=robot, cost=cost, height=height,
                                            friction_sign=values["friction_sign"])
            quadrature = dataclasses.replace(study.ga.quadrature, torque_change_cells=int(cells))
            settings = study.ga.replace(
                population=int(values["population"]), **counts, quadrature=quadrature,
                bounds=ga.GeneBounds.from_ranges(section, step, height),
                penalty=float(values["penalty"]))
            result = ga.optimize(problem, settings, seed=int(seed))
            samples = result.sample(401)
            row = {"energy": result.energy, "torque_change": result.torque_change,
                   "penalty": result.penalty, "height_min": samples["y"].min(),
                   "height_max": samples["y"].max(),
                   "peak_torque": max(np.abs(samples["ankle_torque"]).max(),
                                      np.abs(samples["prismatic_torque"]).max()),
                   "converged_generation": result.converged_generation(),
                   "success": float(result.success), "wall_time": result.wall_time}
            for name, value in row.items():
                raw[name][i, j] = value
    return raw


def observed(raw: dict[str, np.ndarray], names: Sequence[str], penalty_in_j: bool,
             torque_change_cells: int = 0) -> dict[str, float]:
    """The observables of one evaluation, the median over its seeds (:func:`per_seed`).

    Returns
    -------
    dict of str to float
        One value per observable of ``data/observables.toml``.
    """
    return {name: float(np.median(value))
            for name, value in per_seed(raw, names, penalty_in_j, torque_change_cells).items()}


def per_seed(raw: dict[str, np.ndarray], names: Sequence[str], penalty_in_j: bool,
             torque_change_cells: int = 0) -> dict[str, np.ndarray]:
    """The observables of one evaluation for each of its seeds (their spread over the seeds).

    Parameters
    ----------
    raw : dict of str to ndarray, shape (seeds, runs)
        :func:`evaluate_set`'s result.
    names : sequence of str
        The run names (:func:`run_names`: ``energy``, ``torque_change``, ``height_100mm`` ...),
        columns of ``raw``.
    penalty_in_j : bool
        Add each run's ½∫C dt to its J_CE (the paper's J of eq. 10).
    torque_change_cells : int
        Which minimum-TC run is the paper's: ``J_TC`` its integral (0) or its finite difference
        on that many cells (the run :func:`torque_change_run` names).

    Returns
    -------
    dict of str to ndarray, shape (seeds,)
        One array per observable of ``data/observables.toml``.
    """
    j = raw["energy"] + (raw["penalty"] if penalty_in_j else 0.0)
    column = {name: k for k, name in enumerate(names)}
    heights = [k for k, name in enumerate(names) if name.startswith("height_")]
    ce, tc = column["energy"], column[torque_change_run(torque_change_cells)]
    hundred = column[height_name(0.1)]
    by_height = j[:, heights]
    values = {
        "reduction_vs_torque_change": 1.0 - j[:, ce] / j[:, tc],
        "reduction_vs_100mm": 1.0 - j[:, ce] / j[:, hundred],
        "excess_of_100mm": j[:, hundred] / by_height.min(axis=1) - 1.0,
        "height_order_discordance": np.mean(np.diff(by_height, axis=1) < 0, axis=1),
        "ce_height_min": raw["height_min"][:, ce], "ce_height_max": raw["height_max"][:, ce],
        "tc_height_min": raw["height_min"][:, tc], "tc_height_max": raw["height_max"][:, tc],
        "peak_torque": np.maximum(raw["peak_torque"][:, ce], raw["peak_torque"][:, tc]),
        "converged_generation": raw["converged_generation"][:, ce],
    }
    return {name: np.asarray(value, dtype=float) for name, value in values.items()}


def residuals(values: dict[str, float], observables: Sequence[Observable]) -> np.ndarray:
    """``r_i`` of each observable: ``(ours − paper) / tolerance``, only the excess for
    ``"at_most"``.

    Raises
    ------
    ValueError
        An observable missing from ``values``, naming it.
    """
    out = np.empty(len(observables))
    for i, item in enumerate(observables):
        if item.name not in values:
            raise ValueError(f"values has no observable {item.name!r}: it needs every one of "
                             f"{[o.name for o in observables]}")
        gap = float(values[item.name]) - item.paper
        out[i] = (max(gap, 0.0) if item.kind == "at_most" else gap) / item.tolerance
    return out


def distance(residual: Sequence[float] | np.ndarray,
             weights: Sequence[float] | np.ndarray) -> float:
    """``D = sqrt(Σ w_i r_i² / Σ w_i)``: the weighted root mean square of the residuals.

    Raises
    ------
    ValueError
        Residuals and weights of different lengths, or a weight not > 0.
    """
    r, w = np.asarray(residual, dtype=float), np.asarray(weights, dtype=float)
    if r.shape != w.shape or r.ndim != 1:
        raise ValueError(f"residual and weights must be 1-D of one length, got shapes "
                         f"{r.shape} and {w.shape}")
    if not np.all(w > 0):
        raise ValueError(f"weights = {w.tolist()} are not allowed: every weight > 0")
    return float(np.sqrt(np.sum(w * r**2) / np.sum(w)))


__all__ = ["KINDS", "Observable", "PHASES", "RAW_FIELDS", "RISE_MAX", "SCORED", "Unknown",
           "Unknowns", "distance", "evaluate_set", "k_halfwidth", "load_observables",
           "load_unknowns", "observed", "per_seed", "residuals", "run_names",
           "torque_change_run"]
