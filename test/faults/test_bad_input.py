"""Corrupt or mismatched inputs to run_team.py and to the nodes started alone (issue 6).

Each bad input gives one line naming the file (or option) and the problem, exit code 2; nothing
starts (no run directory, no process, no training) and no existing file is touched.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fault_support import REPO, RUN_TEAM, ros_env, write_scenario  # noqa: E402


def _scenario_edit(kind: str):
    """A one-mistake edit of the parsed scenario, and a fragment of the message it must give."""
    def set_in(path, value):
        def edit(raw):
            node = raw
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
        return edit

    return {
        "unknown type": (set_in(["robots", 2, "type"], "X9"), "robots[2].type: unknown robot type 'X9'"),
        "duplicate id": (set_in(["robots", 1, "id"], 1), "robots[1].id: duplicate robot id 1"),
        "ids not 1..m": (set_in(["robots", 2, "id"], 5), "robots: robot ids must be 1..3"),
        "no entities": (set_in(["entities", "count"], 0), "entities.count: must be in [1, 500], got 0"),
        "entities do not fit": (set_in(["entities", "count"], 500), "entities.count: 500 entities"),
        "matrix rows": (lambda raw: raw["social"].update(affiliation=raw["social"]["affiliation"][:2]),
                        "social.affiliation: expected 3 rows"),
        "asymmetric kinship": (set_in(["social", "kinship", 0, 1], 0.9), "social.kinship[0][1]: matrix must be"),
        "matrix entry": (set_in(["social", "affiliation", 0, 1], "x"), "social.affiliation[0][1]: expected a number"),
        "negative speed": (set_in(["robot_types", "P2", "speed"], -0.5),
                           "robot_types.P2.speed: must be in [0.05, 2] m/s"),
        "ranks": (set_in(["robots", 0, "physical_rank", "mobility"], 7), "physical_rank.mobility: ranks must be"),
        "unknown key": (set_in(["entities", "colour"], "red"), "entities.colour"),
        "no robot can pick": (set_in(["robot_types", "P2", "capacity"], 0),
                              "robot_types.P2.capacity: must be in [1, 2], got 0"),
        "team does not fit on the home rim": (set_in(["robot_types", "P2", "radius"], 1.0),
                                              "field.home.radius: 3 robots do not fit side by side"),
    }[kind]


def _fingerprint(directory: Path) -> dict[str, str]:
    """Name -> sha256 of every file under ``directory``."""
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _run_team(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(RUN_TEAM), "--no-progress", *args], env=ros_env(None),
                          capture_output=True, text=True, timeout=60, cwd=cwd)


def _assert_one_line_exit_2(done: subprocess.CompletedProcess, *fragments: str) -> None:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stdout + done.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    assert "Traceback" not in done.stdout + done.stderr
    assert "team of" not in done.stdout and "training" not in done.stdout, done.stdout


@pytest.fixture
def workspace(tmp_path, fault_team):
    """A directory with the good scenario and policy, a bag that must survive, and run_team's run dir path."""
    scenario, policy = fault_team
    (tmp_path / "policy.npz").write_bytes(policy.read_bytes())
    (tmp_path / "existing.mcap").write_bytes(b"an earlier recording")
    return tmp_path, scenario, tmp_path / "policy.npz"


@pytest.mark.parametrize("kind", ["unknown type", "duplicate id", "ids not 1..m", "no entities", "entities do not fit",
                                  "matrix rows", "asymmetric kinship", "matrix entry", "negative speed", "ranks",
                                  "unknown key", "no robot can pick", "team does not fit on the home rim"])
def test_scenario_with_one_mistake(workspace, kind):
    directory, _, policy = workspace
    edit, message = _scenario_edit(kind)
    bad = write_scenario(directory / "bad.yaml", edit=edit)
    before = _fingerprint(directory)
    done = _run_team(["--scenario", str(bad), "--policy", str(policy), "--run-dir", str(directory / "run")],
                     directory)
    _assert_one_line_exit_2(done, str(bad), message)
    assert _fingerprint(directory) == before and not (directory / "run").exists()


@pytest.mark.parametrize("text, message", [
    ("name: [unclosed\n", "bad YAML at line"),
    ("", "file is empty"),
    ("- just\n- a list\n", "expected a mapping"),
    (None, "file not found"),
])
def test_scenario_file_unreadable(workspace, text, message):
    directory, _, policy = workspace
    bad = directory / "broken.yaml"
    if text is not None:
        bad.write_text(text)
    before = _fingerprint(directory)
    done = _run_team(["--scenario", str(bad), "--policy", str(policy), "--run-dir", str(directory / "run")],
                     directory)
    _assert_one_line_exit_2(done, str(bad), message)
    assert _fingerprint(directory) == before and not (directory / "run").exists()


