"""Robot and step parameters, loaded from the preset file in ``data/``.

Every number of the paper's preset lives in ``data/paper.toml`` and nowhere else; the dataclasses
here validate values on construction and hand them to the symbolic model as one vector.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from .checks import as_real, check_choice, check_flag, check_int, check_real, shown

FRICTION_MODELS = ("paper", "joint", "none")
"""Coulomb friction arguments: ``"paper"`` sgn(ẏ cos θ) as printed, ``"joint"`` sgn(l̇), ``"none"``."""

COSTS = ("energy", "torque_change")
"""The two costs: ``J_CE = ½ ∫ (τ² + τ_f²) dt`` and ``J_TC = ½ ∫ (τ̇² + τ̇_f²) dt`` (docs/model.md §3)."""

_COST_WEIGHTS = {"energy": (1.0, 0.0), "torque_change": (0.0, 1.0)}


def weighted_cost(energy: float = 1.0, torque_change: float = 0.0) -> str:
    """The cost ``w_CE J_CE + w_TC J_TC`` by name: ``"1.0*energy+0.01*torque_change"``.

    Parameters
    ----------
    energy, torque_change : float
        The weights ``w_CE`` [1] and ``w_TC`` [s²], ``>= 0`` and not both 0.

    Returns
    -------
    str
        A cost every method takes (:class:`ocp.Problem`'s ``cost``); stored in results files as
        it is and read back by :func:`cost_weights`.
    """
    a = check_real("energy", energy, 0.0, math.inf, high_open=True)
    b = check_real("torque_change", torque_change, 0.0, math.inf, high_open=True)
    if a == 0 and b == 0:
        raise ValueError("energy = 0 and torque_change = 0 is not allowed: give a positive weight")
    return f"{a!r}*energy+{b!r}*torque_change"


def cost_weights(cost: str) -> tuple[float, float]:
    """``(w_CE, w_TC)``: the objective ``w_CE J_CE + w_TC J_TC`` that minimizes ``cost``.

    Parameters
    ----------
    cost : str
        One of :data:`COSTS`, or a weighted cost of :func:`weighted_cost`.

    Returns
    -------
    tuple of float
        ``(1, 0)`` for ``"energy"``, ``(0, 1)`` for ``"torque_change"``.

    Raises
    ------
    ValueError
        Naming the cost and what is allowed.
    """
    if isinstance(cost, str) and cost in _COST_WEIGHTS:
        return _COST_WEIGHTS[cost]
    try:
        first, second = cost.split("+")
        a, energy = first.split("*")
        b, torque_change = second.split("*")
        if (energy, torque_change) != ("energy", "torque_change"):
            raise ValueError
        weights = float(a), float(b)
        if weighted_cost(*weights) != cost:
            raise ValueError
    except (AttributeError, ValueError):
        raise ValueError(f"cost = {shown(cost)} is not allowed: use one of {COSTS} or "
                         f"ocp.parameters.weighted_cost(w_CE, w_TC)") from None
    return weights


def objective_of(cost: str, energy: Any, torque_change: Any, custom: Any = None) -> Any:
    """The minimized ``J`` of ``cost``: ``custom``, the integral of the problem's own
    :class:`ocp.terms.Integrand`, when it is given; else ``w_CE J_CE + w_TC J_TC``
    (:func:`cost_weights`), ``energy`` itself for ``"energy"``, ``torque_change`` for
    ``"torque_change"``; arrays elementwise."""
    if custom is not None:
        return custom
    if cost in _COST_WEIGHTS:
        return energy if cost == "energy" else torque_change
    a, b = cost_weights(cost)
    return a * energy + b * torque_change


ROBOT_PARAMETERS = (
    "mass",
    "gravity",
    "zmp_limit",
    "leg_length_max",
    "height_min",
    "friction_force",
    "pinion_radius",
    "friction_smoothing",
    "contact_margin",
    "ankle_torque_max",
    "prismatic_torque_max",
)
"""Order of the numeric robot fields in :meth:`Robot.vector` (the model's parameter input)."""


def _preset_folders() -> tuple[Path, ...]:
    """Where preset files lie: ``ocp/_data`` when installed, ``data/`` in a source checkout."""
    here = Path(__file__).resolve().parent
    return here / "_data", here.parent / "data"


def _preset_path(name: str) -> Path:
    """Path of ``data/<name>.toml``; ``FileNotFoundError`` when there is none."""
    for folder in _preset_folders():
        candidate = folder / f"{name}.toml"
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"preset {name!r}: no file {name}.toml in data/")


def _is_problem_preset(table: dict[str, Any]) -> bool:
    """A preset of a problem (a ``base``, or a section of :data:`PRESET_KEYS`), not another data
    file of ``data/`` (the calibration study's ``calibration.toml`` and ``observables.toml``)."""
    return "base" in table or not PRESET_KEYS.keys().isdisjoint(table)


def preset_names() -> tuple[str, ...]:
    """The problem presets of ``data/``, sorted: ``("consistent", "paper")``."""
    names = set()
    for folder in _preset_folders():
        for path in folder.glob("*.toml"):
            try:
                with open(path, "rb") as handle:
                    if _is_problem_preset(tomllib.load(handle)):
                        names.add(path.stem)
            except (OSError, tomllib.TOMLDecodeError):   # named when it is asked for
                continue
    return tuple(sorted(names))


def _preset_file(name: Any, what: str = "preset") -> Path:
    """The file of preset ``name``; ``ValueError`` naming ``what`` and the presets there are."""
    try:
        return _preset_path(name)
    except FileNotFoundError:
        raise ValueError(f"{what} = {name!r} is not allowed: no file {name}.toml in data/, use "
                         f"one of {preset_names()}") from None


@cache
def _load_preset_cached(name: str) -> dict[str, Any]:
    path = _preset_file(name)
    try:
        with open(path, "rb") as handle:
            own = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"preset {name!r} ({path}) is not valid TOML: {error}") from None
    if _is_problem_preset(own):
        check_preset(name, own)
    base = own.pop("base", None)
    if base is None:
        return own
    if base == name:
        raise ValueError(f"preset {name!r} names itself as its base")
    _preset_file(base, f"base of preset {name!r}")
    merged = {section: dict(values) if isinstance(values, dict) else values
              for section, values in _load_preset_cached(base).items()}
    for section, values in own.items():  # a section of the preset overrides the base's keys
        if isinstance(values, dict):
            merged.setdefault(section, {}).update(values)
        else:
            merged[section] = values
    return merged


