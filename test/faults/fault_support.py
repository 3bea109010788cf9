"""Shared pieces of the fault-injection tests: a small scenario, real run_team processes, a probe node.

Every ROS test of this directory holds a domain in 70..99 for as long as it runs (``free_domain``,
released by the autouse fixture of conftest.py); run_team claims ids by itself only in 40..69.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml
from ros_domains import FAULT_TEST_DOMAINS, DomainClaim

REPO = Path(__file__).resolve().parents[2]
RUN_TEAM = REPO / "scripts" / "run_team.py"
TEAM_SMALL = REPO / "test" / "ros" / "fixtures" / "team_small.yaml"


def write_scenario(path: Path, entities: int = 4, edit=None) -> Path:
    """The three-robot test scenario (two P2, one S_P1, 8 m field) with ``entities`` entities.

    ``edit(raw)`` may change the parsed YAML before it is written (a scenario with one mistake).
    """
    raw = yaml.safe_load(TEAM_SMALL.read_text(encoding="utf-8"))
    raw["name"] = "fault_test_small"
    raw["entities"]["count"] = entities
    if edit is not None:
        edit(raw)
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def train_policy(scenario_path: Path, target: Path, seed: int = 0, trials: int = 800) -> Path:
    """Train a policy for ``scenario_path`` with the fast trainer (seconds) and save it."""
    from social_foraging.core.condition import Condition
    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.policy import train_policy as train
    return train(load_scenario(scenario_path), Condition.social_default(), seed, trials, target)


HELD: list[DomainClaim] = []           # this test's claims, released when it ends


def free_domain(exclude: tuple[int, ...] = ()) -> int:
    """A test domain in 70..99 that no other test holds, held by this test until it ends."""
    claim = DomainClaim(FAULT_TEST_DOMAINS, exclude)
    HELD.append(claim)
    return claim.domain


def release_domains() -> None:
    """Give back every domain this test claimed."""
    while HELD:
        HELD.pop().release()


def ros_env(domain_id: int | None, extra: dict | None = None) -> dict:
    """Environment of a child: its domain (None = let run_team pick), discovery on this host only."""
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = str(REPO / "src") + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra or {})
    return env


def process_group_members(pgid: int) -> list[int]:
    """Pids of every live (non-zombie) process whose process group is ``pgid`` (read from /proc)."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        # Fields after the parenthesised command: state ppid pgrp ...
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            members.append(int(entry.name))
    return members


def alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return state[state.rindex(")") + 2] != "Z"


class TeamRun:
    """``scripts/run_team.py`` as a real child process in a session of its own."""

    def __init__(self, args: list[str], run_dir: Path, domain_id: int | None, env_extra: dict | None = None) -> None:
        self.run_dir = run_dir
        self.domain_id = domain_id
        self.out_path = run_dir.parent / f"{run_dir.name}.stdout"
        self.err_path = run_dir.parent / f"{run_dir.name}.stderr"
        argv = [sys.executable, str(RUN_TEAM), "--no-progress", "--run-dir", str(run_dir), *args]
        if domain_id is not None:
            argv += ["--domain-id", str(domain_id)]
        self._out = open(self.out_path, "w", encoding="utf-8")
        self._err = open(self.err_path, "w", encoding="utf-8")
        self.child = subprocess.Popen(argv, env=ros_env(domain_id, env_extra), stdout=self._out, stderr=self._err,
                                      stdin=subprocess.DEVNULL, cwd=REPO, start_new_session=True)
        self.started = time.monotonic()

    @property
    def stdout(self) -> str:
        """What run_team printed so far."""
        return self.out_path.read_text(encoding="utf-8")

    @property
    def stderr(self) -> str:
        """What run_team wrote to stderr so far."""
        return self.err_path.read_text(encoding="utf-8")

    def processes(self) -> dict | None:
        """run_team's processes.json (domain, process group, pids), None until written."""
        try:
            return json.loads((self.run_dir / "processes.json").read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return None

    def world_summary(self) -> dict | None:
        """world_sim's summary so far."""
        try:
            return json.loads((self.run_dir / "world.json").read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return None

    def wait_until(self, predicate, timeout: float, what: str) -> None:
        """Poll ``predicate`` until true; fail (with run_team's output) on timeout or if run_team ended."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            if self.child.poll() is not None:
                raise AssertionError(f"run_team ended (code {self.child.returncode}) before {what}:\n"
                                     f"{self.stdout}\n{self.stderr}")
            time.sleep(0.1)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}:\n{self.stdout}\n{self.stderr}")

    def wait(self, timeout: float) -> int:
        """Wait for run_team to exit; on a timeout stop everything and fail."""
        try:
            return self.child.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"run_team did not finish in {timeout} s:\n{self.stdout}\n{self.stderr}") from None

    def kill(self) -> None:
        """SIGKILL run_team's session and its children's process group, whatever is left."""
        groups = [self.child.pid]
        info = self.processes()
        if info is not None:
            groups.append(info["process_group"])
        for group in groups:
            try:
                os.killpg(group, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        try:
            self.child.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass

    def close(self) -> None:
        """Make sure nothing of the run is left, close the output files."""
        self.kill()
        self._out.close()
        self._err.close()


class Probe:
    """An rclpy node of the test on a domain, spun in a background thread."""

    def __init__(self, domain_id: int, name: str = "fault_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:   # noqa: BLE001 - the context is shut down under the spinning thread
            pass

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        import rclpy
        self.executor.shutdown()
        self._thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def finalized_bag_messages(path: Path) -> dict[str, list]:
    """Every message of a finalized bag, decoded by readers this project did not write.

    The file must have its summary, statistics and message index (``mcap``'s indexed reader), and
    ``rosbags``' AnyReader (definitions from the file only) and ``mcap_ros2`` must both decode every
    message. Returns topic -> decoded ``mcap_ros2`` messages in log-time order.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None, f"{path}: no summary"
        assert summary.chunk_indexes, f"{path}: no chunk index"
        by_topic: dict[str, list] = {}
        for _, channel, _, message in reader.iter_decoded_messages(log_time_order=True):
            by_topic.setdefault(channel.topic, []).append(message)
    assert sum(len(v) for v in by_topic.values()) == summary.statistics.message_count
    with AnyReader([path]) as foreign:
        count = sum(1 for connection, _, raw in foreign.messages()
                    if foreign.deserialize(raw, connection.msgtype) is not None)
    assert count == summary.statistics.message_count
    return by_topic