def _policy_variant(kind: str, good: Path, scenario: Path, target: Path) -> str:
    """Write a wrong policy file of ``kind`` at ``target``; the message fragment it must give."""
    from social_foraging.core.abstract_state import state_encoding
    from social_foraging.core.policy_table import load_policy, save_policy
    from social_foraging.scenario_file import load_scenario
    tables = load_policy(good)
    if kind == "truncated":
        target.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
        return "not a readable policy file (truncated or corrupt)"
    if kind == "not a policy":
        np.savez(target, weights=np.zeros(3))
        return "schema_version: missing"
    if kind == "text":
        target.write_text('{"q": [1, 2, 3]}')
        return "truncated or corrupt"
    if kind == "other scenario":
        save_policy(target, replace(tables, scenario_name="scenario_2"))
        return "scenario_name: policy learned on 'scenario_2'"
    if kind == "other state encoding":
        # Same scenario name, but learned with 6 entities: the (g, c) ranges of eq. 6 differ.
        other = load_scenario(write_scenario(target.with_suffix(".yaml"), entities=6))
        save_policy(target, replace(tables, state_encoding=state_encoding(other).describe()))
        return "state_encoding: policy encoding"
    if kind == "non-finite table":
        table = tables.robot(1)
        table.row(next(iter(table.table.keys())))[0] = np.nan
        save_policy(target, tables)
        return "robot_1/q_role: contains non-finite values"
    assert kind == "missing"
    return "policy file not found"


@pytest.mark.parametrize("kind", ["truncated", "not a policy", "text", "other scenario", "other state encoding",
                                  "non-finite table", "missing"])
def test_wrong_policy_file(workspace, kind):
    directory, scenario, policy = workspace
    bad = directory / "bad_policy.npz"
    message = _policy_variant(kind, policy, scenario, bad)
    before = _fingerprint(directory)
    done = _run_team(["--scenario", str(scenario), "--policy", str(bad), "--run-dir", str(directory / "run"),
                      "--bag", str(directory / "new.mcap")], directory)
    _assert_one_line_exit_2(done, str(bad), message)
    assert _fingerprint(directory) == before and not (directory / "run").exists()
    assert not (directory / "new.mcap").exists()


@pytest.mark.parametrize("args, message", [
    (["--bag", "existing.mcap"], "--bag: existing.mcap already exists"),
    (["--trials", "0"], "--trials: must be >= 1"),
    (["--step-timeout", "nan"], "--step-timeout: must be positive"),
    (["--domain-id", "300"], "--domain-id: must be in 0..101"),
])
def test_bad_command_line_value(workspace, args, message):
    directory, scenario, policy = workspace
    before = _fingerprint(directory)
    done = _run_team(["--scenario", str(scenario), "--policy", str(policy), "--run-dir", str(directory / "run"),
                      *args], directory)
    _assert_one_line_exit_2(done, message)
    assert _fingerprint(directory) == before and not (directory / "run").exists()


@pytest.mark.parametrize("node, edit, message", [
    ("robot", lambda p, d: p.update(policy_file=str(d / "truncated.npz")), "truncated or corrupt"),
    ("robot", lambda p, d: p.update(rank=3), "rank: robot 1 has task-force rank 1"),
    ("robot", lambda p, d: p.update(scenario_file=str(d / "nope.yaml")), "file not found"),
    ("world_sim", lambda p, d: p.update(physics_dt=-0.05), "physics_dt: must be a positive number"),
    ("world_sim", lambda p, d: p.update(step_timeout=0.0), "step_timeout: must be a positive number"),
])
def test_node_started_alone_with_a_bad_parameter_file(workspace, node, edit, message):
    """The nodes check their parameter files too (a user may write one by hand): exit 2, one line."""
    import yaml

    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.options import TeamOptions
    from social_foraging.team.plan import robot_parameters, world_parameters
    directory, scenario_path, policy = workspace
    (directory / "truncated.npz").write_bytes(policy.read_bytes()[:300])
    (directory / "robot_1_learned.npz").write_bytes(policy.read_bytes())
    options = TeamOptions(scenario=scenario_path, learn=True)
    if node == "robot":
        params = robot_parameters(load_scenario(scenario_path), scenario_path, 1, options, policy, directory)
        params["save_policy_file"] = str(directory / "robot_1_learned.npz")
        argv = ["-m", "social_foraging.nodes.robot", "--ros-args", "-r", "__ns:=/robot_1"]
    else:
        params = world_parameters(scenario_path, options, directory)
        argv = ["-m", "social_foraging.nodes.world_sim", "--ros-args"]
    edit(params, directory)
    params_file = directory / f"{node}.yaml"
    params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
    before = _fingerprint(directory)
    done = subprocess.run([sys.executable, *argv, "--params-file", str(params_file)], env=ros_env(99),
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    _assert_one_line_exit_2(done, message)
    assert _fingerprint(directory) == before
