"""Run the decentralized team on ROS 2: world_sim, one process per robot, and the recorder.

``run_team(options)`` validates every input first (scenario, policy, numbers: a bad one is one
``InputError`` line and exit 2 before any node starts), trains a policy with the fast trainer when
none is given or cached, derives each node's ``ros__parameters`` file from the one scenario file,
spawns the processes in their own process group on an isolated DDS domain (a free
``ROS_DOMAIN_ID`` claimed with a lock file, discovery limited to this host, or placed on other hosts
by a ``Launcher``), waits for the trials,
shuts every child down (SIGINT, then SIGTERM, then SIGKILL), and prints the per-trial table with the
abstract simulator's prediction for the same placement and policy beside the physical time. A child
that crashed is named with its error; if run_team itself dies, the reaper (``nodes/reaper.py``) ends
every child within ``REAPER_GRACE`` + 1 s, whatever the child is doing.
"""

from __future__ import annotations

import ctypes
import fcntl
import importlib.util
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import numpy as np
import yaml

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.policy_table import PolicyTables, load_policy, save_policy, tables_from_result
from social_foraging.core.scenario import Scenario
from social_foraging.core.social_structure import build_social_structure
from social_foraging.core.trainer import Condition, completion_time_on_tables, run_experiment
from social_foraging.errors import InputError
from social_foraging.nodes.team_setup import EXECUTORS, experiment_placement
from social_foraging.scenario_file import load_scenario

REPO = Path(__file__).resolve().parents[2]
DEFAULT_SCENARIO = REPO / "config" / "scenarios" / "scenario_2.yaml"
POLICY_CACHE = REPO / "results" / "policies"
RUNS_DIR = REPO / "results" / "team_runs"
DOMAIN_RANGE = range(40, 100)          # ids run_team may claim (tests use 10-39)
LOCK_DIR = Path(tempfile.gettempdir())
SHUTDOWN_GRACE = 2.0                  # s after SIGINT before SIGTERM, SIGKILL 1 s later: all end within 5 s
REAPER_GRACE = 2.0                    # s after the reaper's SIGTERM before its SIGKILL (run_team died)
REAPER = Path(__file__).resolve().parent / "nodes" / "reaper.py"
# Signals that mean a child crashed (a fault of its own), not that it was stopped.
CRASH_SIGNALS = (signal.SIGSEGV, signal.SIGABRT, signal.SIGBUS, signal.SIGFPE, signal.SIGILL)
EXIT_INTERRUPTED = 130                # a node's exit code after SIGINT (a stop, not a crash)
ERROR_LINE = re.compile(r"^([A-Za-z_][\w.]*(Error|Exception|Interrupt|Violation)\b.*)$", re.MULTILINE)
CONDITIONS = {"social": Condition.social_default, "non_social": Condition.non_social}
PR_SET_PDEATHSIG = 1                  # linux/prctl.h
SHM_DIR = Path("/dev/shm")            # where Fast DDS keeps its shared-memory segments
DATA_SEGMENT = re.compile(r"fastrtps_[0-9a-f]{16}")   # one writer's segment, locked by it while it lives


@dataclass
class TeamOptions:
    """What a team run does (the command line of scripts/run_team.py)."""

    scenario: Path = DEFAULT_SCENARIO
    trials: int = 3
    seed: int = 0
    policy: Path | None = None
    learn: bool = False
    lockstep: bool = True
    rtf: float = 20.0
    record: bool = True
    bag: Path | None = None
    condition: str = "social"
    train_trials: int = 10000
    control_period: float = 0.25
    physics_dt: float = 0.05
    executor: str = "events"               # rclpy executor of world_sim and the robots (nodes/spin.py)
    robots_per_process: int = 1            # robot nodes sharing one process (one context, one DDS participant)
    pose_source: str = "team_poses"        # what the robots read poses from (nodes/robot.py POSE_SOURCES)
    step_timeout: float = 5.0
    trial_timeout: float = 3600.0
    domain_id: int | None = None
    run_dir: Path | None = None
    progress: bool = True


