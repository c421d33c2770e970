"""The results file as bytes: built in memory, checksummed, written atomically, verified and
opened.

The file is built in memory (:func:`new_image`) and then written by
:func:`compare.atomic.atomic_write_bytes`, so a full disk or an interrupted run leaves an older
file as it was and no temporary file behind.

Damage is detected, not loaded: the first 512 bytes (an HDF5 user block, which HDF5 readers skip)
hold the SHA-256 and size of the rest of the file, checked by :func:`verified_image` before HDF5
parses anything; every non-scalar dataset also carries a Fletcher-32 checksum and the HDF5
metadata (object headers, attributes, indexes) their own (HDF5 1.10 object formats), which name
the damaged object. Text datasets are fixed-length UTF-8, so that they can be checksummed.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import io
import os
import sys
from collections.abc import Callable
from pathlib import Path

import casadi
import h5py

from ..atomic import check_replaceable
from ..version import package_version
from .mapping import READ_ERRORS, member_path, write_attrs

FORMAT = "prismatic-biped results"
"""The root attribute ``format`` of every results file."""

FORMAT_VERSION = 2
"""The root attribute ``format_version`` written; version 1 is read by
:mod:`compare.store.legacy`."""


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
"""The first 8 bytes of an HDF5 file (without a user block)."""

LIBVER = ("v110", "v110")
"""HDF5 object formats written: those of HDF5 1.10, whose metadata carry checksums."""

USERBLOCK_SIZE = 512
"""Bytes before the HDF5 data, holding the checksum header (an HDF5 "user block")."""

CHECKSUM_MAGIC = b"prismatic-biped results\n"
"""First line of the checksum header: then ``sha256 <hex>`` and ``size <bytes>`` of the rest."""

Fingerprint = tuple[int, int, int, int]
"""``(st_dev, st_ino, st_size, st_mtime_ns)`` of a file, from :func:`fingerprint`."""


class NotOurFile(ValueError):
    """The file is not a prismatic-biped results file (or not HDF5 at all), or it is damaged."""


class ResultsFileChanged(UserWarning):
    """The results file changed on disk since the run began (another process wrote it?)."""


def fingerprint(path: str | os.PathLike) -> Fingerprint | None:
    """Identify the current content of a file without reading it, to detect a later rewrite.

    Parameters
    ----------
    path : path-like
        Any file.

    Returns
    -------
    tuple of int or None
        ``(st_dev, st_ino, st_size, st_mtime_ns)``, or ``None`` when there is no such file. A
        replaced file (new inode) or a file written in place (new size or time) gives another
        fingerprint.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return None
    return (info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns)


def new_image(command: str | None, build: Callable[[h5py.File], None]) -> bytes:
    """A complete results file built in memory: the root attributes, ``build(handle)``, the
    checksum user block (no disk is touched; every ``save*`` writes such an image atomically)."""
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", libver=LIBVER, userblock_size=USERBLOCK_SIZE) as handle:
        write_attrs(handle, {"format": FORMAT, "format_version": FORMAT_VERSION,
                        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
                        "package_version": package_version(), "casadi_version": casadi.__version__,
                        "command": command if command is not None else " ".join(sys.argv)})
        build(handle)
    image = bytearray(buffer.getbuffer())
    image[:USERBLOCK_SIZE] = _checksum_header(memoryview(image)[USERBLOCK_SIZE:])
    return bytes(image)


