"""Write a file all at once or not at all, clear what killed writers left behind, and check
targets and folders before any work (:func:`check_replaceable`, :func:`writable_folder`,
:func:`can_write_in`).

What is never replaced (:func:`check_replaceable`): a symbolic link (the rename would put the
new file in place of the link, not of its target), a folder, a FIFO, a device or a socket; and a
regular file that this tool did not write, unless the caller asks for it (``overwrite=True``,
``--force``).

The bytes go to a temporary file in the target's folder, named ``.NAME.<pid>.<token>.tmp``, which
is flushed, synced to disk and renamed onto the target (:func:`os.replace`, atomic on POSIX). Any
exception (a full disk, ``Ctrl-C``) removes the temporary file and leaves an older target as it
was. A process killed outright (``kill -9``, power loss) cannot clean up; its temporary file is
removed by the next write of the same target, once no process of that id is alive.

>>> from compare.atomic import atomic_write_bytes
>>> atomic_write_bytes("figure.png", png_bytes)                          # doctest: +SKIP
PosixPath('figure.png')
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import socket
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:                                  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["NotOursToReplace", "TargetBusy", "atomic_write_bytes", "can_write_in",
           "check_replaceable", "is_read_only", "one_writer", "remove_stale_temporaries",
           "temporary_name", "writable_folder"]

_SUFFIX = ".tmp"

_TEMPORARY_EXTRA = len(".") + len(".4294967295.") + 8 + len(_SUFFIX)
"""Characters :func:`temporary_name` adds to a name at most (dot, pid, token, suffix)."""


class NotOursToReplace(ValueError):
    """An existing path that the tool does not replace: not a regular file, or a regular file
    that the tool did not write (without ``overwrite``)."""


def temporary_name(target: Path, pid: int | None = None) -> Path:
    """A fresh temporary path for ``target``: ``.NAME.<pid>.<token>.tmp`` in the same folder.

    Parameters
    ----------
    target : Path
        The file that will be written.
    pid : int, optional
        Process id put in the name; default the running process.

    Returns
    -------
    Path
        A path that no other writer uses (the random token keeps threads of one process apart).
    """
    pid = os.getpid() if pid is None else pid
    return target.with_name(f".{target.name}.{pid}.{secrets.token_hex(4)}{_SUFFIX}")


def _temporary_pattern(target: Path) -> re.Pattern[str]:
    """Names of ``target``'s temporaries, the pid captured; also the older ``.NAME.<pid>.tmp``."""
    return re.compile(rf"\.{re.escape(target.name)}\.(\d+)(?:\.[0-9a-f]+)?{re.escape(_SUFFIX)}")


