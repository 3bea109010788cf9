"""Robot loss: one robot node SIGKILLed mid-trial while it carries an entity (issue 6).

The world stops it after its lockstep timeout and drops what it carried where it stands; the
other robots see one robot fewer among the active ones (their abstract state, published in
RoleState, changes through what they observe alone), re-plan, finish the trial and the next one;
run_team reports the loss, exits 0 and the bag is finalized and readable by foreign readers.
"""

from __future__ import annotations

import json
import os
import signal

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import Probe, TeamRun, finalized_bag_messages, free_domain  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
VICTIM = 3          # the team's only S_P1: after its loss n(S_P1) drops from 1 to 0


def test_robot_killed_while_carrying_is_stopped_and_the_team_finishes(fault_team, tmp_path):
    from social_foraging_interfaces.msg import Entity, EntityArray
    from social_foraging.nodes import qos
    scenario, policy = fault_team
    domain = free_domain()
    run_dir, bag = tmp_path / "run", tmp_path / "team.mcap"
    killed = {}
    probe = Probe(domain)

    def on_entities(msg):
        # Kill the victim the moment the world reports it carrying something in trial 0.
        carried = [e.id for e in msg.entities if e.state == Entity.STATE_CARRIED and e.carrier_id == VICTIM]
        info = team.processes()
        if not killed and carried and msg.trial_index == 0 and info is not None:
            os.kill(info["pids"][f"robot_{VICTIM}"], signal.SIGKILL)
            killed.update(stamp=msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, carried=carried,
                          at=[(e.position.x, e.position.y) for e in msg.entities if e.id in carried])

    probe.node.create_subscription(EntityArray, "/world/entities", on_entities, qos.LATEST_STATE)
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "2", "--step-timeout", "1.0",
                    "--bag", str(bag)], run_dir, domain)
    try:
        code = team.wait(timeout=120)
    finally:
        probe.close()
        team.close()
    out = team.stdout
    assert killed, f"robot {VICTIM} never carried anything in trial 0:\n{out}"
    assert code == 0, out + team.stderr
    assert f"robot {VICTIM} lost at t=" in out and "no answer to tick" in out
    assert f"robot_{VICTIM} exited with code -9" in out

    summary = json.loads((run_dir / "world.json").read_text())
    assert [t["completed"] for t in summary["trials"]] == [True, True]
    assert [t["active_robot_ids"] for t in summary["trials"]] == [[1, 2], [1, 2]]
    fault = summary["faults"][0]
    assert (fault["robot_id"], fault["trial_index"]) == (VICTIM, 0)
    assert fault["dropped"] == killed["carried"], "the load was not dropped"
    assert fault["sim_time"] >= killed["stamp"]

    topics = finalized_bag_messages(bag)
    # The dropped entity lies where the robot stood (a single) until another robot takes it home.
    after = [m for m in topics["/world/entities"]
             if m.trial_index == 0 and m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > fault["sim_time"]]
    dropped = next(e for e in after[0].entities if e.id == fault["dropped"][0])
    assert dropped.state in (Entity.STATE_SINGLE, Entity.STATE_CLUSTERED) and dropped.carrier_id == 0
    assert all(e.state == Entity.STATE_DELIVERED for e in after[-1].entities)
    # The survivors' abstract state: n(S_P1) = 1 before the loss, 0 after; they keep choosing roles.
    for rid in (1, 2):
        roles = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m) for m in topics[f"/robot_{rid}/role"]]
        before = [m for t, m in roles if t < killed["stamp"]]
        later = [m for t, m in roles if t > fault["sim_time"]]
        assert before and all(m.active_s_p1 == 1 for m in before), rid
        assert later and all(m.active_s_p1 == 0 and m.active_p2 == 2 for m in later), rid
        actions = [m for m in topics[f"/robot_{rid}/action"]
                   if m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > fault["sim_time"]]
        assert actions, f"robot {rid} did not re-plan after the loss"
    assert not [m for m in topics[f"/robot_{VICTIM}/role"]
                if m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > fault["sim_time"]]
