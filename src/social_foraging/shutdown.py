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

A node's own end needs a bound too, with its exit status kept: Fast DDS 2.14 can deadlock while a
participant is destroyed as peers' endpoints go away (the main thread loops in
``DomainParticipant::set_listener`` inside rclpy's ``destroy_node``, holding the GIL, while a discovery
thread stays blocked on a mutex in the participant's listener), and the process then never ends, SIGINT
and SIGTERM included.
``bounded_teardown()`` arms a POSIX timer whose expiry runs ``_exit(code)`` on a thread of its own,
started by the C library: no Python runs on it, so the GIL does not matter.
"""

from __future__ import annotations

import ctypes
import faulthandler
import os
import select
import signal
import subprocess
import sys
import time
from contextlib import contextmanager

STOP_LIMIT = 4.5        # s from the stop signal to the forced end: Ctrl-C ends a command within 5 s
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
TEARDOWN_LIMIT = 5.0    # s a node's DDS teardown may take before the process exits with its code regardless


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


@contextmanager
def bounded_teardown(code: int, limit: float = TEARDOWN_LIMIT):
    """Exit the process with ``code`` if the block has not finished ``limit`` s after it began.

    For the DDS teardown at a node's end (``destroy_node``, ``rclpy.try_shutdown``), after everything the
    node writes is written: the exit skips the rest of the teardown, as a SIGKILL would, but keeps the
    status the node chose. Python's buffered stdout and stderr are flushed first; half a second before the
    exit, ``faulthandler`` writes every thread's Python stack to stderr, so a log names the hang. Where the
    C library has no ``timer_create`` (not Linux), ``faulthandler`` ends the process itself, with status 1.
    """
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    timer = _exit_timer(code, limit)
    faulthandler.dump_traceback_later(max(limit - 0.5, 0.1), exit=timer is None, file=sys.__stderr__)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        if timer is not None:
            _LIBC.timer_delete(timer)


class _SigEvent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes) for SIGEV_THREAD: ``function(value)`` on a new C thread."""

    _fields_ = [("value", ctypes.c_void_p), ("signo", ctypes.c_int), ("notify", ctypes.c_int),
                ("function", ctypes.c_void_p), ("attributes", ctypes.c_void_p), ("pad", ctypes.c_int * 8)]


class _TimerSpec(ctypes.Structure):
    """``struct itimerspec``: interval, then first expiry (each ``tv_sec``, ``tv_nsec``)."""

    _fields_ = [("interval_s", ctypes.c_long), ("interval_ns", ctypes.c_long),
                ("value_s", ctypes.c_long), ("value_ns", ctypes.c_long)]


_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None
_SIGEV_THREAD = 2
_CLOCK_MONOTONIC = 1


def _exit_timer(code: int, limit: float) -> ctypes.c_void_p | None:
    """A one-shot monotonic timer that calls the C library's ``_exit(code)`` after ``limit`` s (None: none
    could be made). ``_exit`` takes the sigval's int, which the ABI passes in the first argument register."""
    if _LIBC is None or not hasattr(_LIBC, "timer_create"):
        return None
    event = _SigEvent(value=code & 0xFF, notify=_SIGEV_THREAD,
                      function=ctypes.cast(_LIBC._exit, ctypes.c_void_p).value)
    timer = ctypes.c_void_p()
    if _LIBC.timer_create(_CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
        return None
    seconds, fraction = divmod(max(limit, 0.001), 1.0)
    spec = _TimerSpec(value_s=int(seconds), value_ns=int(fraction * 1e9))
    if _LIBC.timer_settime(timer, 0, ctypes.byref(spec), None) != 0:
        _LIBC.timer_delete(timer)
        return None
    return timer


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