def load_preset(name: str = "paper") -> dict[str, Any]:
    """Read a preset file of ``data/`` (TOML) as a dict of sections, checked.

    Parameters
    ----------
    name : str
        File stem in ``data/``: ``"paper"`` is the paper's problem, ``"consistent"`` the
        physically consistent one (docs/model.md §9). A file with ``base = "other"`` takes every
        section of ``other`` and overrides the keys it sets.

    Returns
    -------
    dict
        A fresh copy of the sections (``robot``, ``step``, ``genes``, ``ga``, ``problem`` ...).

    Raises
    ------
    ValueError
        No such preset, or a ``base`` that is none (naming the presets there are); a file that
        is not TOML; in a problem preset, a section or key that :data:`PRESET_KEYS` does not
        list (naming the nearest valid name), or a value of the wrong type (naming the key).
    """
    if not isinstance(name, str):
        raise ValueError(f"preset = {name!r} is not allowed: use one of {preset_names()}")
    return {section: dict(values) if isinstance(values, dict) else values
            for section, values in _load_preset_cached(name).items()}


FRICTION_SIGNS = ("smooth", "exact")
"""How the Coulomb friction's sign is treated (docs/model.md §10): ``"smooth"``, ``tanh(v / ε)``
with a continuation on ``ε``; ``"exact"``, phases of constant sign whose switch times are
decision variables of the collocation (``sgn`` in the GA's ``J_CE``)."""


def problem_settings(preset: str = "paper") -> dict[str, Any]:
    """The ``[problem]`` of a preset as keyword arguments of :func:`ocp.solve`.

    Returns
    -------
    dict
        ``periodic_vertical_velocity`` (bool, ``False`` when absent) and ``friction_sign``
        (one of :data:`FRICTION_SIGNS`, ``"smooth"`` when absent); the paper's problem:
        ``False`` and ``"smooth"``.

    Raises
    ------
    ValueError
        As :func:`load_preset`: no such preset, or a ``[problem]`` value of the wrong type.
    """
    section = load_preset(preset).get("problem", {})   # its values checked by load_preset
    return {"periodic_vertical_velocity": section.get("periodic_vertical_velocity", False),
            "friction_sign": section.get("friction_sign", "smooth")}


