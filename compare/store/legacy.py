"""Reading results files of the older format version 1; files are always written as version 2
(:data:`compare.store.image.FORMAT_VERSION`).

Version 1 is every file written before the format version was raised to 2. Fields were added to
the results while the format was at version 1, so a version-1 file may lack them; a version-2
file holds every field, and a missing one makes it incomplete (:class:`NotOurFile`). A
version-1 file is read with the version-2 layouts in which every field of :data:`MISSING` that
the file lacks takes the value that the code which wrote the file used (:func:`layout_for`),
and a gait library's ``library/`` as :func:`library_attribute` and :func:`has_retries` say:

- ``robot/``: ``contact_margin`` 0, ``ankle_torque_max`` and ``prismatic_torque_max`` ``inf``
  (written before the ground-force margin and the actuator limits: the paper's problem, which
  has neither);
- a collocation run: ``converged`` is whether Ipopt's status is ``Solve_Succeeded``;
- a GA run: ``periodic_vertical_velocity`` ``False`` (the GA that had only the cubic ``y``),
  ``optimizer`` ``"ga"`` (the paper's GA, before CMA-ES);
- a cross-validation's ``refinement/``: ``exact_sign`` and ``periodic_vertical_velocity``
  ``False`` (the refinement that had neither);
- ``comparison/``: ``paper_best_height`` the paper preset's (what such a file was shown with);
- ``library/``: ``repair`` ``"bisect"`` (written before the graded repair), no ``retry/`` group
  in a sweep (written before the retry state was kept: no point waits for another attempt).

As in every file, a field with a default that is not stored reads as its default: a GA run
without ``preset`` (the paper's), a cross-validation without ``cmaes/`` (written before
CMA-ES: ``None``). Version-1 files written before the checksum header have none, and load like
any file without one (:func:`compare.store.image.verified_image`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import h5py

import ga
import ocp

from ..reproduction import Comparison
from ..settings import ComparisonSettings
from .image import FORMAT_VERSION
from .mapping import Attr, Layout, as_text

OLDER_VERSIONS = (1,)
"""The format versions before :data:`FORMAT_VERSION` that :func:`layout_for` reads."""

IPOPT_SUCCESS = "Solve_Succeeded"
"""Ipopt's status of a converged solve (``Solution.converged`` of files that did not store it)."""

MISSING: dict[tuple[type, str], Callable[[h5py.Group], Any]] = {
    (ocp.Robot, "contact_margin"): lambda group: 0.0,
    (ocp.Robot, "ankle_torque_max"): lambda group: math.inf,
    (ocp.Robot, "prismatic_torque_max"): lambda group: math.inf,
    (ocp.Solution, "converged"): lambda group: as_text(group.attrs["status"]) == IPOPT_SUCCESS,
    (ocp.Solution, "start"): lambda group: "not recorded",
    (ocp.Problem, "periodic_vertical_velocity"): lambda group: False,
    (ga.Result, "optimizer"): lambda group: "ga",
    (ga.GeneRefinement, "exact_sign"): lambda group: False,
    (ga.GeneRefinement, "periodic_vertical_velocity"): lambda group: False,
    (Comparison, "paper_best_height"): lambda group: (
        ComparisonSettings.preset("paper").paper_best_height),
}
"""``(class, field)`` -> ``missing(group)``: the attributes a version-1 file may lack, and their
value then."""

LIBRARY_ATTRIBUTES: dict[str, Any] = {"repair": "bisect"}
"""The attributes of ``library/`` that a version-1 file may lack, and their value then."""

_OLDER: dict[int, tuple[Layout, Layout]] = {}
"""``id(layout)`` -> ``(layout, its version-1 form)``, built once per layout."""


def _version_1(table: Layout) -> Layout:
    """``table`` as a version-1 file holds it: the :data:`MISSING` attributes may be absent, in
    it and in every layout it holds."""
    known = _OLDER.get(id(table))
    if known is not None:
        return known[1]
    specs = {}
    for name, spec in table.specs.items():
        spec = spec.nested(_version_1)
        missing = MISSING.get((table.cls, name))
        if missing is not None:
            if not isinstance(spec, Attr):
                raise TypeError(f"{table.cls.__name__}.{name} is not an attribute: a missing "
                                f"value is only for attributes")
            spec = dataclasses.replace(spec, missing=missing)
        specs[name] = spec
    older = dataclasses.replace(table, specs=specs)
    _OLDER[id(table)] = (table, older)
    return older


def layout_for(table: Layout, version: int) -> Layout:
    """The layout by which a file of format ``version`` holds what ``table`` describes.

    Parameters
    ----------
    table : Layout
        A layout of :mod:`compare.store.layouts` (the current format).
    version : int
        :data:`FORMAT_VERSION` (``table`` itself) or one of :data:`OLDER_VERSIONS`.
    """
    if version == FORMAT_VERSION:
        return table
    if version not in OLDER_VERSIONS:
        raise ValueError(f"version = {version!r}: reads {OLDER_VERSIONS} and {FORMAT_VERSION}")
    return _version_1(table)


def library_attribute(attrs: Mapping[str, Any], key: str, version: int) -> Any:
    """``attrs[key]`` of a ``library/`` group; in a version-1 file without it, its
    :data:`LIBRARY_ATTRIBUTES` value (``KeyError`` if a version-2 file lacks it)."""
    if version in OLDER_VERSIONS and key not in attrs and key in LIBRARY_ATTRIBUTES:
        return LIBRARY_ATTRIBUTES[key]
    return attrs[key]


def has_retries(sweep: h5py.Group, version: int) -> bool:
    """Whether a sweep's group ``library/<cost>/`` holds ``retry/``: every version-2 file does
    (a missing one is damage); a version-1 file written before the retry state was kept has
    none, and no point waits for another attempt."""
    return version not in OLDER_VERSIONS or "retry" in sweep


__all__ = ["IPOPT_SUCCESS", "LIBRARY_ATTRIBUTES", "MISSING", "OLDER_VERSIONS", "has_retries",
           "layout_for", "library_attribute"]