@dataclass
class TeamResult:
    """What run_team measured."""

    trials: list[dict] = field(default_factory=list)
    predictions: list[float] = field(default_factory=list)
    robots: dict[int, dict] = field(default_factory=dict)
    faults: list[dict] = field(default_factory=list)
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    startup_seconds: float = 0.0       # wall s from spawning the team's processes to the world's first step
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    domain_id: int = 0
    run_dir: Path = Path()
    policy_path: Path = Path()
    trained: bool = False
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second of the world's stepping."""
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def all_completed(self) -> bool:
        """Every requested trial completed."""
        return bool(self.trials) and all(t["completed"] for t in self.trials) and not self.problems


# -- validation and policy -------------------------------------------------------------------
def validate(options: TeamOptions) -> Scenario:
    """Check every input before anything starts; InputError names the file or option and the field."""
    scenario = load_scenario(options.scenario)
    checks = (("--trials", options.trials >= 1, "must be >= 1"),
              ("--rtf", math.isfinite(options.rtf) and options.rtf > 0, "must be a positive number"),
              ("--train-trials", options.train_trials >= 1, "must be >= 1"),
              ("--control-period", math.isfinite(options.control_period) and options.control_period > 0,
               "must be positive"),
              ("--physics-dt", math.isfinite(options.physics_dt) and 0 < options.physics_dt <= options.control_period,
               "must be positive and at most the control period"),
              ("--step-timeout", math.isfinite(options.step_timeout) and options.step_timeout > 0, "must be positive"),
              ("--condition", options.condition in CONDITIONS, "must be social or non_social"),
              ("--executor", options.executor in EXECUTORS, f"must be one of {', '.join(EXECUTORS)}"),
              ("--robots-per-process", options.robots_per_process >= 1, "must be >= 1"),
              ("--pose-source", options.pose_source in ("team_poses", "pose_topics"),
               "must be team_poses or pose_topics"),
              ("--domain-id", options.domain_id is None or 0 <= options.domain_id <= 101, "must be in 0..101"))
    for name, ok, problem in checks:
        if not ok:
            raise InputError("command line", name, problem)
    if options.record and options.bag is not None and Path(options.bag).exists():
        # The recorder would refuse it only after the team started; say so before anything runs.
        raise InputError("command line", "--bag", f"{options.bag} already exists (a bag is never overwritten)")
    if options.policy is not None:
        load_policy(options.policy, scenario_name=scenario.name, encoding=state_encoding(scenario))
    return scenario


def policy_cache_path(scenario: Scenario, options: TeamOptions) -> Path:
    """Where the trained policy of (scenario, seed, condition, training length) is cached."""
    return POLICY_CACHE / f"{scenario.name}_seed{options.seed}_{options.condition}_{options.train_trials}.npz"


def ensure_policy(scenario: Scenario, options: TeamOptions, say=print) -> tuple[Path, bool]:
    """The policy file to run: the given one, the cached one, or one trained now (and cached)."""
    if options.policy is not None:
        return Path(options.policy), False
    path = policy_cache_path(scenario, options)
    if path.is_file():
        try:
            load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario))
            return path, False
        except InputError:
            say(f"cached policy {path} is unreadable; training a new one")
    say(f"no policy given: training one with the fast trainer ({options.train_trials} trials on the "
        f"experiment's placement, seed {options.seed}); cached at {path}")
    train_policy(scenario, CONDITIONS[options.condition](), options.seed, options.train_trials, path)
    return path, True


def train_policy(scenario: Scenario, condition: Condition, seed: int, trials: int, path: Path) -> Path:
    """Train the tables of experiment ``seed`` (its placement, its generator) with the fast trainer and
    save them to ``path`` atomically."""
    result = run_experiment(scenario, condition, experiment_placement(scenario, seed), trials,
                            np.random.default_rng(seed))
    save_policy(path, tables_from_result(scenario, condition, result))
    return path


