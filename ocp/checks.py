"""Checks of user input: one place for the range errors every public function raises.

Each raises ``ValueError`` naming the parameter, its value and the allowed range, so that bad input
fails before any solver runs.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    left = "(" if low_open or math.isinf(low) else "["
    right = ")" if high_open or math.isinf(high) else "]"
    low_text = "-inf" if math.isinf(low) else f"{low:g}"
    high_text = "inf" if math.isinf(high) else f"{high:g}"
    return f"{left}{low_text}, {high_text}{right}"


def _scalar(value: Any) -> Any:
    """The element of a 0-d NumPy array, so that ``np.asarray(2.0)`` is a number like
    ``np.float64(2.0)``; any other value as given."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value[()]
    return value


def is_real(value: Any) -> bool:
    """A real number (Python or NumPy, or a 0-d NumPy array of one), not a bool."""
    value = _scalar(value)
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def as_real(value: Any) -> float | None:
    """A real number (:func:`is_real`) as ``float``, infinities included; ``None`` for anything
    else, and for an integer too large for a float (``10**400``)."""
    if not is_real(value):
        return None
    try:
        return float(_scalar(value))
    except OverflowError:
        return None


def shown(value: Any) -> str:
    """``repr(value)`` for an error message, its middle cut when it is longer than 40 characters
    (an integer of hundreds of digits)."""
    text = repr(value)
    if len(text) <= 40:
        return text
    return f"{text[:16]}...{text[-8:]} ({len(text)} characters)"


def check_real(name: str, value: Any, low: float = -math.inf, high: float = math.inf, *,
               low_open: bool = False, high_open: bool = False, unit: str = "") -> float:
    """A finite real number (:func:`is_real`) in the interval, as ``float``.

    Parameters
    ----------
    name : str
        The parameter's name as the user wrote it (``"Robot.mass"``, ``"--tol"``).
    value : object
        The value given.
    low, high : float
        Bounds of the allowed interval.
    low_open, high_open : bool
        Exclude the bound.
    unit : str
        Unit shown after the interval.
    """
    number = as_real(value)
    if (number is None or not math.isfinite(number)
            or not (number > low if low_open else number >= low)
            or not (number < high if high_open else number <= high)):
        if math.isinf(low) and math.isinf(high):
            allowed = "any finite number"
        else:
            allowed = _interval(low, high, low_open, high_open) + (f" {unit}" if unit else "")
        raise ValueError(f"{name} = {shown(value)} is out of range: allowed {allowed}")
    return number


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """An integer (Python or NumPy, or a 0-d NumPy array of one; not a bool) in ``[low, high]``,
    as ``int``.

    Parameters
    ----------
    name : str
        The parameter's name as the user wrote it.
    value : object
        The value given.
    low : int
        Smallest allowed value.
    high : int or None
        Largest allowed value; ``None``: no upper bound.
    """
    number = _scalar(value)
    ok = isinstance(number, (int, np.integer)) and not isinstance(number, (bool, np.bool_))
    if ok:
        ok = low <= number and (high is None or number <= high)
    if not ok:
        allowed = f"integers >= {low}" if high is None else f"integers {low} to {high}"
        raise ValueError(f"{name} = {shown(value)} is out of range: allowed {allowed}")
    return int(number)


SEED_MAX = 2**63 - 1
"""Largest seed: what a results file stores exactly (an HDF5 64-bit integer)."""


def check_seed(name: str, value: Any) -> int:
    """A seed of a random generator: an integer in ``[0, SEED_MAX]``, as ``int``
    (``name`` and ``value`` as for :func:`check_int`)."""
    return check_int(name, value, 0, SEED_MAX)


def check_choice(name: str, value: Any, choices: Sequence[Any]) -> Any:
    """One of ``choices`` (compared with ``==``), returned as given.

    Raises
    ------
    ValueError
        ``"<name> = <value> is not allowed: use one of <choices>"``.
    """
    try:
        allowed = value in choices
    except (TypeError, ValueError):   # an array, or a value that does not compare
        allowed = False
    if not allowed:
        raise ValueError(f"{name} = {value!r} is not allowed: use one of {tuple(choices)}")
    return value


def check_flag(name: str, value: Any) -> bool:
    """``True`` or ``False`` (NumPy's too), as ``bool``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} = {value!r} is not allowed: use True or False")
    return bool(value)