def _validate(instance: Any) -> None:
    """Check every numeric field against its ``metadata["range"]`` and store it as ``float``.

    A range is ``(low, high)`` with both ends open or closed as ``metadata["open"]`` says; a bound
    may be the name of another field (``height_min`` below ``leg_length_max``).
    """
    owner = type(instance).__name__
    for spec in dataclasses.fields(instance):
        if "range" not in spec.metadata:
            continue
        low, high = (getattr(instance, bound) if isinstance(bound, str) else bound
                     for bound in spec.metadata["range"])
        low_open, high_open = spec.metadata.get("open", (True, False))
        value = getattr(instance, spec.name)
        if spec.metadata.get("unlimited") and as_real(value) == math.inf:
            object.__setattr__(instance, spec.name, math.inf)  # no limit
            continue
        value = check_real(f"{owner}.{spec.name}", value, low, high,
                           low_open=low_open, high_open=high_open, unit=spec.metadata["unit"])
        object.__setattr__(instance, spec.name, value)


def _quantity(unit: str, low: float | str, high: float | str,
              open_ends: tuple[bool, bool] = (True, False), unlimited: bool = False
              ) -> dict[str, Any]:
    """The metadata of a dataclass field: its SI unit and physically sensible range;
    ``unlimited``: ``inf`` is allowed too and means "no limit"."""
    return {"unit": unit, "range": (low, high), "open": open_ends, "unlimited": unlimited}


@dataclass(frozen=True)
class Robot:
    """Point-mass prismatic biped (docs/model.md §1-2). All fields in SI units.

    Parameters
    ----------
    mass : float
        Point mass ``m`` [kg].
    gravity : float
        Gravitational acceleration ``g`` [m/s²].
    zmp_limit : float
        Half sole length: the ZMP must stay in ``[-zmp_limit, zmp_limit]`` [m].
    leg_length_max : float
        Longest leg ``l_max`` [m].
    height_min : float
        Lowest allowed height ``y_min`` of the mass [m].
    friction_force : float
        Coulomb friction ``F_c`` of the prismatic joint [N].
    pinion_radius : float
        Rack-and-pinion radius ``r``: motor torque ``τ_f = f r`` [m].
    friction : str
        Friction argument, one of ``"paper"`` (sgn(ẏ cos θ) as printed), ``"joint"`` (sgn(l̇)),
        ``"none"``.
    friction_smoothing : float
        ``ε`` of the smooth sign ``tanh(v / ε)`` [m/s].
    contact_margin : float
        ``δ``: the normal force must stay at least ``δ m g`` (``ÿ + g ≥ δ g``), in [0, 1); 0 is
        the paper's problem (the foot may unload completely, a ballistic flight).
    ankle_torque_max : float
        ``|τ| ≤ τ_max`` [N m]; ``inf``: no limit (the paper's problem).
    prismatic_torque_max : float
        ``|τ_f| ≤ τ_f,max`` [N m], the prismatic drive's motor torque; ``inf``: no limit.
    """

    mass: float = field(metadata=_quantity("kg", 0.0, 1000.0))
    gravity: float = field(metadata=_quantity("m/s^2", 0.0, 100.0))
    zmp_limit: float = field(metadata=_quantity("m", 0.0, 1.0))
    leg_length_max: float = field(metadata=_quantity("m", 0.0, 10.0))
    height_min: float = field(metadata=_quantity("m", 0.0, "leg_length_max", (True, True)))
    friction_force: float = field(metadata=_quantity("N", 0.0, 10000.0, (False, False)))
    pinion_radius: float = field(metadata=_quantity("m", 0.0, 1.0))
    friction: str
    friction_smoothing: float = field(metadata=_quantity("m/s", 0.0, 10.0))
    contact_margin: float = field(metadata=_quantity("1", 0.0, 1.0, (False, True)))
    ankle_torque_max: float = field(metadata=_quantity("N m", 0.0, 1000.0, unlimited=True))
    prismatic_torque_max: float = field(metadata=_quantity("N m", 0.0, 1000.0, unlimited=True))

    def __post_init__(self) -> None:
        _validate(self)
        check_choice("Robot.friction", self.friction, FRICTION_MODELS)

    @classmethod
    def paper(cls, **changes: Any) -> "Robot":
        """The paper's robot from ``data/paper.toml``; keyword arguments override fields."""
        return cls.preset("paper", **changes)

    @classmethod
    def consistent(cls, **changes: Any) -> "Robot":
        """The robot of the physically consistent problem (``data/consistent.toml``: joint
        friction, a ground-force margin, actuator limits; docs/model.md §9)."""
        return cls.preset("consistent", **changes)

    @classmethod
    def preset(cls, name: str, **changes: Any) -> "Robot":
        """The robot of ``data/<name>.toml``; keyword arguments override fields."""
        return cls(**{**load_preset(name)["robot"], **changes})

    def replace(self, **changes: Any) -> "Robot":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def vector(self) -> np.ndarray:
        """Numeric fields in the order :data:`ROBOT_PARAMETERS`, the model's ``robot`` input."""
        return np.array([float(getattr(self, name)) for name in ROBOT_PARAMETERS])

    def as_dict(self) -> dict[str, Any]:
        """Every field by name."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Step:
    """One walking step: the mass goes from ``x = -length/2`` to ``x = length/2``.

    Parameters
    ----------
    length : float
        Step length ``L`` [m], in (0, 2 m].
    duration : float
        Step time ``T`` [s], in (0, 10 s].
    """

    length: float = field(metadata=_quantity("m", 0.0, 2.0))
    duration: float = field(metadata=_quantity("s", 0.0, 10.0))

    def __post_init__(self) -> None:
        _validate(self)

    @classmethod
    def paper(cls, **changes: Any) -> "Step":
        """The paper's step from ``data/paper.toml``; keyword arguments override fields."""
        return cls.preset("paper", **changes)

    @classmethod
    def preset(cls, name: str, **changes: Any) -> "Step":
        """The step of ``data/<name>.toml``; keyword arguments override fields."""
        return cls(**{**load_preset(name)["step"], **changes})

    def replace(self, **changes: Any) -> "Step":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def vector(self) -> np.ndarray:
        """``[length, duration]``."""
        return np.array([float(self.length), float(self.duration)])

    def as_dict(self) -> dict[str, Any]:
        """Every field by name."""
        return dataclasses.asdict(self)


