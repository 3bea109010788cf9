"""A bound on how long a command may take to end once it is asked to stop.

A guard on a Python thread (``threading.Timer``) cannot run while the main thread holds the GIL
inside a C call, such as a DDS participant's teardown, so it cannot bound a hang there.
``faulthandler``'s watchdog is a C thread that needs no GIL: when the deadline passes it writes
every thread's Python stack to stderr (so the hang names its place) and ends the process with
``_exit(1)``, whatever the interpreter is doing.
"""

from __future__ import annotations

import faulthandler
import signal
import sys

STOP_LIMIT = 4.5        # s from the stop request to the forced exit: Ctrl-C ends a command within 5 s


def exit_within(seconds: float = STOP_LIMIT) -> None:
    """Arm the watchdog: unless disarmed first, the process ends ``seconds`` from now (exit code 1)."""
    faulthandler.dump_traceback_later(seconds, repeat=False, file=sys.__stderr__, exit=True)


def disarm() -> None:
    """Cancel an armed watchdog."""
    faulthandler.cancel_dump_traceback_later()


def bound_on_interrupt(seconds: float = STOP_LIMIT) -> None:
    """Keep Ctrl-C a KeyboardInterrupt, and arm the watchdog at the first SIGINT (or SIGTERM)."""
    def on_stop(signum, _frame):
        exit_within(seconds)
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGINT, on_stop)
    signal.signal(signal.SIGTERM, on_stop)
