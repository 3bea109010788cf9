"""Load: the lockstep team on a machine whose cores are all busy gives the same trials, only slower.

A CPU hog (one busy-looping process per core) runs during the second run; the world advances only
when every robot has answered, so the outcome (completion times, distances, every robot's roles
and actions) must equal the idle run's exactly.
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

from fault_support import TeamRun, free_domain  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _outcome(run_dir) -> tuple[list, dict, float]:
    world = json.loads((run_dir / "world.json").read_text())
    trials = [(t["completed"], t["completion_time"], t["distance"], t["delivered"]) for t in world["trials"]]
    robots = {rid: json.loads((run_dir / f"robot_{rid}.json").read_text())["trials"] for rid in (1, 2, 3)}
    return trials, robots, world["sim_seconds"] / world["wall_seconds"]


def _run(fault_team, run_dir) -> tuple[list, dict, float]:
    scenario, policy = fault_team
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "2", "--no-record"], run_dir,
                   free_domain())
    try:
        code = team.wait(timeout=180)
    finally:
        team.close()
    assert code == 0, team.stdout + team.stderr
    return _outcome(run_dir)


def test_busy_cores_change_speed_not_outcome(fault_team, tmp_path):
    idle_trials, idle_robots, idle_rtf = _run(fault_team, tmp_path / "idle")
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
            for _ in range(os.cpu_count() or 2)]
    try:
        busy_trials, busy_robots, busy_rtf = _run(fault_team, tmp_path / "busy")
    finally:
        for hog in hogs:
            os.killpg(hog.pid, signal.SIGKILL)
            hog.wait()
    assert [t[0] for t in busy_trials] == [True, True]
    assert busy_trials == idle_trials
    assert busy_robots == idle_robots
    print(f"real-time factor idle {idle_rtf:.1f}, with {len(hogs)} CPU hogs {busy_rtf:.1f}")