def check_reachable(step: Step, robot: Robot) -> None:
    """Raise ``ValueError`` if the step's end points cannot be reached at the lowest height.

    The ends ``(±L/2, y_min)`` must lie within ``leg_length_max`` of the ankle.
    """
    reach = math.hypot(step.length / 2, robot.height_min)
    if reach > robot.leg_length_max:
        raise ValueError(
            f"Step.length = {step.length!r} is out of range for this robot: the ends at height "
            f"{robot.height_min:g} m are {reach:.4g} m from the ankle, allowed up to "
            f"leg_length_max = {robot.leg_length_max:g} m "
            f"(length <= {2 * math.sqrt(robot.leg_length_max**2 - robot.height_min**2):.4g} m)"
        )


def leg_reach(step: Step, robot: Robot) -> float:
    """Highest height [m] from which the leg reaches the step's ends ``x = ±L/2``."""
    return math.sqrt(max(robot.leg_length_max**2 - (step.length / 2) ** 2, 0.0))


def check_problem(step: Any, robot: Any, cost: Any, height: Any) -> None:
    """Validate the arguments every optimizer takes, before it runs.

    Raises
    ------
    ValueError
        Naming the parameter, its value and what is allowed: ``step`` and ``robot`` must be a
        :class:`Step` and a :class:`Robot`, ``cost`` one of :data:`COSTS` or a
        :func:`weighted_cost`, the step reachable
        (:func:`check_reachable`), ``height`` ``None`` or in ``[height_min, leg_reach]``.
    """
    if not isinstance(step, Step):
        raise ValueError(f"step = {step!r} is not allowed: pass an ocp.Step")
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r} is not allowed: pass an ocp.Robot")
    cost_weights(cost)
    check_reachable(step, robot)
    if height is not None:
        top = leg_reach(step, robot)
        number = as_real(height)
        if number is None or not robot.height_min <= number <= top:   # nan fails both
            raise ValueError(f"height = {shown(height)} is out of range: allowed "
                             f"[{robot.height_min:g}, {top:.4g}] m (height_min to the leg's reach) "
                             f"or None")


# ---------------------------------------------------------------- what a problem preset may set

Check = Callable[[str, Any], Any]
"""``check(name, value)``: raise ``ValueError`` naming ``name`` when ``value`` is not allowed."""


def integer_in(low: int, high: int | None = None) -> Check:
    """An integer in ``[low, high]``."""
    return lambda name, value: check_int(name, value, low, high)


def number_above(low: float = -math.inf, *, low_open: bool = False) -> Check:
    """A finite number above ``low``."""
    return lambda name, value: check_real(name, value, low, low_open=low_open)


def one_of(choices: tuple[str, ...]) -> Check:
    """One of ``choices``."""
    return lambda name, value: check_choice(name, value, choices)


