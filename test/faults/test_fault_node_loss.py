"""World loss and recorder loss: a SIGKILL to world_sim or to the recorder mid-run (issue 6).

- world_sim killed: the clock stops, so the robots stop (they act only on the world's ticks);
  run_team ends every process, exits non-zero and one ``problem:`` line says what failed; the
  recorder is stopped cleanly, so the bag is finalized and valid.
- recorder killed: the team finishes every trial (exit 0); run_team reports that recording stopped
  at sim time T; the bag is readable up to its last complete chunk and analyze_bag.py reads it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import (REPO, Probe, TeamRun, finalized_bag_messages, free_domain,  # noqa: E402
                           process_group_members)

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _kill_when(team: TeamRun, name: str, trials_done: int, also=lambda: True) -> None:
    """SIGKILL child ``name`` of run_team once world_sim has finished ``trials_done`` trials and ``also()`` holds."""
    team.wait_until(lambda: (team.world_summary() or {"trials": []})["trials"].__len__() >= trials_done
                    and team.processes() is not None and also(), 90, f"{trials_done} trials")
    os.kill(team.processes()["pids"][name], signal.SIGKILL)


def test_world_killed_ends_the_run_with_one_problem_line_and_a_valid_bag(fault_team, tmp_path):
    from social_foraging_interfaces.msg import StepAck
    from social_foraging.nodes import qos
    scenario, policy = fault_team
    run_dir, bag = tmp_path / "run", tmp_path / "team.mcap"
    domain = free_domain()
    # The robots' answers go to the world alone (the bag keeps the commands the world applied): a probe hears them.
    probe = Probe(domain)
    answered: dict[int, set[int]] = {rid: set() for rid in (1, 2, 3)}
    for rid in answered:
        probe.node.create_subscription(StepAck, f"/robot_{rid}/step_ack",
                                       lambda msg, rid=rid: answered[rid].add(msg.tick), qos.LOCKSTEP)
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "50", "--bag", str(bag)],
                   run_dir, domain)
    try:
        # The probe discovers each robot's publisher in its own time: the world dies only once it heard them all.
        _kill_when(team, "world_sim", 1, also=lambda: all(answered.values()))
        code = team.wait(timeout=30)
        group = team.processes()["process_group"]
    finally:
        team.close()
        probe.close()
    out = team.stdout
    assert code == 1, out + team.stderr
    problems = [line for line in out.splitlines() if line.startswith("problem:")]
    assert len(problems) == 1 and "world_sim" in problems[0] and "SIGKILL" in problems[0], out
    assert "Traceback" not in team.stderr
    assert process_group_members(group) == [], "children of run_team are left"
    topics = finalized_bag_messages(bag)
    # Robots act on the world's ticks only (one /clock each): they answer no tick the world did not send,
    # none once the clock has stopped (the slack: /clock is volatile and the recorder may join a few ticks
    # late). A re-sent tick is answered again, so the answers are counted by the tick they answer.
    clocks = len(topics["/clock"])
    for rid, ticks in answered.items():
        assert 0 < len(ticks) <= clocks + 5, rid
    # The bag has the commands the world applied, one message per stepped tick, each for every robot.
    commands = topics["/world/commands"]
    assert commands and all(list(msg.robot_ids) == [1, 2, 3] for msg in commands)
    assert [msg.tick for msg in commands] == sorted({msg.tick for msg in commands})


def test_recorder_killed_the_team_finishes_and_the_bag_reads_to_its_last_chunk(fault_team, tmp_path):
    from social_foraging.bag.reader import read_bag
    from social_foraging.bag.recording import EVENT_END
    from social_foraging.errors import InputError
    scenario, policy = fault_team
    run_dir, bag = tmp_path / "run", tmp_path / "team.mcap"
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "4", "--bag", str(bag)],
                   run_dir, free_domain())

    def trials_ended() -> set[int]:
        try:
            return {m.trial_index for _, m in read_bag(bag).decoded("/world/trial") if m.event == EVENT_END}
        except InputError:        # the file is still being started (no header or first chunk yet)
            return set()
    try:
        # The kill waits for trial 0's end in a chunk on disk: a trial's start alone was once all a cut bag
        # held of it (a fast trial can start and end within the recorder's 1 s chunk, or run past it).
        team.wait_until(lambda: 0 in trials_ended(), 90, "trial 0's end in a chunk written to the bag")
        _kill_when(team, "recorder", 1)
        code = team.wait(timeout=90)
    finally:
        team.close()
    out = team.stdout
    assert code == 0, out + team.stderr
    assert [t["completed"] for t in json.loads((run_dir / "world.json").read_text())["trials"]] == [True] * 4
    stopped = [line for line in out.splitlines() if line.startswith("recording stopped at t=")]
    assert len(stopped) == 1 and "recorder exited with code -9 (SIGKILL)" in stopped[0], out
    contents = read_bag(bag)
    assert not contents.complete and contents.chunks_read >= 1 and contents.chunks_damaged == 0
    last = max(m.log_time_ns for m in contents.messages) / 1e9
    assert stopped[0].startswith(f"recording stopped at t={last:.1f} s"), (stopped[0], last)
    trials = {m.trial_index for _, m in contents.decoded("/world/trial")}
    assert 0 in trials
    # run_team repaired the bag by itself: a copy that readers we did not write open and decode whole.
    repaired = bag.with_name(f"{bag.stem}.repaired.mcap")
    assert f"recording was cut; repaired copy written to {repaired}" in out, out
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    with AnyReader([repaired]) as reader:
        by_rosbags = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    with open(repaired, "rb") as handle:
        by_mcap = list(make_reader(handle, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert len(by_rosbags) == len(by_mcap) == len(contents.messages) > 0
    assert bag.exists() and bag.stat().st_size > 0          # the cut original is kept beside it
    analysis = subprocess.run([sys.executable, str(REPO / "scripts" / "analyze_bag.py"), str(bag), "--out",
                               str(tmp_path / "report")], capture_output=True, text=True, timeout=120)
    assert analysis.returncode == 0, analysis.stderr
    report = json.loads((tmp_path / "report" / "analysis.json").read_text())
    assert report["trials"] and report["trials"][0]["trial_index"] == 0 and report["trials"][0]["completed"]
