"""Ctrl-C that stops the work: CasADi's numerical routines swallow ``KeyboardInterrupt``.

When SIGINT arrives while Ipopt (or a SUNDIALS integrator) runs, CasADi catches the Python
exception, prints a warning and returns a result (Ipopt's status ``NonIpopt_Exception_Thrown``):
a caller that goes on would treat a half-finished solve as an answer. :func:`stop_on_interrupt`
records every SIGINT that arrives inside its block and raises ``KeyboardInterrupt`` when the block
ends, so the interrupt reaches the user whatever CasADi did with it.

A command that must honour every Ctrl-C of its whole run (the ``biped`` command) wraps it in
:func:`recording_interrupts`: every SIGINT of the run is recorded, and :func:`raise_if_interrupted`,
called before anything is written, raises ``KeyboardInterrupt`` if one arrived, even if CasADi
swallowed it while it built a graph outside any :func:`stop_on_interrupt` block. Inside it, the
warning CasADi prints when it catches the interrupt (``WARNING("KeyboardInterruptException")``)
is dropped from ``sys.stderr``: the ``KeyboardInterrupt`` that follows reports it.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

_RECORDED: list[int] = []
"""The SIGINTs that arrived inside :func:`recording_interrupts` (empty outside it)."""


@contextmanager
def _recorded_into(arrived: list[int]) -> Iterator[bool]:
    """Inside the block, every SIGINT is appended to ``arrived`` and then handled by the handler
    it had before; yields whether it is recorded (not outside the main thread, where Python
    delivers no signals, nor where SIGINT is ignored or left to the system)."""
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield False
        return

    def record(signum: int, frame: Any) -> None:
        arrived.append(signum)
        previous(signum, frame)

    signal.signal(signal.SIGINT, record)
    try:
        yield True
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def stop_on_interrupt() -> Iterator[None]:
    """Raise ``KeyboardInterrupt`` after the block if SIGINT arrived during it.

    The previous handler still runs at once (so CasADi sees the interrupt and stops its loop
    early); this only makes sure the interrupt is not lost. Outside the main thread, where Python
    delivers no signals, and where SIGINT is ignored or left to the system, it does nothing.
    """
    arrived: list[int] = []
    with _recorded_into(arrived):
        try:
            yield
        except BaseException as error:
            if arrived and not isinstance(error, KeyboardInterrupt):
                # CasADi can turn the interrupt into another error ("SystemError: ... returned
                # a result with an exception set"): it is still the user's Ctrl-C
                raise KeyboardInterrupt from error
            raise
    if arrived:
        raise KeyboardInterrupt


@contextmanager
def recording_interrupts() -> Iterator[None]:
    """Record every SIGINT that arrives inside the block; each still raises ``KeyboardInterrupt``.

    Inside, :func:`raise_if_interrupted` raises if any SIGINT arrived, also one that CasADi
    caught and dropped. Outside the main thread, or where SIGINT is ignored or left to the
    system, nothing is recorded.
    """
    _RECORDED.clear()
    with _recorded_into(_RECORDED) as recorded:
        if not recorded:
            yield
            return
        filtered = _WithoutInterruptWarnings(sys.stderr)
        sys.stderr = filtered
        try:
            yield
        finally:
            _RECORDED.clear()
            sys.stderr = filtered.release()


_CASADI_LINE = "CasADi - "
_INTERRUPT_WARNING = 'WARNING("KeyboardInterruptException")'


class _WithoutInterruptWarnings:
    """A text stream that passes everything on except CasADi's interrupt warning lines.

    CasADi writes its warning in pieces; a line that begins as CasADi's does is held until its
    newline and dropped if it is the interrupt warning. All other text (progress bars' carriage
    returns included) passes at once.
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self._held = ""

    def write(self, text: str) -> int:
        self._held += text
        while self._held:
            if self._held.startswith(_CASADI_LINE) or _CASADI_LINE.startswith(self._held):
                end = self._held.find("\n")
                if end < 0:
                    break  # a CasADi line (or its start) without its newline yet: hold it
                line, self._held = self._held[:end + 1], self._held[end + 1:]
                if _INTERRUPT_WARNING not in line:
                    self._stream.write(line)
                continue
            end = self._held.find("\n")
            cut = len(self._held) if end < 0 else end + 1
            self._stream.write(self._held[:cut])
            self._held = self._held[cut:]
        return len(text)

    def flush(self) -> None:
        self._stream.flush()  # what is held is the start of a CasADi line: it waits for its end

    def release(self) -> Any:
        """Write what is held and return the stream this one wraps."""
        self._stream.write(self._held)
        self._held = ""
        self._stream.flush()
        return self._stream

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextmanager
def terminate_as_interrupt(arrived: list[int]) -> Iterator[None]:
    """Inside the block, SIGTERM (a cluster's preemption, ``kill``) is handled as the Ctrl-C it
    asks for: appended to ``arrived``, then passed to the SIGINT handler of the moment (so the
    records of :func:`stop_on_interrupt` and :func:`recording_interrupts` see it, and
    ``KeyboardInterrupt`` ends the work the same way). A process forked inside the block (a
    pool's worker) keeps SIGTERM's default action. Outside the main thread nothing is
    changed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    owner = os.getpid()

    def interrupt(signum: int, frame: Any) -> None:
        if os.getpid() != owner:     # a forked worker: ended as SIGTERM ends it, in silence
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        arrived.append(signum)
        handler = signal.getsignal(signal.SIGINT)
        if callable(handler):
            handler(signal.SIGINT, frame)
        else:
            raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def raise_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT arrived inside :func:`recording_interrupts`."""
    if _RECORDED:
        raise KeyboardInterrupt
