"""What a team run measured, and how it is reported: the per-trial table beside the abstract
simulator's prediction for the same placement and policy, the faults, and which child crashed and why."""

from __future__ import annotations

import json
import math
import re
import signal
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.condition import CONDITIONS, Condition
from social_foraging.core.policy_table import PolicyTables, load_policy, save_policy
from social_foraging.core.scenario import Scenario
from social_foraging.core.trainer import completion_time_on_tables
from social_foraging.errors import EXIT_INTERRUPTED, InputError
from social_foraging.team.options import TeamOptions

# Signals that mean a child crashed (a fault of its own), not that it was stopped.
CRASH_SIGNALS = (signal.SIGSEGV, signal.SIGABRT, signal.SIGBUS, signal.SIGFPE, signal.SIGILL)
ERROR_LINE = re.compile(r"^([A-Za-z_][\w.]*(Error|Exception|Interrupt|Violation)\b.*)$", re.MULTILINE)


@dataclass
class TeamResult:
    """What run_team measured."""

    scenario: Scenario | None = None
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


def read_json(path: Path) -> dict | None:
    """A child's JSON summary, or None while it is missing or half written."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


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
    summary = read_json(run_dir / ("world.json" if name == "world_sim" else f"{name}.json")) or {}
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
        return f"{name} crashed{while_stopped} ({exit_description(code)}){error} (see {log})"
    if name == "world_sim" and not stopped:
        return f"world_sim exited with {exit_description(code)} (see {log})"
    return None


def exit_description(code: int) -> str:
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
        return f"recording stopped: recorder exited with {exit_description(code)}; the bag is unreadable: {exc}"
    last = max((m.log_time_ns for m in contents.messages), default=0) / 1e9
    return (f"recording stopped at t={last:.1f} s (sim time of the last complete chunk of {bag}): "
            f"recorder exited with {exit_description(code)}")


def collect(result: TeamResult, scenario: Scenario, options: TeamOptions, placement, policy: PolicyTables,
             run_dir: Path, robot_names, predict: bool = True) -> None:
    """Read the children's summaries into ``result``; ``predict``: add the abstract simulator's
    prediction of each trial (seconds of simulation: left out after Ctrl-C, which must end the run
    within 5 s)."""
    world = read_json(run_dir / "world.json") or {"trials": [], "faults": [], "sim_seconds": 0, "wall_seconds": 0}
    result.trials = world["trials"]
    result.faults = world["faults"]
    result.sim_seconds = world["sim_seconds"]
    result.wall_seconds = world["wall_seconds"]
    for name in robot_names:
        data = read_json(run_dir / f"{name}.json")
        if data is not None:
            result.robots[int(data["robot_id"])] = data
    offset = policy.next_trial_index
    condition = CONDITIONS[options.condition]()
    result.predictions = [predict_completion(scenario, condition, placement, policy, offset + t["trial_index"],
                                             options.learn, options.seed) if predict else math.nan
                          for t in result.trials]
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
