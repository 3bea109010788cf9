"""Ctrl-C or SIGTERM to run_team.py mid-run (issue 6).

Ctrl-C in a terminal sends SIGINT to the foreground process group: run_team's own group here
(its nodes run in a group of their own, so they hear it only from run_team). Every child must end
within 5 s, the bag must be finalized (summary and index written), the learned tables saved
atomically and loadable, and no process of either group may remain.
"""

from __future__ import annotations

import os
import signal
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import TeamRun, finalized_bag_messages, free_domain, process_group_members  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CHILD_EXIT_LIMIT = 5.0      # s, every child gone after the signal


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_signal_ends_every_child_within_5_s_and_saves_bag_and_tables(fault_team, tmp_path, sig):
    from social_foraging.core.abstract_state import state_encoding
    from social_foraging.core.policy_table import load_policy
    from social_foraging.core.learners import tables_equal
    from social_foraging.scenario_file import load_scenario
    scenario_path, policy_path = fault_team
    run_dir, bag = tmp_path / "run", tmp_path / "team.mcap"
    team = TeamRun(["--scenario", str(scenario_path), "--policy", str(policy_path), "--trials", "100", "--learn",
                    "--bag", str(bag)], run_dir, free_domain())
    try:
        team.wait_until(lambda: len((team.world_summary() or {"trials": []})["trials"]) >= 2, 90, "two trials")
        info = team.processes()
        children, group = info["pids"], info["process_group"]
        assert all(process_group_members(group).count(pid) == 1 for pid in children.values())
        ended: dict[str, float] = {}
        sent = time.monotonic()
        os.killpg(team.child.pid, sig)
        while len(ended) < len(children):
            members = process_group_members(group)
            for name, pid in children.items():
                if name not in ended and pid not in members:
                    ended[name] = round(time.monotonic() - sent, 2)
            assert time.monotonic() - sent < CHILD_EXIT_LIMIT + 5.0, f"children still alive: {ended}"
            time.sleep(0.02)
        children_gone = max(ended.values())
        code = team.wait(timeout=60)
    finally:
        team.close()
    assert children_gone <= CHILD_EXIT_LIMIT, f"children took {children_gone:.1f} s to end: {ended}"
    assert code != 0 and f"problem: interrupted by signal {int(sig)}" in team.stdout, team.stdout + team.stderr
    assert process_group_members(group) == [] and process_group_members(team.child.pid) == []
    assert "Traceback" not in team.stderr

    topics = finalized_bag_messages(bag)
    assert {m.trial_index for m in topics["/world/trial"]} >= {0, 1}

    scenario = load_scenario(scenario_path)
    start = load_policy(policy_path)
    learned = load_policy(run_dir / "policy_learned.npz", scenario_name=scenario.name,
                          encoding=state_encoding(scenario))
    assert learned.robot_ids == [1, 2, 3]
    assert not tables_equal(learned.in_order([1, 2, 3]), start.in_order([1, 2, 3])), \
        "the saved tables are not the ones learned online"
    for rid in (1, 2, 3):
        load_policy(run_dir / f"policy_robot_{rid}.npz", scenario_name=scenario.name)
    assert not [p.name for p in run_dir.iterdir() if p.name.endswith(".tmp")], "a temporary file was left"
    print(f"{signal.Signals(sig).name}: every child ended {children_gone:.2f} s after the signal ({ended})")
