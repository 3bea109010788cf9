"""A node that crashes is named, and nothing outlives run_team (issue 11).

A world_sim crash (an exception at a given tick, injected by hooks/sitecustomize.py): run_team
names the node, the trial, the sim time and the error, exits 1, every summary carries the real exit
status, and the bag is finalized. run_team SIGKILLed while its robots are inside a C call that holds
their GIL (so no Python signal handler of theirs can run): every child is gone within 5 s.
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from fault_support import REPO, TeamRun, alive, finalized_bag_messages, free_domain  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
HOOKS = REPO / "test" / "faults" / "hooks"
CRASH_TICK = 40
ORPHAN_LIMIT = 5.0      # s: the bound on how long a child may outlive run_team


def _hooked(**variables) -> dict:
    return {"PYTHONPATH": f"{HOOKS}{os.pathsep}{REPO / 'src'}", **variables}


def test_a_world_sim_crash_is_named_with_trial_time_and_error(fault_team, tmp_path):
    scenario, policy = fault_team
    run_dir, bag = tmp_path / "run", tmp_path / "team.mcap"
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "3", "--bag", str(bag)],
                   run_dir, free_domain(), _hooked(SOCIAL_FORAGING_TEST_CRASH_AT_TICK=str(CRASH_TICK)))
    try:
        code = team.wait(timeout=120)
    finally:
        team.close()
    out = team.stdout
    assert code == 1, out + team.stderr
    # Tick 40 is the 10th sim second of trial 0 (0.25 s ticks): the world stood at t = 39 x 0.25 s.
    line = next(l for l in out.splitlines() if l.startswith("problem: world_sim crashed"))
    assert line == (f"problem: world_sim crashed in trial 0 at t={(CRASH_TICK - 1) * 0.25:.1f} s: KeyError: 0 "
                    f"(see {run_dir / 'world_sim.log'})")
    assert "only 0 of 3 trials ran" not in out
    summary = json.loads((run_dir / "world.json").read_text())
    assert summary["exit_code"] == 70 and summary["crash"]["error"] == "KeyError: 0"
    assert json.loads((run_dir / "processes.json").read_text())["exit_codes"]["world_sim"] == 70
    assert "Traceback" in (run_dir / "world_sim.log").read_text()
    topics = finalized_bag_messages(bag)
    assert topics["/clock"], "the bag holds the run up to the crash"


def test_no_child_outlives_a_sigkilled_run_team_even_inside_a_gil_holding_c_call(fault_team, tmp_path):
    scenario, policy = fault_team
    run_dir, markers = tmp_path / "run", tmp_path / "holding"
    markers.mkdir()
    team = TeamRun(["--scenario", str(scenario), "--policy", str(policy), "--trials", "3"], run_dir, free_domain(),
                   _hooked(SOCIAL_FORAGING_TEST_HOLD_GIL=str(markers)))
    try:
        team.wait_until(lambda: team.processes() is not None and len(list(markers.iterdir())) == 3, 60,
                        "every robot inside the GIL-holding call")
        pids = team.processes()["pids"]
        assert {int(p.name) for p in markers.iterdir()} == {pids[f"robot_{k}"] for k in (1, 2, 3)}
        os.kill(team.child.pid, signal.SIGKILL)
        killed_at = time.monotonic()
        team.child.wait(timeout=10)
        while time.monotonic() - killed_at < ORPHAN_LIMIT and any(alive(p) for p in pids.values()):
            time.sleep(0.05)
        left = {name: pid for name, pid in pids.items() if alive(pid)}
    finally:
        team.close()
    assert not left, f"still running {ORPHAN_LIMIT:g} s after run_team was SIGKILLed: {left}"
