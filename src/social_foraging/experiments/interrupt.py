"""A bound on Ctrl-C that holds whatever the interpreter is doing: a watchdog process.

Python runs a signal handler only between bytecodes of the main thread, so a main thread inside a long C
call (one that holds the GIL, or one that retries on EINTR) sees Ctrl-C late or never, and no Python timer
thread can help while the GIL is held. The kernel-level part of CPython's handler does run at once: it
writes the signal's number to the wakeup fd (``signal.set_wakeup_fd``) before any bytecode. Here that fd is
a pipe to a small watchdog process (this file, standard library only, started with ``python -S``). On a
SIGINT byte the watchdog gives the process ``grace`` seconds to end on its own, then prints one line and
SIGKILLs it (local workers die with it: ``workers._die_with_parent``). The pipe's end of file, when the
process ends or leaves the ``with`` block, ends the watchdog.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import threading
import time
from typing import Iterator

GRACE_S = 4.0       # the promise is 5 s from Ctrl-C to the end of the process; a SIGKILL takes milliseconds
REAP_TIMEOUT_S = 5.0


def _interrupt_once(signum, frame) -> None:
    # Further Ctrl-Cs would interrupt the clean-up; the watchdog already bounds it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


@contextlib.contextmanager
def interrupt_watchdog(grace: float = GRACE_S) -> Iterator[None]:
    """Within the block, the process ends at most ``grace`` s after its first SIGINT: a KeyboardInterrupt
    as usual (later SIGINTs are ignored), then a SIGKILL from the watchdog if the process is still there.
    Only the main thread can do this; elsewhere the block runs unguarded."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)  # the signal handler must never block on a full pipe
    try:
        watchdog = subprocess.Popen([sys.executable, "-S", "-I", __file__, str(os.getpid()), str(grace)],
                                    stdin=read_end, stdout=subprocess.PIPE)
    finally:
        os.close(read_end)
    # Its first byte says it is reading: from here the grace counts from the signal itself.
    with watchdog.stdout:
        watchdog.stdout.read(1)
    previous_fd = signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    previous_handler = signal.signal(signal.SIGINT, _interrupt_once)
    try:
        yield
    finally:
        if signal.getsignal(signal.SIGINT) is _interrupt_once:
            signal.signal(signal.SIGINT, previous_handler)
            signal.set_wakeup_fd(previous_fd)
            os.close(write_end)
            try:
                watchdog.wait(REAP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                watchdog.kill()
                watchdog.wait()
        # After a Ctrl-C the watchdog stays armed until the process is gone (the kernel closes the pipe
        # then), so the bound covers the interpreter's own shutdown too.


def _watch(pid: int, grace: float) -> int:
    """The watchdog: wait for a SIGINT byte on stdin, then for end of file at most ``grace`` s."""
    # A Ctrl-C or hang-up reaches the whole process group; it is the watched process's to handle.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    os.write(1, b".")
    os.close(1)
    while True:
        data = os.read(0, 256)
        if not data:
            return 0
        if signal.SIGINT in data:
            break
    deadline = time.monotonic() + grace
    while (left := deadline - time.monotonic()) > 0:
        if select.select([0], [], [], left)[0] and not os.read(0, 256):
            return 0
    print(f"error: still running {grace:g} s after Ctrl-C; killed", file=sys.stderr, flush=True)
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    return 0


if __name__ == "__main__":
    sys.exit(_watch(int(sys.argv[1]), float(sys.argv[2])))
