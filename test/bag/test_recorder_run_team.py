"""The bag run_team.py records: analyze_bag.py gives the completion times run_team.py printed, and the
commands it keeps drive a fresh world through every recorded pose."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys

import pytest
from ros_processes import REPO, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]
RUN_TEAM = REPO / "scripts" / "run_team.py"
ROW = re.compile(r"^\s*(\d+)\s+(yes|NO)\s+([-\d.]+)\s+\S+\s+\S+\s+.*?\s(\d+)\s+(\d+)\s+[-\d.]+\s*$")


def _kill_leftovers(run_dir) -> None:
    """SIGKILL run_team's node group if anything of it is still running."""
    try:
        group = json.loads((run_dir / "processes.json").read_text())["process_group"]
        os.killpg(group, signal.SIGKILL)
    except (OSError, ValueError, KeyError):
        pass


@pytest.mark.skipif(not RUN_TEAM.exists(), reason="scripts/run_team.py not present")
def test_completion_times_match_what_run_team_printed(tmp_path):
    bag = tmp_path / "team.mcap"
    run_dir = tmp_path / "run"
    # No --domain-id: run_team claims a free domain itself, as for a user.
    team = subprocess.Popen(
        [sys.executable, str(RUN_TEAM), "--scenario", str(REPO / "config/scenarios/scenario_1.yaml"),
         "--trials", "2", "--train-trials", "300", "--bag", str(bag),
         "--run-dir", str(run_dir), "--no-progress"],
        env=ros_env(None), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = team.communicate(timeout=180)
    except subprocess.TimeoutExpired:
        team.terminate()  # run_team stops its node group on SIGTERM
        stdout, stderr = team.communicate(timeout=60)
        pytest.fail(f"run_team.py did not finish in 180 s:\n{stdout}\n{stderr}")
    finally:
        _kill_leftovers(run_dir)
    assert team.returncode == 0, stdout + stderr
    printed = [ROW.match(line) for line in stdout.splitlines()]
    printed = [m for m in printed if m]
    assert len(printed) == 2, stdout

    analysis = subprocess.run([sys.executable, str(REPO / "scripts" / "analyze_bag.py"), str(bag),
                               "--out", str(tmp_path / "report")], capture_output=True, text=True,
                              timeout=120)
    assert analysis.returncode == 0, analysis.stderr
    trials = json.loads((tmp_path / "report" / "analysis.json").read_text())["trials"]
    assert [t["trial_index"] for t in trials] == [int(m.group(1)) for m in printed]
    for trial, row in zip(trials, printed):
        assert f"{trial['completion_time']:.1f}" == row.group(3)
        assert trial["completed"] == (row.group(2) == "yes")
        assert trial["conflicts_avoided"] == int(row.group(4))
        assert trial["aborted_actions"] == int(row.group(5))

    _assert_commands_replay_the_poses(bag, REPO / "config/scenarios/scenario_1.yaml", trials=2)


def _assert_commands_replay_the_poses(bag, scenario_path, trials: int) -> None:
    """The bag's /world/commands, applied tick by tick to a fresh world of the same scenario and seed, give
    every pose of its /world/tick exactly (as the tick carries them: after the quaternion round trip of a
    PoseStamped): the bag holds every command the world applied, and only those."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from social_foraging.core.scenario import experiment_placement
    from social_foraging.robot.pose_math import as_received
    from social_foraging.scenario_file import load_scenario
    from social_foraging.world.sequencer import WorldSequencer
    ticks, commands = {}, []
    with open(bag, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/world/tick", "/world/commands"]):
            if channel.topic == "/world/tick":
                poses = msg.poses
                ticks.setdefault(msg.tick, dict(zip(poses.robot_ids, zip(poses.x, poses.y, poses.yaw))))
            else:
                commands.append(msg)
    scenario = load_scenario(scenario_path)
    sequencer = WorldSequencer(scenario, experiment_placement(scenario, 0), trials)
    def carried(frame):
        return {rid: as_received(*pose) for rid, pose in frame.poses.items()}

    frame = sequencer.begin()
    assert carried(frame) == ticks.get(0, carried(frame))     # tick 0 went out before the recorder subscribed, maybe
    # The world steps once the recorder subscribes: one message per tick from the first, the last one's
    # included (applying it ends the run), and every tick after the first is in the bag.
    assert [msg.tick for msg in commands] == list(range(len(commands)))
    assert sorted(set(ticks) | {0}) == list(range(len(commands)))
    for msg in commands:
        requests = {rid: [] for rid in msg.robot_ids}
        for request in msg.gripper:
            requests[request.robot_id].append((request.command, tuple(request.entity_ids)))
        frame = sequencer.advance(dict(zip(msg.robot_ids, zip(msg.linear, msg.angular))), requests)
        if msg is commands[-1]:
            assert frame is None and sequencer.finished
        else:
            assert carried(frame) == ticks[msg.tick + 1], msg.tick
