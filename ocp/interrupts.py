"""Ctrl-C that stops the work: CasADi's numerical routines swallow ``KeyboardInterrupt``.

When SIGINT arrives while Ipopt (or a SUNDIALS integrator) runs, CasADi catches the Python
exception, prints a warning and returns a result (Ipopt's status ``NonIpopt_Exception_Thrown``):
a caller that goes on would treat a half-finished solve as an answer. :func:`stop_on_interrupt`
records every SIGINT that arrives inside its block and raises ``KeyboardInterrupt`` when the block
ends, so the interrupt reaches the user whatever CasADi did with it.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def stop_on_interrupt() -> Iterator[None]:
    """Raise ``KeyboardInterrupt`` after the block if SIGINT arrived during it.

    The previous handler still runs at once (so CasADi sees the interrupt and stops its loop
    early); this only makes sure the interrupt is not lost. Outside the main thread, where Python
    delivers no signals, and where SIGINT is ignored or left to the system, it does nothing.
    """
    previous = signal.getsignal(signal.SIGINT)
    if (threading.current_thread() is not threading.main_thread()
            or not callable(previous)):
        yield
        return
    arrived: list[int] = []

    def record(signum: int, frame: Any) -> None:
        arrived.append(signum)
        previous(signum, frame)

    signal.signal(signal.SIGINT, record)
    try:
        yield
    except BaseException as error:
        if arrived and not isinstance(error, KeyboardInterrupt):
            # CasADi can turn the interrupt into another error ("SystemError: ... returned a
            # result with an exception set"): it is still the user's Ctrl-C
            raise KeyboardInterrupt from error
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
    if arrived:
        raise KeyboardInterrupt

