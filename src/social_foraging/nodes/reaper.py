"""The team's reaper: ends run_team's children when run_team dies, however it dies.

run_team starts this script first, in a session of its own, with the read end of a pipe as stdin
and keeps the write end; it writes ``group <pgid>`` once the children's process group exists and
``done`` after it has stopped them itself. When the pipe reaches end of file without ``done`` (the
kernel closes run_team's end when it dies: SIGKILL, the OOM killer, a crash) the reaper sends
SIGTERM to every group, and SIGKILL after ``grace`` seconds to whatever is left; then it deletes
every network namespace named in a ``netns <name>`` line (``hosts.SimulatedHosts``). Unlike the
children's own SIGTERM handlers this needs nothing of theirs: a child busy in a C call that holds
its GIL, or loading a large policy, is ended all the same.

Standard library only and started with ``python -S``, so it is up in milliseconds and small.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

POLL = 0.05   # s between checks that a group is gone during the grace


def _alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _signal(groups: list[int], sig: int) -> None:
    for pgid in groups:
        try:
            os.killpg(pgid, sig)
        except (ProcessLookupError, PermissionError):
            pass


def main(argv: list[str]) -> int:
    """Wait for run_team's end of the pipe to close; end its children's groups unless it said ``done``."""
    grace = float(argv[1]) if len(argv) > 1 else 2.0
    # A Ctrl-C or hang-up meant for run_team's terminal is not for the reaper.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    groups: list[int] = []
    namespaces: list[str] = []
    for line in sys.stdin:
        words = line.split()
        if words[:1] == ["done"]:
            return 0
        if len(words) == 2 and words[0] == "group":
            groups.append(int(words[1]))
        if len(words) == 2 and words[0] == "netns":
            namespaces.append(words[1])
    _signal(groups, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and any(_alive(g) for g in groups):
        time.sleep(POLL)
    _signal(groups, signal.SIGKILL)
    for name in reversed(namespaces):
        subprocess.run(["ip", "netns", "del", name], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
