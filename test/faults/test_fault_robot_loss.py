"""Robot loss: one robot node SIGKILLed mid-trial while it carries an entity (issue 6).

(If the test's own DDS probe discovers the team too late to see a carry, the robot is killed as
trial 1 starts instead; the drop check then covers whatever it held.)

The world stops it after its lockstep timeout and drops what it carried where it stands; the
other robots see one robot fewer among the active ones (their abstract state, published in
RoleState, changes through what they observe alone), re-plan, finish the trial and the next one;
run_team reports the loss, exits 0 and the bag is finalized and readable by foreign readers.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import Probe, TeamRun, finalized_bag_messages, free_domain  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
VICTIM = 3          # the team's only S_P1: after its loss n(S_P1) drops from 1 to 0
TRIALS = 3


def test_robot_killed_while_carrying_is_stopped_and_the_team_finishes(fault_team, tmp_path):
    from social_foraging_interfaces.msg import Entity, EntityArray
    from social_foraging.nodes import qos
    scenario, policy = fault_team
    domain = free_domain()
    run_dir, bag = tmp_path / "run", tmp_path / "team.mcap"
    killed = {}
    probe = Probe(domain)

    def on_entities(msg):
        # Kill the victim the moment the world reports it carrying something (in the first trial the
        # probe sees whole: discovery may take longer than trial 0 does). A list of a trial the world has
        # already finished is history (the topic is transient local, so a late probe is sent the last few
        # lists first), not what the world is doing now: it says nothing of the trial the kill lands in.
        carried = [e.id for e in msg.entities if e.state == Entity.STATE_CARRIED and e.carrier_id == VICTIM]
        info = team.processes()
        finished = len((team.world_summary() or {"trials": []})["trials"])
        if not killed and carried and finished <= msg.trial_index < TRIALS - 1 and info is not None:
            os.kill(info["pids"][f"robot_{VICTIM}"], signal.SIGKILL)
            killed.update(stamp=msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, carried=carried,
                          trial=msg.trial_index,
                          at=[(e.position.x, e.position.y) for e in msg.entities if e.id in carried])

    def fallback():
        # If the probe's discovery is too slow to see a carry, kill the victim as trial 1 starts.
        while team.child.poll() is None and not killed:
            if len((team.world_summary() or {"trials": []})["trials"]) >= 1:
                os.kill(team.processes()["pids"][f"robot_{VICTIM}"], signal.SIGKILL)
                killed.update(carried=None, trial=1)
            time.sleep(0.01)

    probe.node.create_subscription(EntityArray, "/world/entities", on_entities, qos.LATEST_STATE)
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", str(TRIALS), "--step-timeout", "5.0",
                    "--bag", str(bag)], run_dir, domain)
    killer = threading.Thread(target=fallback, daemon=True)
    killer.start()
    try:
        code = team.wait(timeout=120)
    finally:
        killer.join(timeout=5)
        probe.close()
        team.close()
    out = team.stdout
    assert killed, f"robot {VICTIM} was not killed:\n{out}"
    assert code == 0, out + team.stderr
    assert f"robot {VICTIM} lost at t=" in out and "no answer to tick" in out
    assert f"robot_{VICTIM} exited with code -9" in out

    summary = json.loads((run_dir / "world.json").read_text())
    fault = summary["faults"][0]
    k = fault["trial_index"]
    assert k in (killed["trial"], killed["trial"] - 1)   # killed as a trial closes: stopped in the gap after it
    assert [t["completed"] for t in summary["trials"]] == [True] * TRIALS
    # A trial that ended before the robot was stopped ends with the whole team; every later one without it.
    # The world records whether the stop came during trial k or in the pause after it (a kill near the
    # end of a trial may land either side; comparing sim times cannot tell an end and a stop at the
    # same instant apart).
    last_with_victim = k if not fault["during_trial"] else k - 1
    assert [t["active_robot_ids"] for t in summary["trials"]] == [
        [1, 2, 3] if t["trial_index"] <= last_with_victim else [1, 2] for t in summary["trials"]]
    assert summary["trials"][-1]["active_robot_ids"] == [1, 2]
    assert (fault["robot_id"], fault["trial_index"]) == (VICTIM, k)
    if killed["carried"] is not None:
        assert fault["dropped"] == killed["carried"], "the load was not dropped"

    topics = finalized_bag_messages(bag)
    # The dropped entity lies where the robot stood (a single) until another robot takes it home.
    after = [m for m in topics["/world/entities"]
             if m.trial_index == k and m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > fault["sim_time"]]
    for entity_id in fault["dropped"]:
        dropped = next(e for e in after[0].entities if e.id == entity_id)
        assert dropped.state in (Entity.STATE_SINGLE, Entity.STATE_CLUSTERED) and dropped.carrier_id == 0
        assert after[-1].entities[entity_id - 1].state == Entity.STATE_DELIVERED     # another robot took it home
    # The survivors' abstract state: n(S_P1) = 1 before the loss, 0 after; they keep choosing roles.
    for rid in (1, 2):
        roles = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m) for m in topics[f"/robot_{rid}/role"]]
        before = [m for t, m in roles if t < fault["sim_time"] - 0.25]     # sim time stands while the world waits
        later = [m for t, m in roles if t > fault["sim_time"]]
        assert before and all(m.active_s_p1 == 1 for m in before), rid
        assert later and all(m.active_s_p1 == 0 and m.active_p2 == 2 for m in later), rid
        actions = [m for m in topics[f"/robot_{rid}/action"]
                   if m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > fault["sim_time"]]
        assert actions, f"robot {rid} did not re-plan after the loss"
    # (The victim may die before the recorder has discovered it: then it has no role topic at all.)
    assert not [m for m in topics.get(f"/robot_{VICTIM}/role", [])
                if m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > fault["sim_time"]]
