"""The executors (nodes/spin.py): lockstep gives the same trials whichever executor spins the team (the
EventsExecutor is the default, the SingleThreadedExecutor an option)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from team_support import (REPO, SMALL_SCENARIO, local_completion_times, ros_env,  # noqa: E402
                          run_team_cli, table_rows, train_small_policy)

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_a_single_threaded_executor_team_gives_exactly_the_trials_of_the_in_process_team(tmp_path, domain):
    policy = train_small_policy(tmp_path / "policy.npz")
    done = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--trials", "2", "--policy", str(policy),
                         "--no-record", "--executor", "single_threaded", "--run-dir", str(tmp_path / "run")],
                        domain)
    assert done.returncode == 0, done.stdout + done.stderr
    assert all(row[1] == "yes" for row in table_rows(done.stdout))
    params = (tmp_path / "run" / "team_params.yaml").read_text()
    assert params.count("executor: single_threaded") == 2   # the robots' shared value and world_sim's
    world = json.loads((tmp_path / "run" / "world.json").read_text())
    assert [t["completion_time"] for t in world["trials"]] == local_completion_times(policy, 2)


@pytest.mark.parametrize("node", ["robot", "world_sim"])
def test_an_unknown_executor_is_refused_with_one_line(tmp_path, domain, node):
    params = tmp_path / "team.yaml"
    params.write_text((REPO / "config" / "team_params.yaml").read_text()
                      .replace("executor: events", "executor: fastest"))
    argv = [sys.executable, "-m", f"social_foraging.nodes.{node}", "--ros-args", "--params-file", str(params)]
    if node == "robot":
        argv[4:4] = ["-r", "__ns:=/robot_1"]
    done = subprocess.run(argv, env=ros_env(domain), capture_output=True, text=True, timeout=60, cwd=REPO)
    assert done.returncode == 2, done.stderr
    assert "executor" in done.stderr and "fastest" in done.stderr and "Traceback" not in done.stderr


# A node process whose subscription callback is at work when SIGINT comes: the callback signals its own
# process, sleeps (Python runs its signal handler inside that sleep, so inside the callback), then publishes, as a
# robot answering its tick does.
STOPPED_IN_A_CALLBACK = """
import os, signal, sys, time
import rclpy
from std_msgs.msg import Empty
from social_foraging.nodes.spin import init_rclpy, make_executor, spin_until

init_rclpy(None)
node = rclpy.create_node("stopped_in_a_callback")
kicks = node.create_publisher(Empty, "kick", 10)
answers = node.create_publisher(Empty, "answer", 10)

def on_kick(_msg):
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.5)
    answers.publish(Empty())
    print("the callback ended", flush=True)

node.create_subscription(Empty, "kick", on_kick, 10)
node.create_timer(0.1, lambda: kicks.publish(Empty()))
spin_until(make_executor(sys.argv[1]), node)
print("stopped", flush=True)
"""


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_sigint_inside_a_callback_lets_it_end_and_stops_the_node_without_an_error_log(domain, executor):
    done = subprocess.run([sys.executable, "-c", STOPPED_IN_A_CALLBACK, executor], env=ros_env(domain),
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.splitlines() == ["the callback ended", "stopped"], done.stdout + done.stderr
    assert "Exception in" not in done.stderr and "KeyboardInterrupt" not in done.stderr, done.stderr


STOPPED_WHILE_STARTING = """
import os, signal, time
from social_foraging.nodes.spin import init_rclpy

init_rclpy(None)
try:
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5)
    print("not stopped", flush=True)
except KeyboardInterrupt:
    print("stopped while starting", flush=True)
"""


def test_a_stop_signal_before_the_node_serves_stops_its_start_at_once(domain):
    done = subprocess.run([sys.executable, "-c", STOPPED_WHILE_STARTING], env=ros_env(domain),
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert done.stdout.splitlines() == ["stopped while starting"], done.stdout + done.stderr
