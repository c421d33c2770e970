"""CasADi functions as machine code: generated C compiled once, cached on disk, else the VM.

:func:`compiled` writes the C code of a :class:`casadi.Function` (``casadi.CodeGenerator``),
compiles it with the C compiler into a shared library and loads it with ``casadi.external``.
The library is cached in :func:`cache_directory` under a name made of the function's name and the
SHA-256 of its C code, the compiler command and the CasADi version, so a changed function, flag or
CasADi gets a new file and an unchanged one is compiled once per machine, not per process.

A compile goes to a temporary file in the cache directory that is synced and renamed into place
(``os.replace``) when it is complete, beside a ``.sha256`` file of its bytes written the same
way. A library is loaded only when its bytes match that digest: a killed compile, a crash of the
machine or a damaged file is never handed to the dynamic loader (a truncated library would kill
the process with SIGBUS); such a file is deleted and compiled again (the temporary files are
removed on every exit, Ctrl-C included). A compile holds an advisory lock on its library's lock
file (``.<library>.lock``, empty, kept in the cache), so processes that start together on a cold
cache compile each kernel once and different kernels at the same time. A compile's temporary
files carry its library's name (``.tmp-<library>-…``); one found while that library's lock is
free was left by a compile that was killed (``kill -9``): the first :func:`compiled` of a
process removes such files.

Trust: a library is machine code that the process runs, so only the user's own cache is loaded.
The cache directory and its missing parents are created mode 0700, libraries 0700 and digests
0600; a directory or library that another user owns, or that group or others may write, is not
loaded (the digest shows a file whole, not who wrote it). Without a compiler, when the compile
or the load fails, or when the cache is not trusted, :func:`compiled` returns the function
itself, which CasADi evaluates in its virtual machine (the same numbers,
``tests/test_ga_speed.py``; 5 to 10× slower), and one line on standard error says why, once per
process. When the cache is switched off it does so without a word.

Environment:

- ``PRISMATIC_BIPED_CACHE``: the cache directory; ``off`` (or ``0``, ``none``, empty) compiles
  nothing and uses the VM. Default ``$XDG_CACHE_HOME/prismatic-biped``, else
  ``~/.cache/prismatic-biped``.
- ``CC``: the C compiler (default ``gcc``, else ``cc``, found on ``PATH``).
"""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import sys
import shutil
import stat
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import casadi as ca

# HAS_FLOCK: fcntl.flock exists (POSIX), and compiles lock their library; else nothing is locked
try:
    import fcntl
    HAS_FLOCK = True
except ImportError:                                  # pragma: no cover - not POSIX
    HAS_FLOCK = False

CACHE_VARIABLE = "PRISMATIC_BIPED_CACHE"
"""Environment variable naming the cache directory, or ``off`` for no compilation."""

OFF = ("", "0", "off", "none", "false", "no")
"""Values of :data:`CACHE_VARIABLE` (case-insensitive) that switch compilation off."""

FLAGS = ("-O1", "-ffp-contract=off", "-shared", "-fPIC")
"""Compiler flags: ``-O1`` compiles the GA's kernel in about half the time of ``-O2`` and runs
it within 20 % of ``-O2``'s speed; ``-ffp-contract=off`` forbids fused multiply-adds, so the
compiled kernel gives the VM's numbers bit for bit whatever optimisation ``$CC`` asks for."""

COMPILE_TIMEOUT = 600.0
"""Longest compile [s]; a slower one is abandoned (the VM is used)."""


def cache_directory() -> Path | None:
    """Where compiled functions are kept, or ``None`` when compilation is switched off.

    Returns
    -------
    pathlib.Path or None
        ``$PRISMATIC_BIPED_CACHE``, else ``$XDG_CACHE_HOME/prismatic-biped``, else
        ``~/.cache/prismatic-biped``; ``None`` if ``PRISMATIC_BIPED_CACHE`` is one of
        :data:`OFF`.
    """
    value = os.environ.get(CACHE_VARIABLE)
    if value is not None:
        return None if value.strip().lower() in OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "prismatic-biped"


def compiler() -> list[str] | None:
    """The C compiler command (``$CC``, else ``gcc``, else ``cc``), or ``None`` if none is found."""
    command = shlex.split(os.environ.get("CC", ""))
    if command and shutil.which(command[0]):
        return command
    for name in ("gcc", "cc"):
        if shutil.which(name):
            return [name]
    return None


