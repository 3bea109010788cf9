"""analyze_bag.py on the bag run_team.py recorded gives the completion times run_team.py printed."""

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
