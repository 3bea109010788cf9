"""The Ctrl-C bound holds while the main thread is stuck in a C call that holds the GIL, where no Python signal
handler or timer thread can run: the watchdog process ends it, and is gone itself."""

import os
import signal
import subprocess
import sys

from social_foraging.experiments.interrupt import GRACE_S

from dask_processes import REPO, wait_for
from study_support import alive

# deque consuming 10^13 items of itertools.repeat: one C call that holds the GIL for hours and never runs the
# bytecode loop or checks for signals, so no Python signal handler runs until it returns.
STUCK = """
import collections, itertools
from social_foraging.experiments.interrupt import interrupt_watchdog
with interrupt_watchdog():
    print("ready", flush=True)
    collections.deque(itertools.repeat(None, 10**13), maxlen=0)
print("the C call returned", flush=True)
"""


def cpu_seconds(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_ctrl_c_ends_a_process_stuck_in_a_c_call_within_5_s():
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    stuck = subprocess.Popen([sys.executable, "-c", STUCK], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=env)
    try:
        assert stuck.stdout.readline() == "ready\n"
        # Past the print, only the C call spends CPU: a quarter second of it means the process is inside.
        start = cpu_seconds(stuck.pid)
        wait_for(lambda: cpu_seconds(stuck.pid) > start + 0.25, "the C call to run")
        children = [int(pid) for pid in
                    open(f"/proc/{stuck.pid}/task/{stuck.pid}/children").read().split()]
        assert len(children) == 1  # the watchdog
        stuck.send_signal(signal.SIGINT)
        stdout, stderr = stuck.communicate(timeout=5)
    finally:
        stuck.kill()
        stuck.wait()
    assert stuck.returncode == -signal.SIGKILL, stderr
    assert stderr.strip() == f"error: still running {GRACE_S:g} s after Ctrl-C; killed"
    assert stdout == ""
    wait_for(lambda: not alive(children[0]), "the watchdog to be gone", timeout=5)
