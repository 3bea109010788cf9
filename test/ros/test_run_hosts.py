"""scripts/run_hosts.py: the team across simulated hosts (network namespaces on a bridge), for real.

Each run's trials must equal the single-host lockstep run's exactly, with and without packet loss and a
rate limit; a robot whose host link goes down is stopped like a killed robot; nothing crosses between
hosts through shared memory; the namespaces and processes are gone afterwards, even after a SIGKILL.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("social_foraging_interfaces.msg")

from social_foraging.team.hosts import missing_tools  # noqa: E402
from ros_domains import DomainClaim  # noqa: E402
from team_support import (REPO, SMALL_SCENARIO, ros_env, run_team_cli, table_rows,  # noqa: E402
                          train_small_policy)

RUN_HOSTS = REPO / "scripts" / "run_hosts.py"
MISSING = missing_tools(loss=2, rate="1mbit")
needs_hosts = pytest.mark.skipif(MISSING is not None, reason=f"simulated hosts: {MISSING}")
pytestmark = [pytest.mark.ros]
TRIALS = 2
RUN_TIMEOUT_S = 240.0     # a failure bound only


@pytest.fixture(scope="module")
def policy(tmp_path_factory):
    return train_small_policy(tmp_path_factory.mktemp("hosts_policy") / "policy.npz")


@pytest.fixture(scope="module")
def single_host(policy, tmp_path_factory):
    """The single-host lockstep run of the same team: its table rows and world summary."""
    claim = DomainClaim()
    run_dir = tmp_path_factory.mktemp("single_host") / "run"
    try:
        done = run_team_cli(["--scenario", str(SMALL_SCENARIO), "--trials", str(TRIALS), "--policy", str(policy),
                             "--no-record", "--run-dir", str(run_dir)], claim.domain)
    finally:
        claim.release()
    assert done.returncode == 0, done.stdout + done.stderr
    return table_rows(done.stdout), json.loads((run_dir / "world.json").read_text())


class HostsRun:
    """``scripts/run_hosts.py`` as a child in a session of its own, on a domain of its own."""

    def __init__(self, args: list[str], run_dir: Path, policy: Path) -> None:
        self.claim = DomainClaim()
        self.run_dir = run_dir
        self.out = run_dir.parent / f"{run_dir.name}.out"
        argv = [sys.executable, str(RUN_HOSTS), "--scenario", str(SMALL_SCENARIO), "--policy", str(policy),
                "--no-record", "--no-progress", "--run-dir", str(run_dir), "--domain-id", str(self.claim.domain),
                *args]
        with open(self.out, "w", encoding="utf-8") as out:
            self.child = subprocess.Popen(argv, env=ros_env(self.claim.domain), stdout=out, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, cwd=REPO, start_new_session=True)

    @property
    def output(self) -> str:
        """What run_hosts printed so far."""
        return self.out.read_text(encoding="utf-8")

    def json(self, name: str) -> dict | None:
        """A JSON file of the run directory, None until it is written whole."""
        try:
            return json.loads((self.run_dir / name).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return None

    def wait_until(self, predicate, what: str):
        """Poll ``predicate`` until it returns something true; fail if run_hosts ends first or it takes too long."""
        deadline = time.monotonic() + RUN_TIMEOUT_S
        while time.monotonic() < deadline and self.child.poll() is None:
            value = predicate()
            if value:
                return value
            time.sleep(0.05)
        raise AssertionError(f"no {what}:\n{self.output}")

    def wait(self) -> int:
        """run_hosts's exit code (on the failure bound, SIGINT then SIGKILL to its pid)."""
        try:
            return self.child.wait(timeout=RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.kill(self.child.pid, signal.SIGINT)
            try:
                self.child.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.kill(self.child.pid, signal.SIGKILL)
                self.child.wait()
            raise AssertionError(f"run_hosts did not finish:\n{self.output}") from None
        finally:
            self.claim.release()


def team_pids(run: HostsRun) -> dict[str, int]:
    return (run.json("processes.json") or {}).get("pids", {})


def namespaces() -> set[str]:
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return {line.split()[0] for line in listed.splitlines() if line.strip()}


def alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def assert_all_removed(run: HostsRun) -> None:
    """No namespace of the run and no process of its team is left."""
    hosts = run.json("hosts.json")
    assert hosts is not None, run.output
    ours = {h["namespace"] for h in hosts["hosts"]} | {hosts["switch"]}
    assert not ours & namespaces()
    assert not [name for name, pid in team_pids(run).items() if alive(pid)]


def sim_facts(world: dict) -> list[dict]:
    """A world summary's trials without their wall-clock time."""
    return [{k: v for k, v in trial.items() if k != "wall_seconds"} for trial in world["trials"]]


def assert_same_trials(run: HostsRun, single_host, trials: int = TRIALS) -> None:
    """The run's first ``trials`` trials are the single-host run's, in every column and every number."""
    rows, world = single_host
    assert table_rows(run.output) == rows[:trials]                               # the per-trial table
    assert sim_facts(run.json("world.json")) == sim_facts(world)[:trials]     # completion times, distances
    assert run.output.strip().splitlines()[-1].startswith("real-time factor: ")


@needs_hosts
@pytest.mark.slow
def test_trials_across_three_hosts_equal_the_single_host_run_over_udp_only(policy, single_host, tmp_path):
    run = HostsRun(["--hosts", "3", "--trials", str(TRIALS)], tmp_path / "run", policy)
    # Mid-run: every team process is in its host's network namespace and maps no Fast DDS shared memory.
    run.wait_until(lambda: (run.json("world.json") or {}).get("trials"), "first trial")
    pids = team_pids(run)
    spaces = {name: os.readlink(f"/proc/{pid}/ns/net") for name, pid in pids.items()}
    shared_memory = {name: [line for line in Path(f"/proc/{pid}/maps").read_text().splitlines()
                            if "/dev/shm/fastrtps" in line] for name, pid in pids.items()}
    assert run.wait() == 0, run.output
    assert_same_trials(run, single_host)
    hosts = run.json("hosts.json")
    assert [h["processes"] for h in hosts["hosts"]] == [["world_sim"], ["robot_1", "robot_2"], ["robot_3"]]
    assert len({spaces["world_sim"], spaces["robot_1"], spaces["robot_3"]}) == 3
    assert spaces["robot_1"] == spaces["robot_2"] != os.readlink("/proc/self/ns/net")
    assert shared_memory == {name: [] for name in pids}
    assert hosts["env"]["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
    # The team's traffic crossed every host's link.
    assert all(hosts["traffic"][str(k)]["tx_bytes"] > 10_000 and hosts["traffic"][str(k)]["rx_bytes"] > 10_000
               for k in range(3))
    assert_all_removed(run)


@needs_hosts
@pytest.mark.slow
def test_with_packet_loss_and_a_rate_limit_every_trial_completes_with_the_same_results(policy, single_host,
                                                                                       tmp_path):
    run = HostsRun(["--hosts", "3", "--trials", "1", "--loss", "2", "--rate", "2mbit"], tmp_path / "run", policy)
    assert run.wait() == 0, run.output
    assert_same_trials(run, single_host, trials=1)
    assert "loss 2 %, rate 2mbit" in run.output
    assert float(run.output.strip().splitlines()[-1].split(": ")[1]) > 0
    assert_all_removed(run)


@needs_hosts
@pytest.mark.slow
def test_a_robot_whose_host_link_goes_down_is_stopped_like_a_killed_robot(policy, tmp_path):
    run = HostsRun(["--hosts", "3", "--trials", "2", "--step-timeout", "5.0"], tmp_path / "run", policy)
    run.wait_until(lambda: len((run.json("world.json") or {}).get("trials", [])) >= 1, "first trial")
    victim = run.json("hosts.json")["hosts"][2]
    assert victim["processes"] == ["robot_3"]
    subprocess.run(["ip", "-n", victim["namespace"], "link", "set", victim["link"], "down"], check=True)
    assert run.wait() == 0, run.output
    out = run.output
    assert "robot 3 lost at t=" in out and "no answer to tick" in out
    world = run.json("world.json")
    assert [f["robot_id"] for f in world["faults"]] == [3]
    assert world["faults"][0]["trial_index"] >= 1
    assert len(world["trials"]) == 2 and all(t["completed"] for t in world["trials"])
    assert_all_removed(run)


@needs_hosts
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_an_interrupted_or_killed_run_leaves_no_namespace_and_no_process(policy, tmp_path, sig):
    run = HostsRun(["--hosts", "3", "--trials", "50"], tmp_path / "run", policy)
    run.wait_until(lambda: team_pids(run) and run.json("hosts.json"), "team")
    os.kill(run.child.pid, sig)
    assert run.child.wait() == (1 if sig == signal.SIGINT else -signal.SIGKILL)
    run.claim.release()
    # After Ctrl-C run_hosts removes everything itself; after SIGKILL the reapers end the team and
    # delete the namespaces (their own bounds: a few seconds).
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            assert_all_removed(run)
            return
        except AssertionError:
            time.sleep(0.1)
    assert_all_removed(run)


@pytest.mark.parametrize("args, needle", [
    (["--hosts", "1"], "--hosts"),
    (["--hosts", "9"], "--hosts: at most 4"),
    (["--loss", "150"], "--loss"),
    (["--rate", "fast"], "--rate"),
])
def test_bad_values_give_one_line_and_exit_2(args, needle, tmp_path, policy):
    done = subprocess.run([sys.executable, str(RUN_HOSTS), "--scenario", str(SMALL_SCENARIO), "--policy", str(policy),
                           "--run-dir", str(tmp_path / "run"), *args], capture_output=True, text=True, cwd=REPO,
                          timeout=60)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and needle in lines[0], done.stderr
    assert not (tmp_path / "run").exists()


def test_a_missing_tool_is_named_in_one_line_with_exit_2(tmp_path, policy):
    env = dict(os.environ, PATH=str(tmp_path))       # no ip, nft or tc on this PATH
    done = subprocess.run([sys.executable, str(RUN_HOSTS), "--scenario", str(SMALL_SCENARIO), "--policy", str(policy),
                           "--loss", "2", "--run-dir", str(tmp_path / "run")], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=60)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "root" in lines[0] if os.geteuid() != 0 else "ip not found: install iproute2" in lines[0]
    assert not (tmp_path / "run").exists()


def test_params_only_writes_the_one_team_parameter_file_and_starts_nothing(tmp_path, policy):
    import yaml
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "run_team.py"), "--params-only", "--scenario",
                           str(SMALL_SCENARIO), "--policy", str(policy), "--run-dir", str(tmp_path / "run")],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 0, done.stderr
    params = tmp_path / "run" / "team_params.yaml"
    assert done.stdout.strip() == f"wrote {params}"
    document = yaml.safe_load(params.read_text())
    assert set(document) == {"/**", "/robot_1/robot", "/robot_2/robot", "/robot_3/robot", "/world_sim"}
    assert document["/**"]["ros__parameters"]["policy_file"] == str(policy.resolve())
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["team_params.yaml"]   # no node ran
