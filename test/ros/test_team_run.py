"""scripts/run_team.py end to end: real processes on real DDS, lockstep determinism, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from team_support import (REPO, SMALL_SCENARIO, local_completion_times, ros_env,  # noqa: E402
                          run_team_cli, table_rows, train_small_policy)


@pytest.fixture(scope="module")
def policy(tmp_path_factory):
    return train_small_policy(tmp_path_factory.mktemp("team_policy") / "policy.npz")


def test_two_lockstep_runs_with_the_same_seed_give_the_same_trials(policy, tmp_path, domain):
    outputs = []
    for k in range(2):
        done = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--trials", "2", "--policy", str(policy),
                             "--no-record", "--run-dir", str(tmp_path / f"run{k}")], domain)
        assert done.returncode == 0, done.stdout + done.stderr
        assert done.stdout.strip().splitlines()[-1].startswith("real-time factor: ")
        outputs.append(table_rows(done.stdout))
    first, second = outputs
    assert len(first) == 2 and all(row[1] == "yes" for row in first)
    completion = [float(row[2]) for row in first]
    assert completion == [float(row[2]) for row in second]
    assert [row[5:] for row in first] == [row[5:] for row in second]      # roles, conflicts, aborts, distance
    exact = [[t["completion_time"] for t in json.loads((tmp_path / f"run{k}" / "world.json").read_text())["trials"]]
             for k in (0, 1)]
    assert exact[0] == exact[1] == local_completion_times(policy, 2)
    # The world announced the end of its run and every robot ended by itself, exit code 0.
    processes = json.loads((tmp_path / "run0" / "processes.json").read_text())
    robots = [name for name in processes["exit_codes"] if name.startswith("robot")]
    assert robots and all(processes["exit_codes"][name] == 0 for name in robots), processes
    assert not set(robots) & set(processes["stopped"]), processes


def test_robots_started_alone_exit_when_the_world_goes_silent(policy, tmp_path, domain):
    """Robots as on other hosts (their own processes from the parameter file): when the world dies
    mid-run, announcing nothing, each robot exits 0 once it has heard no tick for the silence timeout."""
    import os
    import signal
    import time
    run_dir = tmp_path / "run"
    made = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--trials", "50", "--policy", str(policy), "--no-record",
                         "--params-only", "--run-dir", str(run_dir), "--world-silence-timeout", "6"], domain)
    assert made.returncode == 0, made.stderr
    params = str(run_dir / "team_params.yaml")
    env = ros_env(domain)

    def start(*argv):
        return subprocess.Popen([sys.executable, "-m", *argv, "--params-file", params], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    robots = [start("social_foraging.nodes.robot", "--ros-args", "-r", f"__ns:=/robot_{k}") for k in (1, 2, 3)]
    world = start("social_foraging.nodes.world_sim", "--ros-args")
    try:
        deadline = time.monotonic() + 90
        while not (run_dir / "world.json").exists() or '"trials": []' in (run_dir / "world.json").read_text():
            assert world.poll() is None and time.monotonic() < deadline, "the world never finished a trial"
            time.sleep(0.2)
        world.kill()            # no announcement: only the silence tells the robots
        for robot in robots:
            assert robot.wait(timeout=60) == 0, robot.stderr.read()
    finally:
        for child in (*robots, world):
            if child.poll() is None:
                os.killpg(child.pid, signal.SIGKILL)
            child.wait(timeout=10)


@pytest.mark.parametrize("edit, message", [
    (lambda text: text.replace("type: S_P1", "type: X2"), "robots[2].type: unknown robot type 'X2'"),
    (lambda text: text.replace("name: team_test_small", "name: [unclosed"), "bad YAML"),
    (lambda text: text.replace("count: 6", "count: -3"), "entities.count"),
])
def test_bad_scenario_fails_before_any_node_starts(edit, message, tmp_path, domain):
    bad = tmp_path / "bad.yaml"
    bad.write_text(edit(SMALL_SCENARIO.read_text()))
    done = run_team_cli(["--scenario", str(bad), "--trials", "1", "--no-record", "--run-dir", str(tmp_path / "run")],
                        domain, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and message in lines[0], done.stderr
    assert not (tmp_path / "run").exists()


def test_missing_scenario_and_wrong_policy_fail_with_one_line(policy, tmp_path, domain):
    missing = run_team_cli(["--scenario", str(tmp_path / "nope.yaml"), "--no-record"], domain, timeout=60)
    assert missing.returncode == 2 and "file not found" in missing.stderr
    assert len(missing.stderr.strip().splitlines()) == 1
    # A policy learned on the small scenario does not fit scenario 2.
    wrong = run_team_cli(["--policy", str(policy), "--no-record"], domain, timeout=60)
    assert wrong.returncode == 2 and "scenario_name" in wrong.stderr and str(policy) in wrong.stderr
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(policy.read_bytes()[:200])
    cut = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--policy", str(truncated), "--no-record"], domain,
                       timeout=60)
    assert cut.returncode == 2 and "truncated or corrupt" in cut.stderr


def test_the_example_team_parameter_file_starts_a_robot_alone(domain):
    """config/team_params.yaml (one file for the whole team) is valid: robot 2 starts from it and
    declares the values of its own section over the shared ones."""
    import os
    import signal
    import time

    import rclpy
    from rclpy.node import Node
    from rcl_interfaces.srv import GetParameters
    child = subprocess.Popen([sys.executable, "-m", "social_foraging.nodes.robot", "--ros-args", "-r",
                              "__ns:=/robot_2", "--params-file", str(REPO / "config" / "team_params.yaml")],
                             env=ros_env(domain), cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, start_new_session=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = Node("param_probe", context=context)
        client = node.create_client(GetParameters, "/robot_2/robot/get_parameters")
        deadline = time.monotonic() + 40
        while not client.wait_for_service(timeout_sec=0.5):
            assert child.poll() is None, child.stderr.read()
            assert time.monotonic() < deadline, "robot_2 never came up"
        future = client.call_async(GetParameters.Request(names=["robot_id", "rank", "type", "alpha"]))
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=20)
        values = future.result().values
        assert [values[0].integer_value, values[1].integer_value, values[2].string_value, values[3].double_value] \
            == [2, 3, "P2", 0.99]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        os.killpg(child.pid, signal.SIGTERM)
        child.wait(timeout=10)


def test_robot_node_with_a_wrong_parameter_exits_2(tmp_path, domain):
    params = tmp_path / "robot.yaml"
    params.write_text((REPO / "config" / "team_params.yaml").read_text().replace("type: P2", "type: S_P1"))
    done = subprocess.run([sys.executable, "-m", "social_foraging.nodes.robot", "--ros-args", "-r", "__ns:=/robot_1",
                           "--params-file", str(params)], env=ros_env(domain), capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert done.returncode == 2
    assert "type" in done.stderr and "robot 1 is a P2" in done.stderr and "Traceback" not in done.stderr


def test_a_killed_robot_is_stopped_and_the_rest_of_the_team_finishes(policy, tmp_path, domain):
    """SIGKILL one robot mid-trial: the world stops it after the lockstep timeout and drops its load;
    the others see one robot fewer, finish this trial and the next; run_team reports the loss."""
    import os
    import signal
    import threading
    import time
    run_dir = tmp_path / "run"
    killed = {}

    def kill_robot_3_in_trial_1():
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not (run_dir / "world.json").exists():
            time.sleep(0.02)
        if (run_dir / "world.json").exists():     # trial 0 has just ended, trial 1 is under way
            pid = json.loads((run_dir / "processes.json").read_text())["pids"]["robot_3"]
            os.kill(pid, signal.SIGKILL)
            killed["pid"] = pid

    killer = threading.Thread(target=kill_robot_3_in_trial_1)
    killer.start()
    done = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--trials", "3", "--policy", str(policy), "--no-record",
                         "--step-timeout", "5.0", "--run-dir", str(run_dir)], domain)
    killer.join()
    assert killed, "robot 3 was not killed"
    assert done.returncode == 0, done.stdout + done.stderr
    assert "robot 3 lost at t=" in done.stdout and "no answer to tick" in done.stdout
    summary = json.loads((run_dir / "world.json").read_text())
    assert [t["completed"] for t in summary["trials"]] == [True, True, True]
    # killed right after trial 0 ended: stopped while the world waits for the closing tick, or in trial 1
    assert summary["faults"][0]["robot_id"] == 3 and summary["faults"][0]["trial_index"] in (0, 1)
    assert summary["trials"][0]["active_robot_ids"] == [1, 2, 3]
    assert all(t["active_robot_ids"] == [1, 2] for t in summary["trials"][1:])


@pytest.mark.parametrize("sig, executor", [("SIGINT", "single_threaded"), ("SIGTERM", "single_threaded"),
                                           ("SIGINT", "events")])
def test_interrupting_run_team_ends_every_child(policy, tmp_path, domain, sig, executor):
    import os
    import signal
    import time
    run_dir = tmp_path / "run"
    argv = [sys.executable, str(REPO / "scripts" / "run_team.py"), "--no-progress", "--domain-id", str(domain),
            "--scenario", str(SMALL_SCENARIO), "--trials", "50", "--policy", str(policy), "--no-record",
            "--run-dir", str(run_dir), "--executor", executor]
    child = subprocess.Popen(argv, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=REPO, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (run_dir / "world.json").exists():
            time.sleep(0.1)                   # the first trial is done: everything runs
        assert (run_dir / "world.json").exists()
        pids = json.loads((run_dir / "processes.json").read_text())["pids"]
        start = time.monotonic()
        child.send_signal(getattr(signal, sig))
        stdout, _ = child.communicate(timeout=15)
        assert time.monotonic() - start < 8.0
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait()
    assert child.returncode == 1
    assert "problem: interrupted by signal" in stdout and stdout.strip().splitlines()[-1].startswith("real-time")
    for name, pid in pids.items():
        try:
            os.kill(pid, 0)
            alive = not open(f"/proc/{pid}/stat").read().split()[2] == "Z"
        except (ProcessLookupError, FileNotFoundError):
            alive = False
        assert not alive, f"{name} (pid {pid}) still running"


def test_a_robot_that_missed_the_tick_carrying_the_entity_list_takes_it_from_the_world_entities_topic(
        policy, tmp_path, domain, monkeypatch):
    """A tick carries the entity list only when it changed. A robot that joined after that tick (here the list
    was published before the robot started, and its first tick carries none) takes the latest from
    /world/entities, which keeps it, and answers; a list that a later tick carries is taken from the tick."""
    import os
    import signal
    import time
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from social_foraging_interfaces.msg import EntityArray, StepAck, TeamPoses, WorldTick
    from test_convert_entities import entity_array_msg
    from social_foraging.nodes import qos
    from social_foraging.nodes.convert import time_msg
    from social_foraging.scenario_file import load_scenario
    from social_foraging.world.entity_view import EntityView
    run_dir = tmp_path / "run"
    made = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--policy", str(policy), "--no-record", "--params-only",
                         "--run-dir", str(run_dir)], domain)
    assert made.returncode == 0, made.stderr
    count = load_scenario(SMALL_SCENARIO).entities.count
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    robot = None
    try:
        node = rclpy.create_node("late_join_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        entities_pub = node.create_publisher(EntityArray, "/world/entities", qos.LATEST_STATE)
        tick_pub = node.create_publisher(WorldTick, "/world/tick", qos.LOCKSTEP)
        acks = []
        node.create_subscription(StepAck, "/robot_1/step_ack", acks.append, qos.LOCKSTEP)
        # Published before the robot is up: only the topic's history keeps it.
        published = [EntityView(k, float(k), 1.0, 0, 0, 0) for k in range(1, count + 1)]
        entities_pub.publish(entity_array_msg(0, 0, published))
        robot = subprocess.Popen([sys.executable, "-m", "social_foraging.nodes.robot", "--ros-args", "-r",
                                  "__ns:=/robot_1", "--params-file", str(run_dir / "team_params.yaml")],
                                 env=ros_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 start_new_session=True)

        def tick(number: int, stamp_ns: int, views=()) -> WorldTick:
            msg = WorldTick(trial_index=0, tick=number, entities_stamp_ns=stamp_ns, active_robot_ids=[1],
                            trial_running=True, poses=TeamPoses(robot_ids=[1], x=[0.5], y=[0.5], yaw=[0.0]),
                            entities=entity_array_msg(0, 0, views).entities)
            msg.header.stamp = msg.poses.header.stamp = time_msg(stamp_ns)
            msg.header.frame_id = msg.poses.header.frame_id = "map"
            return msg

        def answer(number: int, msg: WorldTick) -> None:
            """Publish ``msg`` (re-sent as the world re-sends a tick) until the robot acks tick ``number``."""
            deadline = time.monotonic() + 60
            while not any(ack.tick == number for ack in acks):
                assert robot.poll() is None, robot.stderr.read()
                assert time.monotonic() < deadline, f"the robot never answered tick {number}"
                tick_pub.publish(msg)
                for _ in range(5):
                    executor.spin_once(timeout_sec=0.05)

        answer(0, tick(0, 0))           # names the list stamped 0, carries none
        subscribed = {name for name, _ in node.get_subscriber_names_and_types_by_node("robot", "/robot_1")}
        assert "/world/entities" in subscribed, subscribed
        # A new list only in the tick (nothing new on /world/entities): without it the robot could not answer.
        answer(1, tick(1, 250_000_000, [EntityView(k, float(k), 2.0, 0, 0, 0) for k in range(1, count + 1)]))
        node.destroy_node()
    finally:
        if robot is not None:
            os.killpg(robot.pid, signal.SIGKILL)
            robot.wait(timeout=10)
        rclpy.try_shutdown(context=context)
