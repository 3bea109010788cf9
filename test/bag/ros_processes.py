"""Starting and stopping the ROS processes of the recorder tests (each in its own process group)."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parents[1]


def ros_env(domain_id: int | None) -> dict[str, str]:
    """The environment of a test's processes: its own domain (None: the child claims one), discovery on
    this host only."""
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(REPO / "src"), str(HERE), env.get("PYTHONPATH", "")) if p)
    return env


def start(args: list[str], domain_id: int, log: pathlib.Path) -> subprocess.Popen:
    """Start ``python args...`` in a new session (so the whole group can be killed)."""
    handle = open(log, "wb")  # noqa: SIM115 - the child holds it; closed with the process
    return subprocess.Popen([sys.executable, *args], env=ros_env(domain_id), stdout=handle,
                            stderr=subprocess.STDOUT, start_new_session=True)


def start_recorder(bag: pathlib.Path, domain_id: int, log: pathlib.Path,
                   *params: str) -> subprocess.Popen:
    """The recorder node with sim time, recording to ``bag``; extra ``name:=value`` params."""
    args = ["-m", "social_foraging.nodes.recorder", "--ros-args", "-p", "use_sim_time:=true",
            "-p", f"bag_path:={bag}"]
    for param in params:
        args += ["-p", param]
    return start(args, domain_id, log)


def stop(process: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
    """Send ``sig``, wait for the exit code; kill the process group if it does not exit."""
    if process.poll() is None:
        process.send_signal(sig)
    try:
        return process.wait(timeout=timeout)
    finally:
        kill_group(process)


def kill_group(process: subprocess.Popen) -> None:
    """SIGKILL whatever is left of the process's group."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait(timeout=10)


def wait_for(condition, timeout: float, what: str) -> None:
    """Poll ``condition()`` every 50 ms until true; AssertionError after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)
