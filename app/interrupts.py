"""SIGINT and SIGTERM during a solve: one mechanism for ``rodplan solve``, the API and sweeps.

CasADi catches the :class:`Interrupt` (a ``KeyboardInterrupt``) a handler raises inside
IPOPT's iteration callback and returns a failed result, so the handler also records
the interrupt (the caller tells it from a solver failure) and sets
:data:`solvers.backends.STOP`, which the iteration monitor obeys at the next
iteration.  A second interrupt (one iteration may be long) ends the process at
once.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rodplan.solvers.backends import STOP

INTERRUPT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
"""Exit status after an interrupt: 128 + the signal's number, as a shell reports it."""


class Interrupt(KeyboardInterrupt):
    """What the handler raises: a ``KeyboardInterrupt`` to every ``except``, but not that
    exact type.

    CPython 3.11 marks an interrupt unhandled when code run by ``exec`` of a string ends
    with an exception of exactly that type, and a signal can land there during a
    solve (the dataclasses and named tuples that a lazily imported module builds are
    made that way).  The mark stays even once the interrupt is handled, so
    ``python -m rodplan solve``, having written its one line and chosen 143, then killed
    itself with SIGINT (``tests/rodplan/test_solve_faults.py``: about 1 run in 20 with
    SIGTERM after 1.1 s on a loaded machine).  A subclass is not marked.
    """


@contextmanager
def interrupt_flag() -> Iterator[dict[str, Any]]:
    """``{"interrupted": bool, "signal": number}`` for the block, SIGINT and SIGTERM handled.

    In the main thread only (elsewhere signals cannot be handled, and the flag
    stays unset).
    """
    flag: dict[str, Any] = {"interrupted": False, "signal": signal.SIGINT}
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(number, frame):
        if flag["interrupted"]:  # a second one: the solver did not stop (one long step)
            sys.stderr.write("\ninterrupted again: stopped at once\n")
            os._exit(INTERRUPT_CODES.get(number, 130))
        flag["interrupted"] = True
        flag["signal"] = number
        STOP.set()
        raise Interrupt

    STOP.clear()
    previous = {number: signal.signal(number, handler) for number in INTERRUPT_CODES}
    try:
        yield flag
    finally:
        for number, old in previous.items():
            signal.signal(number, old)
        STOP.clear()


__all__ = ["INTERRUPT_CODES", "Interrupt", "interrupt_flag"]