def predict_completion(scenario: Scenario, condition: Condition, placement: np.ndarray, tables: PolicyTables,
                       trial_index: int, learn: bool, seed: int, samples: int = 16) -> float:
    """The abstract simulator's expected completion time for a trial on ``placement`` with these tables.

    The robots' settings are mirrored: exploration off unless learning, the Boltzmann temperature of
    the trial, and no table change within the trial unless learning (alpha = 0). The mean over
    ``samples`` simulated trials (generators seeded (seed, k)), since role draws make single trials vary.
    """
    return float(np.mean([
        completion_time_on_tables(scenario, condition, placement, tables.in_order(r.id for r in scenario.robots),
                                  trial_index, np.random.default_rng([seed, k]), learn=learn)
        for k in range(samples)]))


def recorded_topics(scenario: Scenario) -> list[str]:
    """What the bag keeps: every topic of the team except the lockstep handshake (/world/tick and
    /robot_N/step_ack say nothing about the trial and would be a third of the messages)."""
    topics = ["/clock", "/world/entities", "/world/trial", "/world/markers"]
    for robot in scenario.robots:
        topics += [f"/robot_{robot.id}/{name}" for name in ("pose", "cmd_vel", "gripper", "role", "action")]
    return topics


# -- parameter files -------------------------------------------------------------------------
def robot_parameters(scenario: Scenario, scenario_path: Path, robot_id: int, options: TeamOptions, policy: Path,
                     run_dir: Path) -> dict:
    """The robot node's ros__parameters, derived from the scenario file (no second copy of it)."""
    structure = build_social_structure(scenario)
    spec = scenario.robots[robot_id - 1]
    learning = scenario.learning
    return {
        "robot_id": robot_id, "scenario_file": str(scenario_path.resolve()),
        "type": spec.type, "rank": int(structure.rank[robot_id - 1]), "affiliation": spec.affiliation,
        "alpha": learning.alpha, "gamma": learning.gamma,
        "temperature_initial": learning.temperature.initial, "temperature_final": learning.temperature.final,
        "temperature_decay_trials": learning.temperature.decay_trials,
        "policy_file": str(policy.resolve()), "learn": options.learn,
        "save_policy_file": str(run_dir / f"policy_robot_{robot_id}.npz") if options.learn else "",
        "condition": options.condition, "seed": options.seed, "lockstep": options.lockstep,
        "control_period": options.control_period, "executor": options.executor,
        "pose_source": options.pose_source, "summary_file": str(run_dir / f"robot_{robot_id}.json"),
    }


def world_parameters(scenario_path: Path, options: TeamOptions, run_dir: Path, recorder_topics=()) -> dict:
    """world_sim's ros__parameters; ``recorder_topics``: what the world waits for the recorder to subscribe."""
    return {
        "scenario_file": str(scenario_path.resolve()), "seed": options.seed,
        "trials": options.trials, "lockstep": options.lockstep, "real_time_factor": options.rtf,
        "control_period": options.control_period, "physics_dt": options.physics_dt, "executor": options.executor,
        "step_timeout": options.step_timeout, "trial_timeout": options.trial_timeout,
        "summary_file": str(run_dir / "world.json"), "recorder_topics": ",".join(recorder_topics),
    }


def write_parameter_file(path: Path, parameters: dict) -> None:
    """One ``/**: ros__parameters:`` YAML file."""
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": parameters}}, sort_keys=False), encoding="utf-8")


def team_parameter_document(world: dict, robots: dict[int, dict]) -> dict:
    """One parameter file for the whole team: what every robot shares under ``/**``, then each robot's
    own values under ``/robot_<id>/robot`` and the world's under ``/world_sim`` (later entries win).

    Nodes ignore ``/**`` values they do not declare, so the robots' shared values do not reach world_sim.
    """
    shared = {k: v for k, v in next(iter(robots.values())).items() if all(r.get(k) == v for r in robots.values())}
    document = {"/**": {"ros__parameters": shared}}
    for robot_id, parameters in robots.items():
        document[f"/robot_{robot_id}/robot"] = {
            "ros__parameters": {k: v for k, v in parameters.items() if k not in shared}}
    document["/world_sim"] = {"ros__parameters": world}
    return document


