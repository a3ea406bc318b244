"""Ctrl-C held while Drake runs the diagram, raised as ``KeyboardInterrupt`` after.

Python delivers SIGINT by raising ``KeyboardInterrupt`` at the next bytecode the main
thread runs. While a ``Simulator`` advances, that is inside one of the diagram's Python
callbacks (an output calculation, an update), under pybind11: there the exception can
come out as another one (pybind11 reports a conversion that a pending interrupt broke as
"incompatible function arguments", a ``TypeError``) or leave a half-done update. A run on
hardware must turn Ctrl-C into "stop every robot, write the logs, exit 130", so
:func:`held_interrupts` records the signal while Drake runs and raises
``KeyboardInterrupt`` once ``AdvanceTo`` has returned: at most one chunk (50 ms of
scenario time by default) later.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


@contextmanager
def held_interrupts():
    """Within the block SIGINT is recorded, not raised; on leaving it a recorded SIGINT
    raises ``KeyboardInterrupt`` (unless the block raised). Off the main thread, or where
    SIGINT is not Python's default handler (ignored, or the caller's own), it does
    nothing."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    received = []

    def record(signum, frame):
        received.append(signum)

    signal.signal(signal.SIGINT, record)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if received:
        raise KeyboardInterrupt
