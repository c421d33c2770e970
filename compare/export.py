"""A walk taken out for a controller: the joint trajectories, torques, forces and ZMP at a rate.

>>> import compare, compare.export
>>> walk = compare.load("results.h5").runs[("collocation", "energy")]       # doctest: +SKIP
>>> table = compare.export.walk_table(walk, rate=500.0)                    # doctest: +SKIP
>>> compare.export.write_csv("walk.csv", table)                            # doctest: +SKIP

The robot's joints are the stance leg's ankle (the leg's angle ``θ`` from the vertical, positive
forward: ``sin θ = x / l``) and its prismatic joint (the length ``l = √(x² + y²)``); the hip's
position ``x, y`` is the point mass's (docs/model.md §2). The forces and torques are the
model's own (:func:`ocp.model.for_robot`), with the trajectory's own friction sign where it
has one (an exact-friction :class:`ocp.Solution`).
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import numpy as np

from ocp.checks import check_real
from ocp.model import STATE
from ocp.trajectory import duration_of, outputs_at

COLUMNS = {
    "t": "s", "x": "m", "y": "m", "xd": "m/s", "yd": "m/s", "xdd": "m/s^2", "ydd": "m/s^2",
    "leg_angle": "rad", "leg_angle_rate": "rad/s", "leg_length": "m", "leg_length_rate": "m/s",
    "ankle_torque": "N m", "prismatic_force": "N", "prismatic_torque": "N m",
    "friction_force": "N", "zmp": "m",
}
"""The exported columns, in order, and their SI units: time; the hip's position, velocity and
acceleration; the ankle's angle (from the vertical, positive forward) and rate; the prismatic
joint's length and rate; the ankle torque, the leg's motor force along the leg and its motor
torque (``τ_f = f r``), the joint friction along the leg, and the planned ZMP."""

MAX_RATE = 1e6
"""Highest export rate [Hz]."""


def walk_table(trajectory: Any, rate: float) -> dict[str, np.ndarray]:
    """The walk of ``trajectory`` sampled at ``rate`` [Hz], from ``t = 0`` to the step's end.

    Parameters
    ----------
    trajectory : ocp.Solution, ga.Result or object with ``states_at(t)``, ``.step`` and ``.robot``
        A stored walk (``compare.load(...).runs[...]``) or a library's lookup
        (``Library.trajectory(L, T)``).
    rate : float
        Samples a second [Hz], above 0 and at most :data:`MAX_RATE`: times ``k / rate`` up to the
        step's duration ``T``, and ``T`` itself as the last row.

    Returns
    -------
    dict of str to ndarray, each shape (K,)
        The :data:`COLUMNS`, in order.

    Raises
    ------
    ValueError
        ``rate`` out of range, or a trajectory without ``states_at`` and a step.
    """
    rate = check_real("rate", rate, 0.0, MAX_RATE, low_open=True, unit="Hz")
    duration = duration_of(trajectory, "trajectory")
    if not callable(getattr(trajectory, "states_at", None)):
        raise ValueError(f"trajectory = {type(trajectory).__name__}: pass a walk with "
                         f"states_at(t), .step and .robot (ocp.Solution, ga.Result, a lookup)")
    count = int(np.floor(duration * rate + 1e-9)) + 1
    t = np.arange(count) / rate
    if duration - t[-1] > 1e-12 * duration:
        t = np.append(t, duration)
    state, _, values = outputs_at(trajectory, t)
    x, y, xd, yd = (state[STATE.index(name)] for name in ("x", "y", "xd", "yd"))
    length = values["leg_length"]
    table = {"t": t}
    table.update({name: np.asarray(state[i], dtype=float) for i, name in enumerate(STATE)})
    table.update({
        "leg_angle": np.arctan2(x, y), "leg_angle_rate": (xd * y - x * yd) / length**2,
        "leg_length": length, "leg_length_rate": values["joint_velocity"],
        "ankle_torque": values["ankle_torque"], "prismatic_force": values["prismatic_force"],
        "prismatic_torque": values["prismatic_torque"], "friction_force": values["friction_force"],
        "zmp": values["zmp"],
    })
    return {name: np.asarray(table[name], dtype=float) for name in COLUMNS}


def csv_text(table: dict[str, np.ndarray]) -> str:
    """``table`` as CSV: a header of ``name [unit]`` per column, then one row per time, every
    number with 17 significant digits (read back exactly)."""
    names = list(COLUMNS)
    buffer = io.StringIO()
    buffer.write(header() + "\n")
    np.savetxt(buffer, np.column_stack([table[name] for name in names]), delimiter=",",
               fmt="%.17g")
    return buffer.getvalue()


def header() -> str:
    """The first line of every exported CSV: ``name [unit]`` of each of :data:`COLUMNS`."""
    return ",".join(f"{name} [{unit}]" for name, unit in COLUMNS.items())


def is_export(path: str | os.PathLike) -> bool:
    """Whether the regular file ``path`` is a walk this tool exported (its first line is
    :func:`header`)."""
    try:
        with open(path, "rb") as handle:
            first = handle.readline(len(header()) + 2)
    except OSError:
        return False
    return first.rstrip(b"\r\n") == header().encode()


def write_csv(path: str | os.PathLike, table: dict[str, np.ndarray], *,
              overwrite: bool = False) -> Path:
    """Write :func:`csv_text` of ``table`` to ``path`` atomically; an existing file only if it
    is an export of this tool (:func:`is_export`) or with ``overwrite``, never a link, folder,
    FIFO or device (:func:`compare.atomic.check_replaceable`)."""
    from .atomic import atomic_write_bytes, check_replaceable

    target = check_replaceable(path, is_export, overwrite=overwrite, name="path")
    return atomic_write_bytes(target, csv_text(table).encode())


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """A CSV of :func:`write_csv` back as columns (the header's names without their units)."""
    text = Path(path).read_text()
    header, _, body = text.partition("\n")
    names = [field.split(" [")[0] for field in header.split(",")]
    data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    return {name: data[:, k] for k, name in enumerate(names)}


__all__ = ["COLUMNS", "MAX_RATE", "csv_text", "header", "is_export", "read_csv", "walk_table",
           "write_csv"]
