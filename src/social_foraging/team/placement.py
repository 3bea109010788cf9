"""Where the team's processes run and how each is started: which robots share a process, the node
processes of a team (the same for run_team and for ``ros2 launch social_foraging team.launch.py``),
and on which host each process runs."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

EXECUTABLES = ("world_sim", "robot", "recorder", "view")   # social_foraging.nodes.<name>, lib/social_foraging/<name>
SMALL_TEAM = 5             # robots up to which each robot gets a process of its own by default
PROCESSES_PER_CORE = 1     # robot processes per core by default for larger teams


@dataclass(frozen=True)
class NodeProcess:
    """One process of the team: an executable of ``EXECUTABLES``, started with the team's parameter file
    (``params_file``) and/or inline parameters, in a namespace or with arguments before ``--ros-args``."""

    name: str                                  # robot_3, robots_1-5, world_sim, recorder
    executable: str
    namespace: str | None = None
    arguments: tuple[str, ...] = ()
    params_file: bool = True
    parameters: dict = field(default_factory=dict)

    def ros_arguments(self, params_file: Path) -> list[str]:
        """The command-line arguments after the executable: what ``ros2 run`` would be given."""
        return [*self.arguments, "--ros-args", *self.ros_args(params_file)]

    def ros_args(self, params_file: Path, namespace: bool = True) -> list[str]:
        """What follows ``--ros-args``: the namespace remap (unless a launch file sets it), then the
        team's file, then the process's own parameters. Those name the node (``world_sim:name``) when
        the file is given too, since a file's section for the node outranks ``-p name:=value``."""
        argv = ["-r", f"__ns:={self.namespace}"] if namespace and self.namespace else []
        if self.params_file:
            argv += ["--params-file", str(params_file)]
        prefix = f"{self.executable}:" if self.params_file else ""
        for name, value in self.parameters.items():
            argv += ["-p", f"{prefix}{name}:={json.dumps(value)}"]
        return argv


def default_robots_per_process(robots: int, cores: int | None = None) -> int:
    """Robot nodes per process that run_team chooses for a team of ``robots`` on ``cores`` (this machine's).

    Robots sharing a process share its DDS participant, its deliveries and its warm caches, so a large
    team on few cores runs faster and in far less memory grouped: one robot process per core ran 20 and 50
    robots 1.2-1.35x faster than two per core, in two thirds of the memory (docs/benchmarks.md). A small
    team keeps a process per robot, as a robot on its own computer would."""
    cores = cores or os.cpu_count() or 1
    return 1 if robots <= SMALL_TEAM else math.ceil(robots / (PROCESSES_PER_CORE * cores))


def robot_process_groups(robot_ids: list[int], per_process: int) -> dict[str, list[int]]:
    """Process name -> the robot ids it runs: ``robot_<id>`` each with ``per_process`` 1, runs of
    ``per_process`` else, and 0 for run_team's choice by team size (``default_robots_per_process``)."""
    if per_process == 0:
        per_process = default_robots_per_process(len(robot_ids))
    if per_process <= 1:
        return {f"robot_{rid}": [rid] for rid in robot_ids}
    chunks = [robot_ids[k:k + per_process] for k in range(0, len(robot_ids), per_process)]
    return {(f"robots_{c[0]}-{c[-1]}" if len(c) > 1 else f"robot_{c[0]}"): c for c in chunks}


def robot_processes(robot_ids: list[int], per_process: int) -> list[NodeProcess]:
    """The robots' processes: one robot in its namespace ``/robot_<id>``, or several (``--robots 1,2,3``),
    each node in its own namespace, sharing one process."""
    return [NodeProcess(name, "robot", namespace=f"/robot_{ids[0]}") if len(ids) == 1
            else NodeProcess(name, "robot", arguments=("--robots", ",".join(map(str, ids))))
            for name, ids in robot_process_groups(robot_ids, per_process).items()]


def world_process(recorder_waited_for: bool = True) -> NodeProcess:
    """world_sim, from the team's parameter file; without a recorder it must not wait for one."""
    return NodeProcess("world_sim", "world_sim", parameters={} if recorder_waited_for else {"recorder_topics": ""})


def recorder_process(bag: Path, scenario_file: Path, topics: list[str]) -> NodeProcess:
    """The recorder: every topic of ``topics`` into ``bag``, log times in sim time."""
    return NodeProcess("recorder", "recorder", params_file=False,
                       parameters={"use_sim_time": True, "bag_path": str(bag),
                                   "scenario_path": str(Path(scenario_file).resolve()), "topics": list(topics)})


def view_process(scenario_file: Path, port: int) -> NodeProcess:
    """The live view: a Foxglove WebSocket server on ``port`` (``nodes/view.py``)."""
    return NodeProcess("view", "view", params_file=False,
                       parameters={"scenario_file": str(Path(scenario_file).resolve()), "port": int(port)})


class Launcher(Protocol):
    """Where the team's processes run when not all on this host's network (``hosts.SimulatedHosts``)."""

    env: dict[str, str]
    """Environment every child gets on top of run_team's (discovery beyond localhost, transports)."""

    def command(self, name: str, argv: list[str]) -> list[str]:
        """The command that runs ``argv`` of the process ``name`` (world_sim, recorder, robot_N) where it belongs."""