def library_path(function: ca.Function, directory: Path, command: list[str]) -> tuple[Path, str]:
    """The cached library of ``function`` and its C code.

    Parameters
    ----------
    function : casadi.Function
        The function to compile.
    directory : pathlib.Path
        The cache directory.
    command : list of str
        The compiler command (part of the key).

    Returns
    -------
    path : pathlib.Path
        ``<directory>/<name>-<key>.so``, ``key`` the first 20 hex digits of the SHA-256 of the C
        code, the command, :data:`FLAGS`, the CasADi version and the machine (architecture,
        operating system, processor: a cache shared between hosts keeps one library per kind).
    code : str
        The generated C code.
    """
    generator = ca.CodeGenerator(f"{function.name()}.c")
    generator.add(function)
    code = generator.dump()
    host = [platform.machine(), sys.platform, platform.processor()]
    key = hashlib.sha256("\n".join([code, *command, *FLAGS, ca.__version__, *host]).encode()
                         ).hexdigest()
    return directory / f"{function.name()}-{key[:20]}.so", code


def _compile(code: str, target: Path, command: list[str]) -> None:
    """Compile ``code`` into ``target`` through temporary files renamed into place."""
    make_private(target.parent)
    temporary: list[str] = []
    try:
        prefix = f"{TEMPORARY_PREFIX}{target.name}-"
        handle, source = tempfile.mkstemp(dir=target.parent, prefix=prefix, suffix=".c")
        temporary.append(source)
        with os.fdopen(handle, "w") as stream:
            stream.write(code)
        handle, library = tempfile.mkstemp(dir=target.parent, prefix=prefix, suffix=".so")
        os.close(handle)
        temporary.append(library)
        subprocess.run([*_with_parent(), *command, *FLAGS, "-o", library, source], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=COMPILE_TIMEOUT)
        with open(library, "rb") as stream:
            content = stream.read()
            os.fsync(stream.fileno())
        handle, digest = tempfile.mkstemp(dir=target.parent, prefix=prefix, suffix=".sha256")
        temporary.append(digest)
        with os.fdopen(handle, "w") as stream:
            stream.write(hashlib.sha256(content).hexdigest())
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(library, 0o700)
        os.replace(library, target)
        temporary.remove(library)
        os.replace(digest, _digest_path(target))
        temporary.remove(digest)
    finally:
        for path in temporary:
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass


_DIE_WITH_PARENT = """\
import ctypes, os, sys
parent = int(sys.argv[1])
ctypes.CDLL(None, use_errno=True).prctl(1, 9)   # PR_SET_PDEATHSIG, SIGKILL
if os.getppid() != parent:                      # the parent died before prctl
    sys.exit(1)
os.execvp(sys.argv[2], sys.argv[2:])
"""


def _with_parent() -> list[str]:
    """A prefix that makes the compiler die with this process (Linux; elsewhere nothing).

    A compiler left running by a killed ``biped`` would write its temporary library after the
    next run cleared the killed compile's files (:func:`clear_killed_compiles`).
    """
    if not sys.platform.startswith("linux"):
        return []
    return [sys.executable, "-c", _DIE_WITH_PARENT, str(os.getpid())]


def _digest_path(library: Path) -> Path:
    return library.with_name(library.name + ".sha256")


def _intact(library: Path) -> bool:
    """The library exists and its bytes match its ``.sha256`` file."""
    try:
        expected = _digest_path(library).read_text().strip()
        return hashlib.sha256(library.read_bytes()).hexdigest() == expected
    except OSError:
        return False


def _discard(library: Path) -> None:
    for path in (library, _digest_path(library)):
        try:
            path.unlink()
        except FileNotFoundError:
            pass


LOCK_SUFFIX = ".lock"
TEMPORARY_PREFIX = ".tmp-"


def _lock_path(library: Path) -> Path:
    return library.with_name(f".{library.name}{LOCK_SUFFIX}")


def _open_lock(path: Path) -> int:
    """An open descriptor of ``path`` (a lock file, created if missing, or a directory)."""
    return os.open(path, os.O_RDONLY | (os.O_CREAT if not path.is_dir() else 0), 0o644)


def _lock(path: Path) -> int:
    """An open descriptor of ``path`` holding its exclusive ``flock``, once no other process
    holds it (the lock goes with the descriptor's close)."""
    handle = _open_lock(path)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
    except OSError:
        os.close(handle)
        raise
    return handle


def _try_lock(path: Path) -> int | None:
    """An open descriptor of ``path`` holding its exclusive ``flock`` (the lock goes with the
    descriptor's close), or ``None`` when another process holds it."""
    handle = _open_lock(path)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(handle)
        return None
    return handle


