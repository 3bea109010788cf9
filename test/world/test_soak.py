"""team.soak and ``social-foraging soak``: the jobs, the failure lines, a short soak end to end."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from social_foraging.cli import main as social_foraging
from social_foraging.errors import InputError
from social_foraging.team.soak import failure_line, soak_jobs, summary

REPO = Path(__file__).resolve().parents[2]


def test_jobs_are_seed_major_with_the_random_teams_after_their_base(tmp_path):
    jobs = soak_jobs(["scenario_1", "scenario_2"], seeds=2, first_seed=3, trials=5, random=1, random_trials=2,
                     train_trials=100, policy_dir=tmp_path)
    assert [(j["seed"], j["base"], j["variant"], j["trials"]) for j in jobs] == [
        (3, "scenario_1", None, 5), (3, "scenario_1", 0, 2), (3, "scenario_2", None, 5), (3, "scenario_2", 0, 2),
        (4, "scenario_1", None, 5), (4, "scenario_1", 0, 2), (4, "scenario_2", None, 5), (4, "scenario_2", 0, 2)]
    assert {j["policy_dir"] for j in jobs} == {str(tmp_path)}


@pytest.mark.parametrize(("argv", "option"), [
    (["--scenarios", "nope"], "--scenarios"), (["--seeds", "0"], "--seeds"), (["--trials", "0"], "--trials"),
    (["--random", "-1"], "--random"), (["--first-seed", "-1"], "--first-seed"), (["--workers", "0"], "--workers"),
    (["--train-trials", "0"], "--train-trials"), (["--random-trials", "0"], "--random-trials")])
def test_bad_options_name_themselves_before_anything_is_written(tmp_path, argv, option):
    out = tmp_path / "soak" / "soak.json"
    with pytest.raises(InputError) as caught:
        social_foraging(["soak", *argv, "--out", str(out), "--policy-dir", str(tmp_path / "policies")])
    assert caught.value.field == option
    assert list(tmp_path.iterdir()) == []


def test_a_failure_line_names_scenario_seed_trial_tick_and_error():
    base = {"scenario": "scenario_2", "seed": 0, "variant": None, "trials_run": 4, "completed": 4}
    crash = {**base, "failure": {"trial": 4, "tick": 2851, "sim_time": 712.5, "invariant": None,
                                 "error": "KeyError: 0"}}
    broken = {**base, "variant": 1, "failure": {"trial": 2, "tick": 10, "sim_time": 2.5,
                                                "invariant": "capacity", "error": "..."}}
    untrained = {**base, "failure": {"trial": None, "tick": None, "sim_time": 0.0, "invariant": None,
                                     "error": "training: ValueError: x"}}
    assert failure_line(crash) == "scenario_2 seed 0: trial 4, tick 2851 (t=712.50 s): KeyError: 0"
    assert failure_line(broken) == "scenario_2 (variant 1) seed 0: trial 2, tick 10 (t=2.50 s): invariant 'capacity'"
    assert failure_line(untrained) == "scenario_2 seed 0: training: ValueError: x"
    totals = summary([crash, {**base, "failure": None}], 1.04)
    assert (totals["jobs"], totals["trials_run"], totals["trials_completed"]) == (2, 8, 8)
    assert totals["failures"] == [failure_line(crash)] and totals["wall_seconds"] == 1.0


@pytest.mark.slow
def test_a_short_soak_runs_every_job_and_saves_its_summary(tmp_path):
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "soak.py"), "--scenarios", "scenario_1",
                           "--seeds", "1", "--trials", "2", "--random", "1", "--random-trials", "1",
                           "--train-trials", "50"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "results" / "soak" / "soak.json"
    assert re.fullmatch(rf"soak: 2 experiments, 3 trials run, 3 completed, 0 failures \(\d+ s wall\); "
                        rf"summary in {re.escape(str(out))}", done.stdout.splitlines()[-1])
    saved = json.loads(out.read_text())
    assert sorted((o["scenario"], o["trials_run"], o["completed"], o["failure"]) for o in saved["outcomes"]) == [
        ("scenario_1", 2, 2, None), ("scenario_1_random", 1, 1, None)]
    policies = sorted(p.name for p in (tmp_path / "results" / "policies").iterdir())
    assert [re.sub(r"_[0-9a-f]{16}\.npz$", "", name) for name in policies] == [
        "scenario_1_random_v0_seed0_social_50", "scenario_1_seed0_social_50"]
