"""shutdown.bounded_teardown: a teardown stuck in C with the GIL held still ends the process, with its status."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX timers of the C library")

# The child arms the bound, then either returns at once or sleeps in libc through ctypes.PyDLL, which
# keeps the GIL: no Python thread or signal handler of its own could run, as in Fast DDS's deadlock.
CHILD = textwrap.dedent("""
    import ctypes, sys
    from social_foraging.shutdown import bounded_teardown

    def stuck_in_c():
        ctypes.PyDLL(None).sleep(120)

    code, limit, hang = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == "hang"
    print("outputs written")           # buffered (a pipe): the bound flushes it before it arms
    with bounded_teardown(code, limit):
        if hang:
            stuck_in_c()
    print("teardown done")
    sys.exit(0)
""")


def run_child(code: int, limit: float, mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CHILD, str(code), str(limit), mode],
                          capture_output=True, text=True, timeout=60)


def test_a_teardown_stuck_with_the_gil_held_exits_with_the_nodes_status_and_names_its_place():
    done = run_child(7, 1.0, "hang")
    assert done.returncode == 7, done
    assert done.stdout.splitlines() == ["outputs written"]          # nothing buffered was lost
    assert "in stuck_in_c" in done.stderr, done.stderr               # faulthandler's stack names the hang


def test_a_teardown_that_finishes_leaves_the_exit_to_the_process():
    done = run_child(7, 30.0, "finish")
    assert done.returncode == 0, done
    assert done.stdout.splitlines() == ["outputs written", "teardown done"]
    assert "stuck_in_c" not in done.stderr and "Timeout" not in done.stderr, done.stderr


def test_an_exit_status_past_a_byte_is_the_one_the_os_would_report():
    done = run_child(256 + 3, 0.5, "hang")
    assert done.returncode == 3, done
