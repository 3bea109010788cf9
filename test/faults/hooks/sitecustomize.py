"""Fault hooks for the team's child processes, loaded by Python at start-up when this directory is on
PYTHONPATH (test_fault_crash.py puts it there). Nothing here runs unless its variable is set.

SOCIAL_FORAGING_TEST_CRASH_AT_TICK=N   world_sim: the sequencer raises KeyError(0) when asked for tick N
SOCIAL_FORAGING_TEST_HOLD_GIL=DIR      robot nodes: once rclpy is initialised, a thread writes DIR/<pid>
                                       and enters a C call (libc sleep) through ctypes.PyDLL, which keeps
                                       the GIL for its whole length: no Python code of the process runs
                                       again, and SIGTERM (handled by rclpy) does not end it
"""

import os
import sys


def _module() -> str:
    argv = getattr(sys, "orig_argv", [])
    return argv[argv.index("-m") + 1] if "-m" in argv[:-1] else ""


def _crash_world(tick: int) -> None:
    from social_foraging.world import sequencer

    original = sequencer.WorldSequencer.advance

    def advance(self, commands, requests):
        if self.tick + 1 >= tick:
            raise KeyError(0)
        return original(self, commands, requests)

    sequencer.WorldSequencer.advance = advance


def _hold_gil(directory: str) -> None:
    import ctypes
    import threading
    import time

    def hold():
        # Wait until rclpy.init has installed its signal handlers, as when a node loads its policy:
        # SIGTERM then no longer ends the process by default, and no handler can run without the GIL.
        while not (sys.modules.get("rclpy") is not None and hasattr(sys.modules["rclpy"], "ok")
                   and sys.modules["rclpy"].ok()):
            time.sleep(0.01)
        with open(os.path.join(directory, str(os.getpid())), "w") as marker:
            marker.write("holding\n")
        ctypes.PyDLL(None).sleep(600)

    threading.Thread(target=hold, daemon=True).start()


if _module() == "social_foraging.nodes.world_sim" and os.environ.get("SOCIAL_FORAGING_TEST_CRASH_AT_TICK"):
    _crash_world(int(os.environ["SOCIAL_FORAGING_TEST_CRASH_AT_TICK"]))
if _module() == "social_foraging.nodes.robot" and os.environ.get("SOCIAL_FORAGING_TEST_HOLD_GIL"):
    _hold_gil(os.environ["SOCIAL_FORAGING_TEST_HOLD_GIL"])
