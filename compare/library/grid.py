"""The gait library's grid: its axes checked, the seed (the grid point nearest the preset's
step) and each point's fixed, ordered warm-start candidates (the march of
:mod:`compare.library`)."""

from __future__ import annotations

from typing import Any

import numpy as np

import ocp
from ocp.parameters import check_reachable


def grid_values(name: str, value: Any, unit: str) -> np.ndarray:
    """A grid axis from ``(start, stop, count)`` or a sequence of values, checked.

    Parameters
    ----------
    name : str
        The parameter (or flag) named in an error.
    value : tuple, sequence of float or str
        ``(start, stop, count)`` (a tuple whose third item is an ``int``) or ``"START:STOP:COUNT"``
        for ``numpy.linspace(start, stop, count)``; any other sequence is the values themselves.
    unit : str
        Unit for the error message.

    Returns
    -------
    ndarray
        At least 2 finite values, rising strictly.
    """
    given = value
    if isinstance(value, str):
        parts = value.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(f"{name} = {value!r} is not allowed: write START:STOP:COUNT, e.g. "
                             f"0.02:0.12:11") from None
        value = _linspace(name, value, start, stop, count, unit)
    elif (isinstance(value, tuple) and len(value) == 3
          and isinstance(value[2], (int, np.integer)) and not isinstance(value[2], bool)):
        try:
            start, stop = float(value[0]), float(value[1])
        except (TypeError, ValueError):
            raise ValueError(f"{name} = {value!r} is not allowed: (start, stop, count) needs "
                             f"numbers [{unit}]") from None
        value = _linspace(name, value, start, stop, int(value[2]), unit)
    try:
        values = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if values.size < 2 or not np.all(np.isfinite(values)):
        raise ValueError(f"{name} = {given!r} is not allowed: at least 2 finite values [{unit}]")
    if np.any(np.diff(values) <= 0):
        raise ValueError(f"{name} = {given!r} is not allowed: values must rise strictly [{unit}]")
    return values


def _linspace(name: str, value: Any, start: float, stop: float, count: int, unit: str
              ) -> np.ndarray:
    """``numpy.linspace(start, stop, count)`` of an axis given as ``value``, checked."""
    if count < 2:
        raise ValueError(f"{name} = {value!r}: COUNT = {count} is not allowed, at least 2")
    if not stop > start:
        raise ValueError(f"{name} = {value!r}: STOP must be above START [{unit}]")
    return np.linspace(start, stop, count)


def check_grid(lengths: Any, durations: Any, robot: ocp.Robot,
               names: tuple[str, str] = ("lengths", "durations")) -> tuple[np.ndarray, np.ndarray]:
    """The grid axes, checked: each value a valid :class:`ocp.Step` field, every step reachable.

    Raises
    ------
    ValueError
        Naming ``names[0]`` or ``names[1]``, the value and the allowed range.
    """
    lengths = grid_values(names[0], lengths, "m")
    durations = grid_values(names[1], durations, "s")
    for name, axis, build in ((names[0], lengths, lambda v: ocp.Step(v, 1.0)),
                              (names[1], durations, lambda v: ocp.Step(0.07, v))):
        for value in axis:
            try:
                check_reachable(build(float(value)), robot)
            except ValueError as error:
                raise ValueError(f"{name}: {error}") from None
    return lengths, durations


def seed_index(lengths: np.ndarray, durations: np.ndarray, step: ocp.Step) -> tuple[int, int]:
    """The grid point nearest to ``step`` (relative to the grid's spans)."""
    i = int(np.argmin(np.abs(lengths - step.length)))
    j = int(np.argmin(np.abs(durations - step.duration)))
    return i, j


def candidates(shape: tuple[int, int], seed: tuple[int, int]
               ) -> dict[tuple[int, int], tuple[tuple[int, int], ...]]:
    """Each point's warm-start neighbours, in the order they are tried (see the module).

    The 8 neighbours with a smaller ``|Δi| + |Δj|`` to the seed, the nearest to the point
    first, then by index: the march never waits on itself, and the order is fixed.
    """
    def distance(a: tuple[int, int], b: tuple[int, int]) -> int:
        return abs(a[0] - b[0]) + abs(a[1] - b[1])

    out = {}
    for i in range(shape[0]):
        for j in range(shape[1]):
            here = (i, j)
            around = [(i + di, j + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)
                      if (di or dj) and 0 <= i + di < shape[0] and 0 <= j + dj < shape[1]]
            closer = [q for q in around if distance(q, seed) < distance(here, seed)]
            out[here] = tuple(sorted(closer, key=lambda q: (distance(q, here), q)))
    return out