@contextmanager
def _locked(library: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock (``fcntl.flock``) on ``library``'s lock file: worker
    processes that start on a cold cache wait for one compile of a kernel instead of compiling it
    at once (and discarding each other's half-renamed files), while other kernels compile beside
    it. Without ``fcntl`` (Windows) nothing is locked, and the renames keep every file whole
    either way."""
    if not HAS_FLOCK:                                # pragma: no cover - not POSIX
        yield
        return
    make_private(library.parent)
    handle = _lock(_lock_path(library))
    try:
        yield
    finally:
        os.close(handle)                             # closing releases the lock


def _owner_lock(directory: Path, temporary: str) -> Path:
    """The lock that a compile holds while ``temporary`` is its: its library's lock file, or
    the directory for a temporary that names no library."""
    library, dash, _ = temporary[len(TEMPORARY_PREFIX):].rpartition("-")
    return _lock_path(directory / library) if dash and library.endswith(".so") else directory


@cache
def clear_killed_compiles(directory: Path) -> list[Path]:
    """Remove the temporary files (``.tmp-*``) that killed compiles left in ``directory``.

    Done once per process and directory; a temporary is removed only when the lock of its
    compile (its library's lock file, else the directory) is free at once: a running compile
    holds it, and its files are its own.

    Returns
    -------
    list of pathlib.Path
        The files removed.
    """
    if not HAS_FLOCK:                                # pragma: no cover - not POSIX
        return []
    try:
        leftovers = sorted(entry.name for entry in os.scandir(directory)
                           if entry.name.startswith(TEMPORARY_PREFIX))
    except OSError:
        return []
    removed = []
    for name in leftovers:
        handle = _try_lock(_owner_lock(directory, name))
        if handle is None:                           # a compile runs: leave its files alone
            continue
        try:
            os.unlink(directory / name)
            removed.append(directory / name)
        except FileNotFoundError:
            pass
        finally:
            os.close(handle)                         # closing releases the lock
    return removed


def make_private(directory: Path) -> None:
    """Create ``directory`` and its missing parents, each mode 0700 (whatever the umask)."""
    missing = []
    while not os.path.lexists(directory):
        missing.append(directory)
        if directory.parent == directory:
            break
        directory = directory.parent
    for folder in reversed(missing):
        try:
            os.mkdir(folder, 0o700)
        except FileExistsError:
            pass


def untrusted(path: Path) -> str | None:
    """Why ``path`` (the cache directory or a file in it) is not to be trusted, or ``None``:
    another user owns it, or group or others may write it."""
    try:
        info = os.stat(path)
    except OSError as error:
        return f"cannot be examined ({error.strerror or error})"
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        return f"is owned by user id {info.st_uid}, not by this user ({os.getuid()})"
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"is writable by others (mode {stat.S_IMODE(info.st_mode):o})"
    return None


_SAID: set[str] = set()
"""The fall-back lines already printed by this process."""


def _fall_back(function: ca.Function, reason: str) -> ca.Function:
    """``function`` itself (CasADi's VM), after one line on standard error saying ``reason``
    (once per process and reason)."""
    if reason not in _SAID:
        _SAID.add(reason)
        print(f"prismatic-biped: {reason}; {function.name()} and the other compiled kernels run "
              f"in CasADi's virtual machine instead (the same numbers, 5 to 10 times slower)",
              file=sys.stderr, flush=True)
    return function


@cache
def _load(name: str, path: str) -> ca.Function:
    return ca.external(name, path)


def compiled(function: ca.Function) -> ca.Function:
    """``function`` as compiled code from the cache (compiled on first use), else itself.

    Parameters
    ----------
    function : casadi.Function
        An SX function with code generation (no external calls).

    Returns
    -------
    casadi.Function
        The same inputs and outputs: an ``external`` function of the cached library, or
        ``function`` (CasADi's VM) when compilation is off, or, with one line on standard error
        saying why, when no compiler is found, the cache directory or the library is not the
        user's own (:func:`untrusted`), or the compile or the load fails.
    """
    directory = cache_directory()
    if directory is None:
        return function
    command = compiler()
    if command is None:
        return _fall_back(function, "no C compiler found ($CC, gcc or cc)")
    try:
        make_private(directory)
    except OSError as error:
        return _fall_back(function, f"the kernel cache {str(directory)!r} cannot be created "
                                    f"({error.strerror or error})")
    reason = untrusted(directory)
    if reason is not None:
        return _fall_back(function, f"the kernel cache {str(directory)!r} {reason}: nothing "
                                    f"in it is loaded")
    try:
        clear_killed_compiles(directory)
        path, code = library_path(function, directory, command)
        if not _intact(path):                        # missing, half-written or damaged
            with _locked(path):                      # one compile per library at a time
                if not _intact(path):                # (another process may have done it)
                    _discard(path)
                    _compile(code, path, command)
            if not _intact(path):
                return _fall_back(function, f"the compiled {path.name} is not whole")
        for item in (path, _digest_path(path)):
            reason = untrusted(item)
            if reason is not None:
                return _fall_back(function, f"the cached {str(item)!r} {reason}: it is not "
                                            f"loaded")
        return _load(function.name(), str(path))
    except (OSError, subprocess.SubprocessError, RuntimeError) as error:
        return _fall_back(function, f"compiling or loading {function.name()} failed "
                                    f"({type(error).__name__}: {' '.join(str(error).split())[:160]})")


__all__ = ["CACHE_VARIABLE", "cache_directory", "clear_killed_compiles", "compiled", "compiler",
           "library_path", "make_private", "untrusted"]