def text_value(name: str, value: Any) -> None:
    """A string."""
    if not isinstance(value, str):
        raise ValueError(f"{name} = {shown(value)} is not allowed: a string in quotes")


def list_of(check: Check, size: int | None = None) -> Check:
    """A list whose items pass ``check``; of ``size`` items when it is given."""
    def list_check(name: str, value: Any) -> None:
        if not isinstance(value, list) or (size is not None and len(value) != size):
            wanted = "a list [...]" if size is None else f"a list of {size} items"
            raise ValueError(f"{name} = {shown(value)} is not allowed: {wanted}")
        for index, item in enumerate(value):
            check(f"{name}[{index}]", item)
    return list_check


ANY_NAME = "*"
"""A key of a section's schema that stands for any name (the tables of ``gene_ranges``)."""

PRESET_KEYS: dict[str, dict[str, Any]] = {
    "robot": {spec.name: None for spec in dataclasses.fields(Robot)},
    "step": {spec.name: None for spec in dataclasses.fields(Step)},
    "problem": {"periodic_vertical_velocity": check_flag,
                "friction_sign": one_of(FRICTION_SIGNS)},
}
"""The sections of a problem preset that this layer reads, each key with the check of its value
(``None``: checked by :class:`Robot` or :class:`Step` when it is built; a dict: a table of those
keys). Ranges that depend on other values (a step the leg reaches) are checked where the values
meet."""

OWNED_SECTIONS = {"ga": "ga.settings.GA_KEYS", "genes": "ga.settings.GENE_KEYS",
                  "comparison": "compare.settings.COMPARISON_KEYS"}
"""The other sections a problem preset may have, each read and checked by its owner in a layer
above (the schema named here) when it reads it: the GA's settings and gene box, the
comparison's settings."""


def _unknown(what: str, name: str, allowed: Any, preset: str, shown_as: str = "{}") -> ValueError:
    """The error of a section or key ``name`` that is not one of ``allowed``."""
    choices = sorted(key for key in allowed if key != ANY_NAME)
    near = difflib.get_close_matches(name, choices, n=1)
    hint = (f"did you mean {shown_as.format(near[0])}?" if near else
            "use one of " + ", ".join(shown_as.format(choice) for choice in choices))
    return ValueError(f"{what} of preset {preset!r} is not known: {hint}")


def check_table(path: str, table: Any, keys: Mapping[str, Any], preset: str) -> None:
    """Check the TOML table ``[path]`` of preset ``preset`` against ``keys``, a schema as
    :data:`PRESET_KEYS`' sections (each key's check; a dict: a table; :data:`ANY_NAME`: any
    key), as each owner of a section does when it reads it.

    Raises
    ------
    ValueError
        ``"[ga] populaton of preset 'mine' is not known: did you mean 'population'?"``, a table
        that is a value, a value not allowed, naming ``[path] key of preset 'preset'``.
    """
    if not isinstance(table, dict):
        raise ValueError(f"[{path}] of preset {preset!r} = {shown(table)} is not allowed: a "
                         f"section [{path}] of key = value lines")
    for key, value in table.items():
        spec = keys.get(key, keys.get(ANY_NAME, False))
        if spec is False:
            raise _unknown(f"[{path}] {key}", key, keys, preset, "{!r}")
        if isinstance(spec, dict):
            check_table(f"{path}.{key}", value, spec, preset)
        elif spec is not None:
            spec(f"[{path}] {key} of preset {preset!r}", value)


def check_preset(name: str, table: Mapping[str, Any]) -> None:
    """Check the sections of one problem preset file (``base`` aside): those of
    :data:`PRESET_KEYS` key by key; of the others, that they are :data:`OWNED_SECTIONS` (their
    owners check their keys, :func:`check_table`, when they read them).

    Raises
    ------
    ValueError
        ``"section [gaa] of preset 'mine' is not known: did you mean [ga]?"``; a section that
        is a value (``robot = 3``); a key it does not list, naming the nearest valid name; a
        value of the wrong type or out of its range, naming ``[section] key of preset 'name'``.
    """
    for section, values in table.items():
        if section == "base":
            continue
        if section not in PRESET_KEYS and section not in OWNED_SECTIONS:
            raise _unknown(f"section [{section}]", section, {**PRESET_KEYS, **OWNED_SECTIONS},
                           name, "[{}]")
        if section in PRESET_KEYS:
            check_table(section, values, PRESET_KEYS[section], name)
        elif not isinstance(values, dict):
            check_table(section, values, {}, name)      # names a section that is a value
