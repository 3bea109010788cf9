"""Shared pieces of the team's ROS tests: a small scenario, a trained policy, real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path


REPO = Path(__file__).resolve().parents[2]
SMALL_SCENARIO = Path(__file__).resolve().parent / "fixtures" / "team_small.yaml"
RUN_TEAM = REPO / "scripts" / "run_team.py"





def train_small_policy(path: Path, seed: int = 0, trials: int = 1500, scenario_file: Path = SMALL_SCENARIO) -> Path:
    """Train and save a policy for the small scenario (or ``scenario_file``) with the fast trainer (seconds)."""
    from social_foraging.core.condition import Condition
    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.policy import train_policy
    return train_policy(load_scenario(scenario_file), Condition.social_default(), seed, trials, path)


def ros_env(domain_id: int) -> dict:
    """Environment of a child process on its own domain, discovery limited to this host."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = str(REPO / "src") + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def run_team_cli(args: list[str], domain_id: int, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run scripts/run_team.py to the end and return its output (on a timeout, its whole session is killed)."""
    argv = [sys.executable, str(RUN_TEAM), "--no-progress", "--domain-id", str(domain_id), *args]
    child = subprocess.Popen(argv, env=ros_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             cwd=REPO, start_new_session=True)
    try:
        stdout, stderr = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGINT)
        try:
            stdout, stderr = child.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(child.pid, signal.SIGKILL)
            stdout, stderr = child.communicate()
        raise AssertionError(f"run_team timed out after {timeout} s:\n{stdout}\n{stderr}") from None
    return subprocess.CompletedProcess(argv, child.returncode, stdout, stderr)


def table_rows(stdout: str) -> list[list[str]]:
    """The per-trial rows of run_team's table (split on whitespace)."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.lstrip().startswith("trial"))
    rows = []
    for line in lines[start + 1:]:
        if line.startswith(("real-time factor", "start-up", "robot ", "problem")):
            break
        rows.append(line.split())
    return rows


class TeamProcesses:
    """world_sim and the robot nodes started directly from run_team's parameter files."""

    def __init__(self, run_dir: Path, domain_id: int, robot_ids: list[int]) -> None:
        self.run_dir = run_dir
        self.env = ros_env(domain_id)
        self.robot_ids = robot_ids
        self.children: dict[str, subprocess.Popen] = {}
        self.logs = []

    def start(self) -> None:
        """Start the robots, then the world (each in its own process group)."""
        for rid in self.robot_ids:
            self._start(f"robot_{rid}", ["-m", "social_foraging.nodes.robot", "--ros-args", "-r",
                                         f"__ns:=/robot_{rid}", "--params-file",
                                         str(self.run_dir / f"robot_{rid}.yaml")])
        self._start("world_sim", ["-m", "social_foraging.nodes.world_sim", "--ros-args", "--params-file",
                                  str(self.run_dir / "world_sim.yaml")])

    def _start(self, name: str, argv: list[str]) -> None:
        log = open(self.run_dir / f"{name}.log", "w", encoding="utf-8")
        self.logs.append(log)
        self.children[name] = subprocess.Popen([sys.executable, *argv], env=self.env, stdout=log,
                                               stderr=subprocess.STDOUT, start_new_session=True, cwd=REPO)

    def log(self, name: str) -> str:
        """Everything a child wrote so far."""
        return (self.run_dir / f"{name}.log").read_text(encoding="utf-8")

    def stop(self) -> None:
        """SIGINT every child, then SIGKILL its process group if it is still there."""
        for child in self.children.values():
            if child.poll() is None:
                os.killpg(child.pid, signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for child in self.children.values():
            try:
                child.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(child.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            child.wait()
        for log in self.logs:
            log.close()


def local_completion_times(policy_path: Path, trials: int, seed: int = 0,
                           scenario_file: Path = SMALL_SCENARIO) -> list[float]:
    """The same experiment stepped in-process (no ROS): the lockstep run must match it exactly."""
    from social_foraging.core.policy_table import load_policy
    from social_foraging.team.in_process import agents_acting_on, run_local_team
    from social_foraging.core.scenario import experiment_placement
    from social_foraging.scenario_file import load_scenario
    scenario = load_scenario(scenario_file)
    agents = agents_acting_on(scenario, load_policy(policy_path), seed)
    run = run_local_team(scenario, experiment_placement(scenario, seed), agents, trials)
    return [record.completion_time for record in run.records]
