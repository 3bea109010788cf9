"""A ROS team under partial observability (an ``observation:`` block): each robot node filters what the world
publishes through its own sensor, and the lockstep run equals the in-process team's exactly."""

from __future__ import annotations

import json

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from team_support import SMALL_SCENARIO, local_completion_times, run_team_cli, table_rows, train_small_policy  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# Short ranges on the 8 m field and noise on every pose seen: robots search, miss and retry.
BLOCK = {"entity_range": 2.0, "robot_range": 3.0, "pose_noise": 0.1, "memory": True}


def test_a_lockstep_team_with_an_observation_block_equals_the_in_process_team(tmp_path, domain):
    raw = yaml.safe_load(SMALL_SCENARIO.read_text(encoding="utf-8"))
    raw["observation"] = BLOCK
    scenario_file = tmp_path / "team_small_observed.yaml"
    scenario_file.write_text(yaml.safe_dump(raw), encoding="utf-8")
    policy = train_small_policy(tmp_path / "policy.npz", scenario_file=scenario_file)
    done = run_team_cli(["--scenario", str(scenario_file), "--trials", "2", "--policy", str(policy), "--no-record",
                         "--run-dir", str(tmp_path / "run")], domain)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = table_rows(done.stdout)
    assert len(rows) == 2 and all(row[1] == "yes" for row in rows)
    exact = [t["completion_time"] for t in json.loads((tmp_path / "run" / "world.json").read_text())["trials"]]
    local = local_completion_times(policy, 2, scenario_file=scenario_file)
    assert exact == local
    # The block changed the trials: the same experiment fully observed takes other times.
    assert local != local_completion_times(policy, 2)
