"""Normalized meshes of one step: their check and the splitting of intervals."""

from __future__ import annotations

from typing import Any

import numpy as np

from .checks import check_int

MAX_INTERVALS = 2000
"""Most mesh intervals of one NLP."""


def check_mesh(mesh: Any, name: str = "mesh") -> np.ndarray:
    """Validate a mesh of normalized nodes ``0 = s_0 < s_1 < ... < s_N = 1``.

    Parameters
    ----------
    mesh : int or sequence of float
        Number of equal intervals (1 to :data:`MAX_INTERVALS`), or the nodes themselves.
    name : str
        The caller's parameter name (``"intervals"`` or ``"mesh"``), for the error.

    Returns
    -------
    ndarray, shape (N + 1,)
    """
    if isinstance(mesh, (int, np.integer)) and not isinstance(mesh, bool):
        return np.linspace(0.0, 1.0, check_int(name, mesh, 1, MAX_INTERVALS) + 1)
    if name == "intervals":
        raise ValueError(f"intervals = {mesh!r} is not allowed: pass an integer from 1 to "
                         f"{MAX_INTERVALS}")
    try:
        nodes = np.asarray(mesh, dtype=float).ravel()
    except (TypeError, ValueError):
        nodes = np.array([np.nan])
    if nodes.size < 2 or not np.all(np.isfinite(nodes)) or nodes.size - 1 > MAX_INTERVALS:
        raise ValueError(f"{name} = {_shown(mesh, nodes)}: expected 2 to {MAX_INTERVALS + 1} "
                         f"finite nodes from 0 to 1")
    if abs(nodes[0]) > 1e-12 or abs(nodes[-1] - 1.0) > 1e-12 or np.any(np.diff(nodes) <= 0):
        raise ValueError(f"{name} = {_shown(mesh, nodes)}: nodes must rise strictly from 0 to 1")
    nodes[0], nodes[-1] = 0.0, 1.0
    return nodes


def split_intervals(mesh: np.ndarray, which: np.ndarray, parts: int = 2) -> np.ndarray:
    """``mesh`` with each interval where ``which`` is true split into ``parts`` equal ones.

    Parameters
    ----------
    mesh : ndarray, shape (N + 1,)
        Normalized nodes, rising.
    which : ndarray of bool, shape (N,)
        The intervals to split (all of them: ``np.ones(N, bool)``).
    parts : int
        Pieces per split interval, at least 2 (2 bisects).

    Returns
    -------
    ndarray, shape (N + (parts − 1) · which.sum() + 1,)
    """
    parts = check_int("parts", parts, 2)
    steps = np.arange(1, parts)[None, :]
    added = (mesh[:-1, None] * (parts - steps) + mesh[1:, None] * steps) / parts
    return np.sort(np.concatenate([mesh, added[np.asarray(which, dtype=bool)].ravel()]))


__all__ = ["MAX_INTERVALS", "check_mesh", "split_intervals"]


def _shown(mesh: Any, nodes: np.ndarray) -> str:
    """A mesh as an error message shows it: whole when short, its size and ends when long."""
    if nodes.size <= 8:
        return repr(mesh)
    return f"<{nodes.size} nodes from {nodes[0]:g} to {nodes[-1]:g}>"