def _process_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (``True`` when unsure, so that nothing live is removed)."""
    if pid <= 0:  # os.kill(0, ...) would address our own process group
        return True
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: another user's process, alive
        return True
    return True


def remove_stale_temporaries(target: str | os.PathLike) -> list[Path]:
    """Remove the temporaries of ``target`` left by writers that no longer run.

    A temporary is stale when no process with the id in its name is alive. Those of live
    processes, including the running one, are kept; so are files that merely look similar.

    Parameters
    ----------
    target : path-like
        The file whose leftover temporaries are cleared.

    Returns
    -------
    list of Path
        The files removed.
    """
    target = Path(target)
    if os.name != "posix":  # os.kill(pid, 0) is not a liveness test elsewhere
        return []
    pattern = _temporary_pattern(target)
    removed = []
    try:
        entries = list(os.scandir(target.parent if str(target.parent) else "."))
    except OSError:
        return []
    for entry in entries:
        match = pattern.fullmatch(entry.name)
        if match is None or _process_alive(int(match.group(1))):
            continue
        try:
            os.unlink(entry.path)
        except FileNotFoundError:  # another writer cleared it first
            continue
        except OSError:  # not ours to remove (permissions): leave it
            continue
        removed.append(Path(entry.path))
    return removed


_KINDS = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"),
          (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def check_replaceable(path: str | os.PathLike, owned: Callable[[Path], bool], *,
                      overwrite: bool = False, name: str = "path",
                      force: str = "overwrite=True") -> Path:
    """Check, before any work, that a file can be written at ``path`` without destroying
    anything the tool did not write.

    Parameters
    ----------
    path : path-like
        The target.
    owned : callable
        ``owned(path)`` for an existing regular file: whether this tool wrote it.
    overwrite : bool
        Replace an existing regular file that ``owned`` does not recognize.
    name : str
        How the caller named the target (``"path"``, ``"out"``, ``"--out"``), for the error.
    force : str
        How the caller asks to replace a foreign file (``"overwrite=True"``, ``"--force"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    NotOursToReplace
        ``path`` is a symbolic link (never followed nor replaced: the rename would replace the
        link itself), a folder, a FIFO, a device or a socket (always), or a regular file that
        ``owned`` does not recognize (unless ``overwrite``); or its name is too long for the
        temporary file it is written through. Nothing has been touched.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        longest = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        longest = 255
    if len(os.fsencode(target.name)) + _TEMPORARY_EXTRA > longest:
        raise NotOursToReplace(
            f"{name} {str(target)!r}: the name is too long ({len(os.fsencode(target.name))} "
            f"bytes; at most {longest - _TEMPORARY_EXTRA} here, as the file is written through a "
            f"temporary name {_TEMPORARY_EXTRA} bytes longer)")
    try:
        mode = os.lstat(target).st_mode
    except FileNotFoundError:
        return target
    except OSError as error:
        raise NotOursToReplace(f"{name} {str(target)!r}: cannot be examined "
                               f"({error.strerror or error})") from None
    for test, kind in _KINDS:
        if test(mode):
            advice = ("give the path of the file itself" if kind == "a symbolic link"
                      else "it is never replaced")
            raise NotOursToReplace(f"{name} {str(target)!r} is {kind}, not a regular file: "
                                   f"{advice}")
    if not stat.S_ISREG(mode):
        raise NotOursToReplace(f"{name} {str(target)!r} is not a regular file: it is never "
                               f"replaced")
    if overwrite or owned(target):
        return target
    raise NotOursToReplace(f"{name} {str(target)!r} exists and was not written by "
                           f"prismatic-biped: it is not replaced (give another path, or "
                           f"{force} to replace it)")


class TargetBusy(ValueError):
    """Another process is writing the same file (:func:`one_writer`)."""


def lock_name(target: Path) -> Path:
    """The lock file of ``target`` (:func:`one_writer`): ``.NAME.lock`` beside it."""
    return target.with_name(f".{target.name}.lock")


@contextmanager
def one_writer(target: str | os.PathLike, name: str = "out") -> Iterator[None]:
    """Be the one process that writes ``target`` inside the block.

    An exclusive advisory lock (``fcntl.flock``) on ``.NAME.lock`` beside the target, which
    names its holder (process id and host); the system releases it when the holder ends, even
    by ``kill -9``, so a stale lock file never blocks the next run, and the holder removes the
    file when the block ends. Without ``fcntl`` (Windows) nothing is locked.

    Raises
    ------
    TargetBusy
        Another process holds the lock: the message names it. Nothing has been touched.
    """
    target = Path(target)
    if fcntl is None:                                # pragma: no cover - not POSIX
        yield
        return
    lock = lock_name(target)
    while True:
        handle = os.open(lock, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(handle, 200).decode(errors="replace").strip() or "unknown"
            os.close(handle)
            raise TargetBusy(f"{name} {str(target)!r} is being written by another process "
                             f"({holder}): wait for it to end, or write another file") from None
        try:
            same = os.fstat(handle).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(handle)           # its holder removed the file meanwhile: lock the new one
    try:
        os.ftruncate(handle, 0)
        os.write(handle, f"pid {os.getpid()} on {socket.gethostname()}".encode())
        yield
    finally:
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(handle)


def is_read_only(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an existing file that is not to be written: no write permission
    bit is set (a ``chmod a-w`` file, which even root's :func:`os.access` would call
    writable), or this process may not write it."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH) or not os.access(path, os.W_OK)


def can_write_in(folder: str | os.PathLike[str]) -> bool:
    """Whether a file can be created in ``folder`` (tried, since permissions can mislead)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def writable_folder(folder: str | os.PathLike, name: str = "folder") -> Path:
    """Create ``folder`` if needed and check that files can be written in it.

    Parameters
    ----------
    folder : path-like
        The folder.
    name : str
        How the user gave it (``"folder"``, ``"--figures"``), named in the error.

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    ValueError
        It cannot be created, or no file can be created in it; the message names ``name`` and
        the folder.
    """
    target = Path(folder)
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"{name} {str(target)!r}: cannot create the folder "
                         f"({error.strerror or error})") from None
    if not can_write_in(target):
        raise ValueError(f"{name} {str(target)!r}: not writable")
    return target


def _sync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable (best effort: not every system can sync a folder)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def atomic_write_bytes(target: str | os.PathLike, data: bytes | bytearray | memoryview, *,
                       before_replace: Callable[[], None] | None = None,
                       checkpoint: bool = False) -> Path:
    """Write ``data`` to ``target`` atomically: the whole new content or the old file untouched.

    Stale temporaries of ``target`` (see :func:`remove_stale_temporaries`) are removed first.
    The data go to a temporary file in the target's folder, which is flushed, synced and renamed
    onto ``target``. A read-only ``target`` (:func:`is_read_only`) is refused, and nothing is
    renamed once a Ctrl-C has arrived in a run that records them
    (:func:`ocp.interrupts.recording_interrupts`).

    Parameters
    ----------
    target : path-like
        File to write (replaced if it exists).
    data : bytes-like
        The complete new content.
    before_replace : callable, optional
        Called with no argument after the data are on disk, just before the rename (e.g. to warn
        that the target changed meanwhile). An exception from it aborts the write.
    checkpoint : bool
        The data are a resumable command's finished work (a library's points, a calibration's
        evaluations): written even after a recorded Ctrl-C, so that a stop keeps them.

    Returns
    -------
    Path
        ``target``.

    Raises
    ------
    OSError
        The file cannot be written (disk full, file size limit, permissions ...). The message
        names ``target``; ``errno`` is that of the failure. No temporary file is left behind.
    PermissionError
        ``target`` is read-only (``errno.EACCES``); nothing is written.
    KeyboardInterrupt
        A recorded Ctrl-C arrived before the rename; ``target`` is unchanged.
    """
    from ocp.interrupts import raise_if_interrupted

    target = Path(target)
    if is_read_only(target):
        raise PermissionError(errno.EACCES, f"cannot write {str(target)!r}: the file is "
                                            f"read-only")
    remove_stale_temporaries(target)
    temporary = temporary_name(target)
    try:
        with open(temporary, "xb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        if before_replace is not None:
            before_replace()
        if not checkpoint:
            raise_if_interrupted()
        os.replace(temporary, target)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        reason = error.strerror or str(error)
        raise OSError(error.errno, f"cannot write {str(target)!r}: {reason}") from error
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    _sync_folder(target.parent if str(target.parent) else Path("."))
    return target