# -- processes -------------------------------------------------------------------------------
def claim_domain(requested: int | None):
    """A ROS_DOMAIN_ID no other run_team on this machine holds, and the lock that holds it."""
    candidates = [requested] if requested is not None else list(DOMAIN_RANGE)
    if requested is None:
        start = os.getpid() % len(candidates)
        candidates = candidates[start:] + candidates[:start]
    for domain in candidates:
        handle = open(LOCK_DIR / f"social_foraging_domain_{domain}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, handle
        except OSError:
            handle.close()
    raise InputError("command line", "--domain-id", "no free ROS domain id (another run holds it)")


class ProcessGroup:
    """Children in one process group of their own, so one signal reaches all and Ctrl-C reaches none."""

    def __init__(self, env: dict, log_dir: Path, launcher: "Launcher | None" = None) -> None:
        self.env = env
        self.log_dir = log_dir
        self.launcher = launcher
        self.children: dict[str, subprocess.Popen] = {}
        self.pgid: int | None = None
        self.logs = []
        self.signalled: set[str] = set()       # children still running when run_team first signalled them
        # The reaper comes first, so no child ever runs without it. Only run_team holds the pipe's
        # write end (pipes are not inherited by the children), so its death alone closes the pipe.
        read_end, write_end = os.pipe()
        self.reaper = subprocess.Popen([sys.executable, "-S", str(REAPER), str(REAPER_GRACE)], stdin=read_end,
                                       stdout=subprocess.DEVNULL, start_new_session=True)
        os.close(read_end)
        self._reaper_pipe = os.fdopen(write_end, "w", buffering=1)

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        """Start a child with stdout/stderr to ``<log_dir>/<name>.log``."""
        log = open(self.log_dir / f"{name}.log", "w", encoding="utf-8")
        self.logs.append(log)
        if self.launcher is not None:
            argv = self.launcher.command(name, argv)
        child = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 process_group=0 if self.pgid is None else self.pgid, preexec_fn=_end_with_parent)
        if self.pgid is None:
            self.pgid = child.pid
            self._reaper_pipe.write(f"group {self.pgid}\n")
        self.children[name] = child
        return child

    def signal(self, names, sig: int) -> None:
        """Send ``sig`` to the named children that still run."""
        for name in names:
            child = self.children[name]
            if child.poll() is None:
                self.signalled.add(name)
                try:
                    child.send_signal(sig)
                except ProcessLookupError:
                    pass

    def stop(self, names, grace: float = SHUTDOWN_GRACE) -> None:
        """SIGINT the named children, SIGTERM after ``grace`` s, SIGKILL 1 s later."""
        names = list(names)
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 1.0), (signal.SIGKILL, 1.0)):
            self.signal(names, sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(self.children[n].poll() is None for n in names):
                time.sleep(0.05)
            if all(self.children[n].poll() is not None for n in names):
                return

    def stop_all(self) -> None:
        """Stop every child, then make sure nothing of the group is left."""
        self.stop(self.children)
        if self.pgid is not None:
            try:
                os.killpg(self.pgid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for log in self.logs:
            log.close()
        self.release_reaper()

    def release_reaper(self) -> None:
        """Tell the reaper the children are stopped (it exits without a signal) and wait for it."""
        if self._reaper_pipe.closed:
            return
        try:
            self._reaper_pipe.write("done\n")
            self._reaper_pipe.close()
        except OSError:
            pass                  # the reaper is gone already
        try:
            self.reaper.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.reaper.kill()

    def codes(self) -> dict[str, int | None]:
        """Exit code of every child (None while running)."""
        return {name: child.poll() for name, child in self.children.items()}


def _end_with_parent() -> None:
    """In the child before exec: get SIGTERM when run_team dies, even by SIGKILL (Linux prctl)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass                      # not Linux: run_team's own shutdown still stops the children


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def remove_stale_shm_segments(directory: Path = SHM_DIR, min_age: float = 60.0) -> int:
    """Delete Fast DDS data segments (``fastrtps_<16 hex>``) left by dead processes; return how many.

    A live writer holds an exclusive flock on its segment's ``<segment>_el`` file, so a lock that
    can be taken means the owner is gone (a SIGKILLed run leaves such pairs behind). Files
    younger than ``min_age`` seconds are skipped: a segment being created may not be locked yet.
    """
    removed = 0
    now = time.time()
    for lock_path in directory.glob("fastrtps_*_el"):
        segment = lock_path.with_name(lock_path.name[:-len("_el")])
        if not DATA_SEGMENT.fullmatch(segment.name):
            continue            # port segments (fastrtps_port<N>) are shared and reclaimed by Fast DDS itself
        try:
            if now - lock_path.stat().st_mtime < min_age:
                continue
            with open(lock_path, "rb") as handle:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                segment.unlink(missing_ok=True)
                lock_path.unlink()
            removed += 1
        except OSError:
            continue            # held by a live process, or removed by someone else meanwhile
    return removed


def _child_env(domain: int, launcher: "Launcher | None" = None) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    if launcher is not None:
        env.update(launcher.env)
    src = str(REPO / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


# -- the run ---------------------------------------------------------------------------------
@dataclass
class TeamPlan:
    """What a run starts from: the checked scenario, its placement and policy, and the team's parameter file."""

    scenario: Scenario
    placement: np.ndarray
    policy_path: Path
    trained: bool
    policy: PolicyTables
    run_dir: Path
    stamp: str
    record: bool
    team_params: Path


def prepare_team(options: TeamOptions, say=print) -> TeamPlan:
    """Validate, train (or reuse) the policy, and write the run directory's ``team_params.yaml``: the one
    parameter file every node of the team starts from, on this host or any other."""
    scenario = validate(options)
    placement = experiment_placement(scenario, options.seed)
    policy_path, trained = ensure_policy(scenario, options, say)
    policy = load_policy(policy_path, scenario_name=scenario.name, encoding=state_encoding(scenario))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = Path(options.run_dir) if options.run_dir else RUNS_DIR / f"{scenario.name}_seed{options.seed}_{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)
    scenario_path = Path(options.scenario)
    record = options.record and importlib.util.find_spec("social_foraging.nodes.recorder") is not None
    team_params = run_dir / "team_params.yaml"
    team_params.write_text(yaml.safe_dump(team_parameter_document(
        world_parameters(scenario_path, options, run_dir, recorded_topics(scenario) if record else ()),
        {r.id: robot_parameters(scenario, scenario_path, r.id, options, policy_path, run_dir)
         for r in scenario.robots}), sort_keys=False), encoding="utf-8")
    return TeamPlan(scenario, placement, policy_path, trained, policy, run_dir, stamp, record, team_params)


class Launcher(Protocol):
    """Where the team's processes run when not all on this host's network (``hosts.SimulatedHosts``)."""

    env: dict[str, str]
    """Environment every child gets on top of run_team's (discovery beyond localhost, transports)."""

    def command(self, name: str, argv: list[str]) -> list[str]:
        """The command that runs ``argv`` of the process ``name`` (world_sim, recorder, robot_N) where it belongs."""


def run_team(options: TeamOptions, say=print, launcher: Launcher | None = None) -> TeamResult:
    """Validate, train if needed, run the team's processes, collect what they report.

    ``launcher`` places each process (default: all on this host, discovery limited to it)."""
    plan = prepare_team(options, say)
    scenario, placement, policy, run_dir, team_params = (plan.scenario, plan.placement, plan.policy, plan.run_dir,
                                                         plan.team_params)
    stamp, record, scenario_path = plan.stamp, plan.record, Path(options.scenario)
    domain, domain_lock = claim_domain(options.domain_id)
    result = TeamResult(domain_id=domain, run_dir=run_dir, policy_path=plan.policy_path, trained=plan.trained)
    stale = remove_stale_shm_segments()
    if stale:
        say(f"removed {stale} shared-memory segments of dead DDS processes from {SHM_DIR}")
    group = ProcessGroup(_child_env(domain, launcher), run_dir, launcher)
    python = sys.executable
    interrupted = {"signal": None}

    def on_signal(signum, _frame):
        interrupted["signal"] = signum

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    robot_names = [f"robot_{r.id}" for r in scenario.robots]
    robot_groups = robot_process_groups([r.id for r in scenario.robots], options.robots_per_process)
    spawned_at = time.time()
    bag = Path(options.bag) if options.bag else REPO / "bags" / f"{scenario.name}_seed{options.seed}_{stamp}.mcap"
    try:
        if record:
            bag.parent.mkdir(parents=True, exist_ok=True)
            group.start("recorder", [python, "-m", "social_foraging.nodes.recorder", "--ros-args", "-p",
                                     "use_sim_time:=true", "-p", f"bag_path:={bag}", "-p",
                                     f"scenario_path:={scenario_path.resolve()}", "-p",
                                     f"topics:=[{','.join(recorded_topics(scenario))}]"])
            say(f"recording to {bag}")
        warm_up_kernels(scenario, policy, placement)
        spawned_at = time.time()
        for name, ids in robot_groups.items():
            where = (["--ros-args", "-r", f"__ns:=/robot_{ids[0]}"] if len(ids) == 1
                     else ["--robots", ",".join(map(str, ids)), "--ros-args"])
            group.start(name, [python, "-m", "social_foraging.nodes.robot", *where, "--params-file", str(team_params)])
        world = group.start("world_sim", [python, "-m", "social_foraging.nodes.world_sim", "--ros-args",
                                          "--params-file", str(team_params)])
        (run_dir / "processes.json").write_text(json.dumps(
            {"domain_id": domain, "process_group": group.pgid,
             "pids": {name: child.pid for name, child in group.children.items()}}, indent=1), encoding="utf-8")
        say(f"team of {scenario.n_robots} on ROS_DOMAIN_ID={domain} ({'lockstep' if options.lockstep else f'x{options.rtf:g}'}"
            f"), logs in {run_dir}")
        _wait_for_world(world, group, list(robot_groups), run_dir, options, interrupted, say)
        if interrupted["signal"] is not None:
            result.problems.append(f"interrupted by signal {interrupted['signal']}")
    finally:
        group.stop([n for n in group.children if n != "recorder"])
        if "recorder" in group.children:
            group.stop(["recorder"])
        group.stop_all()
        for s, handler in previous.items():
            signal.signal(s, handler)
        result.exit_codes = group.codes()
        domain_lock.close()
    _record_exit_codes(run_dir, result.exit_codes)
    for name, code in result.exit_codes.items():
        line = crash_description(name, code, run_dir, name in group.signalled)
        if line is None:
            continue
        # A child that crashes while run_team stops it is named, but what the run measured stands.
        (result.notes if name in group.signalled else result.problems).append(line)
    if record and result.exit_codes.get("recorder") not in (0, None):
        result.notes.append(recording_stopped(bag, result.exit_codes["recorder"]))
    _collect(result, scenario, options, placement, policy, run_dir, robot_names)
    started = (_read_json(run_dir / "world.json") or {}).get("stepping_started_at", 0.0)
    result.startup_seconds = max(0.0, started - spawned_at) if started else 0.0
    return result


def robot_process_groups(robot_ids: list[int], per_process: int) -> dict[str, list[int]]:
    """Process name -> the robot ids it runs: ``robot_<id>`` each by default, else runs of ``per_process``."""
    if per_process <= 1:
        return {f"robot_{rid}": [rid] for rid in robot_ids}
    chunks = [robot_ids[k:k + per_process] for k in range(0, len(robot_ids), per_process)]
    return {(f"robots_{c[0]}-{c[-1]}" if len(c) > 1 else f"robot_{c[0]}"): c for c in chunks}


def warm_up_kernels(scenario: Scenario, policy: PolicyTables, placement) -> None:
    """Compile (or load from numba's on-disk cache) the kernels the nodes call, once, here: m robot
    processes starting on a stale cache would each compile them at the same time."""
    from social_foraging.robot.local_team import agents_acting_on, run_local_team
    run_local_team(scenario, placement, agents_acting_on(scenario, policy, 0), 1, max_ticks=40)


def _wait_for_world(world, group: ProcessGroup, robot_names, run_dir: Path, options: TeamOptions, interrupted,
                    say) -> None:
    """Wait for world_sim to finish its trials, with a progress bar; stop early on a signal or a crash."""
    from tqdm import tqdm
    bar = tqdm(total=options.trials, desc="trials", unit="trial", disable=not options.progress, file=sys.stderr)
    done = 0
    reported: set[str] = set()
    while world.poll() is None and interrupted["signal"] is None:
        time.sleep(0.2)
        summary = _read_json(run_dir / "world.json")
        if summary is not None and len(summary["trials"]) > done:
            bar.update(len(summary["trials"]) - done)
            done = len(summary["trials"])
        for name in robot_names:
            code = group.children[name].poll()
            if code is not None and name not in reported:
                reported.add(name)
                say(f"{name} exited with code {code}; the world stops it after its lockstep timeout")
        recorder = group.children.get("recorder")
        if recorder is not None and recorder.poll() is not None and "recorder" not in reported:
            reported.add("recorder")
            say(f"recorder exited with {_exit_description(recorder.returncode)}; the team goes on unrecorded")
    bar.close()


def crash_description(name: str, code: int | None, run_dir: Path, stopped: bool = False) -> str | None:
    """The problem line naming a child's crash and its error; None when it ended normally or was stopped.

    world_sim exits 0 (every trial completed) or 1 (some did not); every node exits ``EXIT_CRASH``
    after an unexpected exception, having written it (trial, sim time, error) to its summary. A
    signal is a crash only when it is the child's own fault (SIGSEGV, SIGABRT, ...); code 130 (SIGINT) is
    a stop too. A robot or the
    recorder ended by another signal was stopped (a fault test, or run_team's own shutdown), while
    world_sim ended by one before its trials were done (not by run_team) is named too. ``stopped``: run_team
    was stopping the child when it ended (the line says so: what it did before stands).
    """
    normal = (0, 1) if name == "world_sim" else (0,)
    if code is None or code in normal:
        return None
    log = run_dir / f"{name}.log"
    summary = _read_json(run_dir / ("world.json" if name == "world_sim" else f"{name}.json")) or {}
    crash = summary.get("crash")
    while_stopped = " while being stopped" if stopped else ""
    if crash:
        return (f"{name} crashed{while_stopped} in trial {crash['trial_index']} at t={crash['sim_time']:.1f} s: "
                f"{crash['error']} (see {log})")
    if (code > 0 and code != EXIT_INTERRUPTED) or -code in CRASH_SIGNALS:
        try:
            errors = ERROR_LINE.findall(log.read_text(encoding="utf-8", errors="replace"))
        except OSError:
            errors = []
        error = f": {errors[-1][0]}" if errors else ""
        return f"{name} crashed{while_stopped} ({_exit_description(code)}){error} (see {log})"
    if name == "world_sim" and not stopped:
        return f"world_sim exited with {_exit_description(code)} (see {log})"
    return None


def _record_exit_codes(run_dir: Path, codes: dict[str, int | None]) -> None:
    """Add every child's real exit status to processes.json (what the summaries of a killed child lack)."""
    path = run_dir / "processes.json"
    info = _read_json(path)
    if info is not None:
        info["exit_codes"] = codes
        path.write_text(json.dumps(info, indent=1), encoding="utf-8")


def _exit_description(code: int) -> str:
    """``code 3``, or ``code -9 (SIGKILL)`` for a child ended by a signal."""
    if code < 0:
        try:
            return f"code {code} ({signal.Signals(-code).name})"
        except ValueError:
            pass
    return f"code {code}"


def recording_stopped(bag: Path, code: int) -> str:
    """The line saying where a recording ended early: the sim time of the last message the bag holds."""
    from social_foraging.bag.reader import read_bag
    try:
        contents = read_bag(bag)
    except InputError as exc:
        return f"recording stopped: recorder exited with {_exit_description(code)}; the bag is unreadable: {exc}"
    last = max((m.log_time_ns for m in contents.messages), default=0) / 1e9
    return (f"recording stopped at t={last:.1f} s (sim time of the last complete chunk of {bag}): "
            f"recorder exited with {_exit_description(code)}")


def _collect(result: TeamResult, scenario: Scenario, options: TeamOptions, placement, policy: PolicyTables,
             run_dir: Path, robot_names) -> None:
    world = _read_json(run_dir / "world.json") or {"trials": [], "faults": [], "sim_seconds": 0, "wall_seconds": 0}
    result.trials = world["trials"]
    result.faults = world["faults"]
    result.sim_seconds = world["sim_seconds"]
    result.wall_seconds = world["wall_seconds"]
    for name in robot_names:
        data = _read_json(run_dir / f"{name}.json")
        if data is not None:
            result.robots[int(data["robot_id"])] = data
    offset = policy.next_trial_index
    condition = CONDITIONS[options.condition]()
    result.predictions = [predict_completion(scenario, condition, placement, policy, offset + t["trial_index"],
                                             options.learn, options.seed) for t in result.trials]
    if len(result.trials) < options.trials and not result.problems:
        result.problems.append(f"only {len(result.trials)} of {options.trials} trials ran")
    if options.learn:
        _merge_learned(result, scenario, policy, run_dir)


def _merge_learned(result: TeamResult, scenario: Scenario, policy: PolicyTables, run_dir: Path) -> None:
    """Join the robots' saved tables into one team policy next to the one the run started from."""
    tables, next_trial = dict(policy.tables), policy.next_trial_index
    for robot_id in policy.robot_ids:
        path = run_dir / f"policy_robot_{robot_id}.npz"
        if path.is_file():
            own = load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario),
                              robot_ids=[robot_id])
            tables[robot_id] = own.robot(robot_id)
            next_trial = max(next_trial, own.next_trial_index)
    learned = replace(policy, tables=tables, next_trial_index=next_trial)
    target = run_dir / "policy_learned.npz"
    save_policy(target, learned)
    result.policy_path = target