def target_in_existing_folder(path: str | os.PathLike) -> Path:
    """``path`` as a ``Path``; ``ValueError`` naming it when its folder does not exist (nothing
    is written)."""
    target = Path(path)
    if not target.parent.exists():
        raise ValueError(f"path = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    return target


def written_by_us(path: str | os.PathLike) -> bool:
    """Whether the regular file ``path`` was written by this tool: it begins with the checksum
    header (:data:`CHECKSUM_MAGIC`, every file of format version 2), or it is HDF5 whose root
    attribute ``format`` is :data:`FORMAT` (version 1). Only the header, or the root
    attributes, are read; a damaged file of ours is still ours."""
    try:
        with open(path, "rb") as handle:
            start = handle.read(max(len(CHECKSUM_MAGIC), len(HDF5_SIGNATURE)))
    except OSError:
        return False
    if start.startswith(CHECKSUM_MAGIC):
        return True
    if not start.startswith(HDF5_SIGNATURE):
        return False
    try:
        with h5py.File(path, "r") as handle:
            value = handle.attrs.get("format")
    except READ_ERRORS:
        return False
    return (value.decode() if isinstance(value, bytes) else value) == FORMAT


def replaceable(path: str | os.PathLike, overwrite: bool = False, name: str = "path") -> Path:
    """``path`` checked before any work: a new file, or a regular file this tool wrote
    (:func:`written_by_us`), or with ``overwrite`` any regular file
    (:func:`compare.atomic.check_replaceable`); its folder must exist."""
    return check_replaceable(target_in_existing_folder(path), written_by_us, overwrite=overwrite,
                             name=name)


def has_group(path: str | os.PathLike, name: str) -> bool:
    """Whether ``path`` is an HDF5 file with a top-level group ``name`` (``False`` if not HDF5;
    no checksum check)."""
    try:
        with h5py.File(path, "r") as handle:
            return name in handle
    except READ_ERRORS:  # not HDF5, or damaged: the loader names the damage
        return False


def _checksum_header(body: bytes | memoryview) -> bytes:
    """The user block: :data:`CHECKSUM_MAGIC`, the SHA-256 and the size of ``body``."""
    text = CHECKSUM_MAGIC + (f"sha256 {hashlib.sha256(body).hexdigest()}\n"
                             f"size {len(body)}\n").encode("ascii")
    return text.ljust(USERBLOCK_SIZE, b"\0")


def _locate_damage(image: bytes) -> str | None:
    """HDF5 path of the first object that fails to open or whose data fail their checksum.

    Only object headers and dataset data are read (all checksummed in files written by
    :func:`compare.save`), never an attribute or variable-length data, whose parsing can go astray
    on damaged bytes.
    """
    def walk(group: h5py.Group) -> str | None:
        try:
            names = sorted(group.keys())
        except READ_ERRORS:
            return group.name
        for name in names:
            path = member_path(group, name)
            try:
                child = group[name]
                if isinstance(child, h5py.Dataset):
                    child[()]
                    continue
            except READ_ERRORS:
                return path
            if isinstance(child, h5py.Group):
                found = walk(child)
                if found is not None:
                    return found
        return None

    try:
        with h5py.File(io.BytesIO(image), "r") as handle:
            return walk(handle)
    except READ_ERRORS:
        return None


def _verify(source: Path, image: bytes) -> None:
    """Check the SHA-256 and size of the user block; :class:`NotOurFile` if they do not match.

    Files without a user block (version-1 files written before the checksum header, files
    rewritten by another program) pass. A file whose HDF5 data begin after a user block is one
    of ours: if its header does not begin with :data:`CHECKSUM_MAGIC`, the header is damaged,
    and the file is refused.
    """
    if not image.startswith(CHECKSUM_MAGIC):
        if image[USERBLOCK_SIZE:USERBLOCK_SIZE + 8] == HDF5_SIGNATURE:
            raise NotOurFile(f"{str(source)!r} is damaged: its checksum header (the first "
                             f"{USERBLOCK_SIZE} bytes) does not begin as written")
        return
    fields = dict(line.split(b" ", 1) for line in
                  image[len(CHECKSUM_MAGIC):USERBLOCK_SIZE].rstrip(b"\0").splitlines()
                  if b" " in line)
    expected, size = fields.get(b"sha256", b"").decode("ascii", "replace"), fields.get(b"size")
    if len(expected) != 64 or size is None or not size.isdigit():
        raise NotOurFile(f"{str(source)!r} is damaged: its checksum header (the first "
                         f"{USERBLOCK_SIZE} bytes) cannot be read")
    body = memoryview(image)[USERBLOCK_SIZE:]
    if len(body) != int(size):
        raise NotOurFile(f"{str(source)!r} is damaged: it has {len(image)} bytes, written with "
                         f"{USERBLOCK_SIZE + int(size)} (truncated or appended to)")
    if hashlib.sha256(body).hexdigest() != expected:
        where = _locate_damage(image)
        detail = f"; the first damaged object is {where}" if where else ""
        raise NotOurFile(f"{str(source)!r} is damaged: its content does not match the SHA-256 "
                         f"written with it (changed or corrupted since it was written){detail}")


def verified_image(path: str | os.PathLike) -> tuple[Path, bytes]:
    """The bytes of the results file at ``path``, its checksum header verified (:func:`_verify`).

    Returns
    -------
    source : Path
        ``path``, to name the file in errors.
    image : bytes
        The whole file.

    Raises
    ------
    FileNotFoundError
        No such file.
    NotOurFile
        ``path`` is a folder, or the checksum does not match.
    PermissionError
        The file cannot be read (a permission error is not "not ours").
    """
    source = Path(path)
    if source.is_dir():
        raise NotOurFile(f"{str(source)!r} is a folder, not a results file")
    if not source.is_file():
        raise FileNotFoundError(f"no results file {str(source)!r}")
    image = source.read_bytes()
    _verify(source, image)
    return source, image


def open_image(source: Path, image: bytes) -> h5py.File:
    """Open the bytes ``image`` of ``source``; :class:`NotOurFile` if they are not HDF5."""
    try:
        return h5py.File(io.BytesIO(image), "r")
    except READ_ERRORS as error:
        if HDF5_SIGNATURE in (image[:8], image[USERBLOCK_SIZE:USERBLOCK_SIZE + 8]):
            raise NotOurFile(f"{str(source)!r} is a damaged HDF5 file ({error})") from None
        raise NotOurFile(f"{str(source)!r} is not an HDF5 file ({error})") from None
