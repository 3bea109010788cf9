"""A policy follows its scenario: a run trains anew when the scenario's content changed under the same name,
refuses a given policy of other content (unless --force-policy) and uses an old file without the hash with a
warning; the robot nodes check the hash in their parameter file against their scenario and policy."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from fault_support import REPO, RUN_TEAM, TeamRun, ros_env  # noqa: E402
from social_foraging.core.policy_table import load_policy, save_policy
from social_foraging.core.scenario import scenario_hash
from social_foraging.resources import shipped_scenario
from social_foraging.scenario_file import load_scenario
from social_foraging.team.options import TeamOptions
from social_foraging.team.plan import prepare_team, robot_parameters

TRAIN_TRIALS = 30


def swap_ranks_of_robots_1_and_2(source: Path, target: Path) -> Path:
    """A copy of ``source`` with robots 1 and 2's physical ranks swapped; the name stays."""
    raw = yaml.safe_load(source.read_text(encoding="utf-8"))
    one, two = raw["robots"][0], raw["robots"][1]
    one["physical_rank"], two["physical_rank"] = two["physical_rank"], one["physical_rank"]
    target.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return target


def plan(tmp_path: Path, scenario, run: str, lines: list, **options):
    options = TeamOptions(scenario=scenario, train_trials=TRAIN_TRIALS, record=False, results=tmp_path / "results",
                          run_dir=tmp_path / run, **options)
    return prepare_team(options, say=lines.append)


def test_an_edited_copy_with_the_same_name_trains_a_new_policy_and_says_so(tmp_path):
    original = shipped_scenario("scenario_2")
    edited = swap_ranks_of_robots_1_and_2(original, tmp_path / "scenario_2.yaml")
    assert load_scenario(edited).name == "scenario_2"
    lines: list[str] = []
    first = plan(tmp_path, original, "run_1", lines)
    assert first.trained
    again = plan(tmp_path, original, "run_2", lines)
    assert not again.trained and again.policy_path == first.policy_path
    lines.clear()
    copy_plan = plan(tmp_path, edited, "run_3", lines)
    assert copy_plan.trained and copy_plan.policy_path != first.policy_path
    assert len(lines) == 1 and "trained on other content of scenario_2" in lines[0], lines
    assert f"training one for scenario_2 (scenario hash {scenario_hash(load_scenario(edited))[:12]})" in lines[0]
    assert copy_plan.policy.scenario_hash == scenario_hash(load_scenario(edited)) != first.policy.scenario_hash
    assert first.policy_path.is_file()          # the original's policy is kept, not overwritten
    shared = yaml.safe_load(copy_plan.team_params.read_text())["/**"]["ros__parameters"]
    assert shared["scenario_hash"] == scenario_hash(load_scenario(edited)) and shared["force_policy"] is False


def test_a_cached_file_without_the_hash_is_not_reused(tmp_path):
    scenario = shipped_scenario("scenario_1")
    lines: list[str] = []
    trained = plan(tmp_path, scenario, "run_1", lines)
    save_policy(trained.policy_path, replace(trained.policy, scenario_hash=None))   # as saved before the hash
    lines.clear()
    again = plan(tmp_path, scenario, "run_2", lines)
    assert again.trained and "the cached policy does not record this scenario's content" in lines[0], lines
    assert load_policy(again.policy_path).scenario_hash == scenario_hash(load_scenario(scenario))


def test_a_given_file_without_the_hash_is_used_with_one_warning(tmp_path):
    scenario = shipped_scenario("scenario_1")
    lines: list[str] = []
    trained = plan(tmp_path, scenario, "run_1", lines)
    old = tmp_path / "old.npz"
    save_policy(old, replace(trained.policy, scenario_hash=None))
    lines.clear()
    given = plan(tmp_path, scenario, "run_2", lines, policy=old)
    assert not given.trained and given.policy_path == old
    assert lines == [f"warning: {old}: the policy records no scenario hash (saved before policies recorded the "
                     f"scenario they were trained on); using it as it is"]


@pytest.fixture
def foreign(fault_team, tmp_path):
    """(the fault scenario, its policy, a same-name copy with robots 1 and 2's ranks swapped)."""
    scenario, policy = fault_team
    return scenario, policy, swap_ranks_of_robots_1_and_2(scenario, tmp_path / "swapped.yaml")


def test_run_team_refuses_a_policy_of_other_content_in_one_line(foreign, tmp_path):
    _, policy, swapped = foreign
    done = subprocess.run([sys.executable, str(RUN_TEAM), "--no-progress", "--scenario", str(swapped), "--policy",
                           str(policy), "--run-dir", str(tmp_path / "run"), "--results", str(tmp_path / "results")],
                          env=ros_env(None), capture_output=True, text=True, timeout=60, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stdout + done.stderr
    assert lines[0].startswith(f"error: {policy}: scenario_hash: trained on other content of scenario "
                               f"'fault_test_small'") and "--force-policy" in lines[0], lines
    assert not (tmp_path / "run").exists() and not (tmp_path / "results").exists()


@pytest.mark.ros
def test_force_policy_runs_it_with_a_warning(foreign, tmp_path):
    _, policy, swapped = foreign
    run = TeamRun(["--scenario", str(swapped), "--policy", str(policy), "--force-policy", "--trials", "1",
                   "--no-record", "--results", str(tmp_path / "results")], tmp_path / "run", None)
    try:
        code = run.wait(timeout=180)
    finally:
        run.close()
    assert code == 0, run.stdout + run.stderr
    assert f"warning: {policy}: trained on other content of scenario 'fault_test_small'" in run.stdout
    assert "running it anyway (--force-policy)" in run.stdout
    assert len(json.loads((run.run_dir / "world.json").read_text())["trials"]) == 1


@pytest.mark.parametrize("edit, message", [
    (lambda p, d: p.update(scenario_hash="0" * 64), "scenario_hash: "),
    (lambda p, d: p.update(scenario_file=str(d / "swapped.yaml"), scenario_hash=""), "force_policy"),
])
def test_a_robot_node_checks_the_hash_of_its_parameter_file(foreign, tmp_path, edit, message):
    scenario, policy, swapped = foreign
    params = robot_parameters(load_scenario(scenario), scenario, 1, TeamOptions(scenario=scenario), policy, tmp_path)
    assert params["scenario_hash"] == scenario_hash(load_scenario(scenario))
    edit(params, tmp_path)
    params_file = tmp_path / "robot.yaml"
    params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
    done = subprocess.run([sys.executable, "-m", "social_foraging.nodes.robot", "--ros-args", "-r", "__ns:=/robot_1",
                           "--params-file", str(params_file)], env=ros_env(99), capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and message in lines[0], done.stdout + done.stderr
    assert "Traceback" not in done.stderr
