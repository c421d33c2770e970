"""The ``calibration/`` group of a results file: write and read a :class:`Calibration`.

The file is a prismatic-biped results file (the root attributes, the checksum user block and
the atomic write of :mod:`compare.store`) holding one group::

    /calibration/        attrs: settings (JSON), unknown_names, combinations, observable_names,
                                run_names (JSON lists), wall_time_s, evaluations, complete
        unit             (n, d)   each point in the unit cube of the continuous unknowns
        combination      (n,)     index into combinations
        phase            (n,)     0 design, 1 local (CMA-ES)
        observed         (n, r, o) the observables of each reading (penalty_in_j, J_TC's way)
        distance         (n, r)
        raw/<field>      (n, seeds, runs) compare.calibration.RAW_FIELDS

Floats are stored as float64, so a resumed study replays exactly what was computed.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py

from ..atomic import atomic_write_bytes
from ..store import (FORMAT, READ_ERRORS, NotOurFile, format_version, has_group, new_image,
                     open_image, replaceable, verified_image)
from .problem import RAW_FIELDS
from .result import Calibration

GROUP = "calibration"
_LISTS = ("unknown_names", "combinations", "observable_names", "run_names")


def _image(study: Calibration, command: str | None) -> bytes:
    def build(handle: h5py.File) -> None:
        group = handle.create_group(GROUP)
        group.attrs["settings"] = json.dumps(study.settings)
        for name in _LISTS:
            group.attrs[name] = json.dumps(list(getattr(study, name)))
        group.attrs["wall_time_s"] = float(study.wall_time)
        group.attrs["evaluations"] = study.evaluations
        group.attrs["complete"] = study.complete
        for name in ("unit", "combination", "phase", "observed", "distance"):
            group.create_dataset(name, data=getattr(study, name), fletcher32=True)
        raw = group.create_group("raw")
        for name in RAW_FIELDS:
            raw.create_dataset(name, data=study.raw[name], fletcher32=True)

    return new_image(command, build)


def save_calibration(path: str | os.PathLike, study: Calibration,
                     command: str | None = None, overwrite: bool = False) -> Path:
    """Write ``study`` to ``path`` atomically (the whole file or the older one untouched); an
    existing file only if this tool wrote it, or with ``overwrite`` (as :func:`compare.save`).

    Raises
    ------
    ValueError
        The folder does not exist, or ``path`` is not ours to replace.
    OSError
        The file cannot be written; no temporary file is left.
    """
    return atomic_write_bytes(replaceable(path, overwrite), _image(study, command),
                              checkpoint=True)


def is_calibration_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an HDF5 file with a ``calibration/`` group (no checksum check)."""
    return has_group(path, GROUP)


def load_calibration(path: str | os.PathLike) -> Calibration:
    """Read a study written by :func:`save_calibration`.

    Raises
    ------
    FileNotFoundError
        No such file.
    NotOurFile
        A folder, not a prismatic-biped file, of a format version not read
        (:data:`compare.store.READ_VERSIONS`), damaged (checksum), or without a ``calibration/``
        group.
    """
    source, image = verified_image(path)
    try:
        with open_image(source, image) as handle:
            if str(handle.attrs.get("format", "")) != FORMAT or GROUP not in handle:
                raise NotOurFile(f"{str(source)!r} is not a calibration file (no {GROUP}/ group "
                                 f"of a {FORMAT!r} file)")
            format_version(source, handle)  # the group is the same in every version read
            group = handle[GROUP]
            lists = {name: tuple(json.loads(group.attrs[name])) for name in _LISTS}
            return Calibration(
                json.loads(group.attrs["settings"]), **lists,
                unit=group["unit"][()], combination=group["combination"][()].astype(int),
                phase=group["phase"][()].astype(int),
                raw={name: group["raw"][name][()] for name in RAW_FIELDS},
                observed=group["observed"][()], distance=group["distance"][()],
                wall_time=float(group.attrs["wall_time_s"]))
    except NotOurFile:
        raise
    except READ_ERRORS as error:
        raise NotOurFile(f"{str(source)!r}: its {GROUP}/ group is incomplete or damaged "
                         f"({type(error).__name__}: {error})") from None

__all__ = ["is_calibration_file", "load_calibration", "save_calibration"]