def format_report(result: TeamResult, scenario: Scenario) -> str:
    """The per-trial table, the faults, and the last line ``real-time factor: <x>``."""
    lines = []
    header = (f"{'trial':>5} {'done':>4} {'physical s':>10} {'abstract s':>10} {'gap':>6}  "
              f"{'roles per robot (picker P / sweeper S)':<44} {'conflicts avoided':>17} {'aborted':>7} "
              f"{'distance m':>10}")
    lines.append(header)
    for trial, predicted in zip(result.trials, result.predictions):
        k = str(trial["trial_index"])
        roles, avoided, aborted = [], 0, 0
        for robot in scenario.robots:
            tally = result.robots.get(robot.id, {}).get("trials", {}).get(k)
            if tally is None:
                roles.append(f"{robot.id}:-")
                continue
            p = tally["roles"].count("picker")
            s = tally["roles"].count("sweeper")
            roles.append(f"{robot.id}:" + (f"P{p}" if p else "") + (f"S{s}" if s else ""))
            avoided += tally["filtered_choices"] + tally["aborted_by_higher_rank"]
            aborted += tally["aborted"]
        physical = trial["completion_time"]
        gap = (physical - predicted) / predicted * 100.0 if predicted > 0 else float("nan")
        distance = sum(trial["distance"].values())
        lines.append(f"{trial['trial_index']:>5} {'yes' if trial['completed'] else 'NO':>4} {physical:>10.1f} "
                     f"{predicted:>10.1f} {gap:>+5.0f}%  {' '.join(roles):<44} {avoided:>17} {aborted:>7} "
                     f"{distance:>10.1f}")
    for fault in result.faults:
        lines.append(f"robot {fault['robot_id']} lost at t={fault['sim_time']:.1f} s in trial {fault['trial_index']}: "
                     f"{fault['reason']} (dropped {fault['dropped']})")
    lines.extend(result.notes)
    for problem in result.problems:
        lines.append(f"problem: {problem}")
    if result.startup_seconds:
        lines.append(f"start-up: {result.startup_seconds:.1f} s from spawning the team to its first step")
    lines.append(f"real-time factor: {result.real_time_factor:.1f}")
    return "\n".join(lines)
