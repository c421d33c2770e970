"""The ``biped`` command: solve, ga, crossval, reproduce, library, calibrate, show, simulate.

:func:`main` is the entry point (``[project.scripts]``); the parser is
:mod:`compare.cli.parser`, the commands :mod:`compare.cli.solve` (single problems),
:mod:`compare.cli.studies` (calibration, library, show) and :mod:`compare.cli.simulate`,
what they share :mod:`compare.cli.common`.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence

from .common import PROGRAM, check_flags
from .errors import CommandError
from .parser import build_parser

__all__ = ["LIBRARIES", "PROGRAM", "build_parser", "main"]


LIBRARIES = ("numpy", "casadi", "h5py", "ocp", "ga", "compare.crossval", "compare.reproduction",
             "compare.store")
"""Imported by :func:`main` before the command runs, with Ctrl-C deferred (:func:`_deferred`)."""


@contextlib.contextmanager
def _deferred() -> Iterator[None]:
    """Record a SIGINT inside the block and raise ``KeyboardInterrupt`` when the block ends.

    An interrupt inside an extension module's import can leave it half-initialised, turn into
    another error (``RuntimeError: Error calling __set_name__``) or mark the interpreter so that
    it kills itself with SIGINT at exit: the imports run to their end, then the interrupt acts.
    """
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield
        return
    arrived: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: arrived.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if arrived:
        raise KeyboardInterrupt


def _caused_by_interrupt(error: BaseException) -> bool:
    """``error`` is a Ctrl-C that Python or CasADi wrapped in another exception."""
    seen: set[int] = set()
    link: BaseException | None = error
    while link is not None and id(link) not in seen:
        if isinstance(link, KeyboardInterrupt):
            return True
        seen.add(id(link))
        link = link.__cause__ or link.__context__
    return False


RANGE_FLAGS = ("--lengths", "--durations")
"""Flags whose value is ``START:STOP:COUNT``, whose START may be negative."""


def _joined_ranges(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--lengths -0.02:0.12:3`` written ``--lengths=-0.02:0.12:3``: argparse
    takes a value that begins with ``-`` and is not a plain number for an option."""
    joined: list[str] = []
    for word in argv:
        if joined and joined[-1] in RANGE_FLAGS and word[:1] == "-" and ":" in word:
            joined[-1] = f"{joined[-1]}={word}"
        else:
            joined.append(word)
    return joined


def _stopped(terminated: list[int]) -> int:
    """The exit status of a command stopped by Ctrl-C (130) or SIGTERM (143), said in one line."""
    print(f"{PROGRAM}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
    return 128 + (signal.SIGTERM if terminated else signal.SIGINT)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``biped``; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    terminated: list[int] = []
    try:
        args = build_parser().parse_args(_joined_ranges(argv))
        with _deferred():                       # Ctrl-C during the imports acts after them
            for library in LIBRARIES:
                importlib.import_module(library)
        from ocp.interrupts import (raise_if_interrupted, recording_interrupts,
                                    terminate_as_interrupt)

        # a Ctrl-C that CasADi swallowed still ends the command; SIGTERM stops it as Ctrl-C does
        with recording_interrupts(), terminate_as_interrupt(terminated):
            check_flags(args)
            status = int(args.handler(args, argv))
            raise_if_interrupted()
            return status
    except BrokenPipeError:  # the reader went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except CommandError as error:
        print(f"{PROGRAM}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _stopped(terminated)
    except Exception as error:
        if _caused_by_interrupt(error):
            return _stopped(terminated)
        from ..workers import MissingExtra

        # bad values, missing or unwritable files, an optional extra not installed
        if isinstance(error, (ValueError, OSError, MissingExtra)):
            print(f"{PROGRAM}: error: {error}", file=sys.stderr)
            return 2
        raise

