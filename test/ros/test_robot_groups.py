"""Several robot nodes in one process (run_team.py --robots-per-process): each keeps its own node,
namespace and parameters, they share one DDS participant, and lockstep still gives exactly the
in-process team's trials."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from team_support import SMALL_SCENARIO, local_completion_times, run_team_cli, table_rows, train_small_policy  # noqa: E402

from social_foraging.errors import InputError  # noqa: E402
from social_foraging.nodes.robot import group_ids  # noqa: E402
from social_foraging.team.placement import default_robots_per_process, robot_process_groups  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_two_robots_in_one_process_give_exactly_the_trials_of_the_in_process_team(tmp_path, domain):
    """Also with the poses read from every /robot_<j>/pose instead of /world/team_poses: the same numbers."""
    policy = train_small_policy(tmp_path / "policy.npz")
    done = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--trials", "2", "--policy", str(policy),
                         "--no-record", "--robots-per-process", "2", "--pose-source", "pose_topics",
                         "--run-dir", str(tmp_path / "run")], domain)
    assert done.returncode == 0, done.stdout + done.stderr
    assert all(row[1] == "yes" for row in table_rows(done.stdout))
    processes = json.loads((tmp_path / "run" / "processes.json").read_text())
    assert {"robots_1-2", "robot_3"} <= set(processes["pids"])          # three robots, two processes
    for rid in (1, 2, 3):                                                 # every node wrote its own summary
        assert json.loads((tmp_path / "run" / f"robot_{rid}.json").read_text())["robot_id"] == rid
    world = json.loads((tmp_path / "run" / "world.json").read_text())
    assert [t["completion_time"] for t in world["trials"]] == local_completion_times(policy, 2)


def test_process_groups_and_the_robots_option():
    # run_team's choice: a process per robot up to 5 robots, else one robot process per core.
    assert [default_robots_per_process(m, cores=2) for m in (1, 5, 6, 20, 50)] == [1, 1, 3, 10, 25]
    assert default_robots_per_process(50, cores=4) == 13 and default_robots_per_process(5, cores=1) == 1
    assert robot_process_groups(list(range(1, 51)), 0) == robot_process_groups(list(range(1, 51)),
                                                                               default_robots_per_process(50))
    assert robot_process_groups([1, 2, 3], 1) == {"robot_1": [1], "robot_2": [2], "robot_3": [3]}
    assert robot_process_groups([1, 2, 3, 4, 5], 2) == {"robots_1-2": [1, 2], "robots_3-4": [3, 4], "robot_5": [5]}
    assert group_ids(["x", "--robots", "3,4", "--ros-args", "--params-file", "p"]) == [3, 4]
    assert group_ids(["x", "--ros-args", "-r", "__ns:=/robot_1"]) is None
    for bad in ("3,x", "0", "2,2"):
        with pytest.raises(InputError, match="--robots"):
            group_ids(["x", "--robots", bad, "--ros-args"])


class _Outbox:
    """A publisher's stand-in that keeps what it was given (AckBatch only calls publish)."""

    def __init__(self, sent: list) -> None:
        self.sent = sent

    def publish(self, data: bytes) -> None:
        self.sent.append(data)


def test_a_process_publishes_its_robots_acks_together_once_all_have_answered():
    from social_foraging.nodes.robot import AckBatch
    sent: list[bytes] = []
    batch = AckBatch(3)
    batch.add(7, _Outbox(sent), b"r1")
    batch.add(7, _Outbox(sent), b"r2")
    assert sent == []                                   # held until the process's last robot answers
    batch.add(7, _Outbox(sent), b"r3")
    assert sent == [b"r1", b"r2", b"r3"]
    batch.add(8, _Outbox(sent), b"r1")
    batch.add(9, _Outbox(sent), b"r2")                  # a robot missed tick 8: its batch goes out with tick 9
    assert sent[3:] == [b"r1"]
    batch.flush()                                       # a re-sent tick flushes what is held
    assert sent[3:] == [b"r1", b"r2"]
