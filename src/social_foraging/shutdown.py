"""A bound on how long a command may take to end once it is asked to stop (Ctrl-C, SIGTERM).

A guard inside the process cannot give that bound: a Python thread (``threading.Timer``) cannot run
while the main thread holds the GIL inside a C call (a DDS teardown, a numba kernel), and Python's
own signal handlers run only between bytecodes. So the bound is kept from outside:
``watch_for_stop()`` starts this file as a watchdog process (standard library only, ``python -S``)
and points the interpreter's C-level wake-up fd (``signal.set_wakeup_fd``) at a pipe to it. The C
signal handler writes the signal number there the moment a stop signal arrives, whatever the
interpreter is doing. ``STOP_LIMIT`` s later, if the command still lives, the watchdog sends it
SIGABRT, on which ``faulthandler`` writes every thread's Python stack to stderr (so a hang names its
place), and SIGKILL half a second after that. When the command exits, the pipe closes and the
watchdog exits with it.
"""

from __future__ import annotations

import faulthandler
import os
import select
import signal
import subprocess
import sys
import time

STOP_LIMIT = 4.5        # s from the stop signal to the forced end: Ctrl-C ends a command within 5 s
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def watch_for_stop(limit: float = STOP_LIMIT) -> None:
    """Bound this process's end to ``limit`` s after its first SIGINT or SIGTERM (main thread only)."""
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    subprocess.Popen([sys.executable, "-S", os.path.abspath(__file__), str(os.getpid()), str(limit)],
                     stdin=read_end, stdout=subprocess.DEVNULL, start_new_session=True)
    os.close(read_end)
    faulthandler.enable(file=sys.__stderr__, all_threads=True)
    signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    for sig in STOP_SIGNALS:
        if signal.getsignal(sig) in (signal.SIG_DFL, None):
            # A C-level handler must be installed for the wake-up fd to hear the signal.
            signal.signal(sig, _default_stop)


def _default_stop(signum, _frame):
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise SystemExit(128 + signum)


def _watch(parent: int, limit: float) -> int:
    """The watchdog: wait for a stop signal's byte (or end of file), then bound the parent's end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the terminal's Ctrl-C is the parent's, not ours
    stops = {int(s) for s in STOP_SIGNALS}
    while True:
        data = os.read(0, 64)
        if not data:
            return 0                                  # the parent exited
        if stops & set(data):
            break
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if not _alive(parent):
            return 0
        # The pipe's end of file: the parent has exited, though as a zombie it still answers kill(pid, 0)
        # (until its own parent reaps it, which may first wait for the stderr this watchdog holds open).
        if select.select([0], [], [], 0.05)[0] and not os.read(0, 64):
            return 0
    for sig, wait in ((signal.SIGABRT, 0.5), (signal.SIGKILL, 0.0)):
        try:
            os.kill(parent, sig)
        except ProcessLookupError:
            return 0
        time.sleep(wait)
    return 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


if __name__ == "__main__":
    sys.exit(_watch(int(sys.argv[1]), float(sys.argv[2])))
