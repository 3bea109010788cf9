"""What a team run does: its options, the command line that fills them (run_team and run_hosts share it), and their
check."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

from social_foraging.core.condition import CONDITIONS
from social_foraging.core.scenario import Scenario
from social_foraging.errors import InputError
from social_foraging.nodes.executors import EXECUTORS
from social_foraging.resources import results_dir, scenario_path
from social_foraging.scenario_file import load_scenario
from social_foraging.view.port import DEFAULT_PORT as DEFAULT_VIEW_PORT
from social_foraging.view.port import check_port, check_view_installed

DEFAULT_SCENARIO = "scenario_2"
POSE_SOURCES = ("team_poses", "pose_topics")


@dataclass
class TeamOptions:
    """What a team run does (the command line of scripts/run_team.py)."""

    scenario: str | Path = DEFAULT_SCENARIO       # a shipped scenario's name or a file
    trials: int = 3
    seed: int = 0
    policy: Path | None = None
    force_policy: bool = False             # run --policy even when trained on other scenario content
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
    robots_per_process: int = 0            # robot nodes sharing one process (one DDS participant); 0 = by team size
    pose_source: str = "team_poses"        # what the robots read poses from (nodes/robot.py POSE_SOURCES)
    step_timeout: float = 5.0
    world_silence_timeout: float = 60.0    # wall s without a tick before a robot exits by itself (0 = never)
    trial_timeout: float = 3600.0
    domain_id: int | None = None
    results: Path | None = None                   # policy cache and run directories (default ./results)
    run_dir: Path | None = None
    progress: bool = True
    view: int | None = None                        # port of the live Foxglove view (None = no view)

    def scenario_file(self) -> Path:
        """The scenario's file: a shipped one by name, or the path given."""
        return scenario_path(self.scenario)

    def results_root(self) -> Path:
        """Where the policy cache and the run directories go."""
        return Path(self.results) if self.results is not None else results_dir()


def add_team_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of a team run (scenario, trials, seed, policy, stepping, recording, processes)."""
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO,
                        help="a shipped scenario's name (scenario_1, team_20, ...) or a scenario YAML file "
                             "(default: scenario_2)")
    parser.add_argument("--trials", type=int, default=3, help="trials to run (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed: placement and robots' generators")
    parser.add_argument("--policy", type=Path, help="Q tables (.npz from the trainer); default: train or reuse cache")
    parser.add_argument("--force-policy", action="store_true",
                        help="run --policy even when it was trained on other content of the scenario")
    parser.add_argument("--learn", action="store_true", help="keep learning online and save the tables at the end")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true", default=True, help="lockstep stepping (default)")
    mode.add_argument("--rtf", type=float, help="free-running at this real-time factor instead of lockstep")
    parser.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--bag", type=Path, help="bag file to record to (default bags/<scenario>_seed<S>_<time>.mcap)")
    parser.add_argument("--condition", choices=tuple(CONDITIONS), default="social",
                        help="learning condition of the robots (default social)")
    parser.add_argument("--train-trials", type=int, default=10000, help="trials of the fast trainer when training")
    parser.add_argument("--control-period", type=float, default=0.25,
                        help="sim s per control tick (default 0.25; longer = faster runs, coarser control)")
    parser.add_argument("--step-timeout", type=float, default=5.0,
                        help="wall s a robot may take to answer a lockstep tick before it is stopped")
    parser.add_argument("--world-silence-timeout", type=float, default=60.0,
                        help="wall s without a tick from the world, once heard, before a robot exits by itself "
                             "(robots on other hosts end with a world that died; 0 = never; default 60)")
    parser.add_argument("--executor", choices=EXECUTORS, default="events",
                        help="rclpy executor of world_sim and the robots; events (experimental upstream) is faster")
    parser.add_argument("--robots-per-process", type=int, default=0,
                        help="robot nodes per process, sharing one DDS participant (default 0: chosen by team "
                             "size, a process each up to 5 robots, else one process per core)")
    parser.add_argument("--pose-source", choices=POSE_SOURCES, default="team_poses",
                        help="robots read poses from the tick's snapshot (default: one message per tick) or from "
                             "every /robot_<j>/pose")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID to use (default: a free one in 40..99)")
    parser.add_argument("--results", type=Path,
                        help="directory of the policy cache and the run directories (default ./results)")
    parser.add_argument("--run-dir", type=Path, help="directory for parameter files, logs and summaries")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--view", type=int, nargs="?", const=DEFAULT_VIEW_PORT, metavar="PORT",
                        help="serve the team live to Foxglove on ws://localhost:PORT (default port "
                             f"{DEFAULT_VIEW_PORT}; needs the 'view' extra)")


def team_options(args: argparse.Namespace) -> TeamOptions:
    """TeamOptions from parsed ``add_team_arguments`` options."""
    return TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, policy=args.policy,
                       force_policy=args.force_policy, learn=args.learn, lockstep=args.rtf is None,
                       rtf=args.rtf if args.rtf is not None else 20.0,
                       record=not args.no_record, bag=args.bag, condition=args.condition,
                       train_trials=args.train_trials, control_period=args.control_period,
                       step_timeout=args.step_timeout, world_silence_timeout=args.world_silence_timeout,
                       executor=args.executor, domain_id=args.domain_id,
                       robots_per_process=args.robots_per_process, pose_source=args.pose_source,
                       results=args.results, run_dir=args.run_dir, progress=not args.no_progress, view=args.view)


def validate(options: TeamOptions) -> Scenario:
    """Check every input before anything starts, and before numba or ROS loads; InputError names the file or
    option and the field."""
    scenario = load_scenario(options.scenario_file())
    checks = (("--trials", options.trials >= 1, "must be >= 1"),
              ("--rtf", math.isfinite(options.rtf) and options.rtf > 0, "must be a positive number"),
              ("--train-trials", options.train_trials >= 1, "must be >= 1"),
              ("--control-period", math.isfinite(options.control_period) and options.control_period > 0,
               "must be positive"),
              ("--physics-dt", math.isfinite(options.physics_dt) and 0 < options.physics_dt <= options.control_period,
               "must be positive and at most the control period"),
              ("--step-timeout", math.isfinite(options.step_timeout) and options.step_timeout > 0, "must be positive"),
              ("--world-silence-timeout", math.isfinite(options.world_silence_timeout)
               and (options.world_silence_timeout == 0 or options.world_silence_timeout > options.step_timeout),
               "must be 0 (never) or longer than the step timeout"),
              ("--condition", options.condition in CONDITIONS, "must be social or non_social"),
              ("--executor", options.executor in EXECUTORS, f"must be one of {', '.join(EXECUTORS)}"),
              ("--robots-per-process", options.robots_per_process >= 0, "must be >= 0 (0: by team size)"),
              ("--pose-source", options.pose_source in POSE_SOURCES,
               "must be team_poses or pose_topics"),
              ("--domain-id", options.domain_id is None or 0 <= options.domain_id <= 101, "must be in 0..101"))
    for name, ok, problem in checks:
        if not ok:
            raise InputError("command line", name, problem)
    if options.view is not None:
        check_view_installed()
        check_port(options.view)
    if options.record and options.bag is not None and Path(options.bag).exists():
        # The recorder would refuse it only after the team started; say so before anything runs.
        raise InputError("command line", "--bag", f"{options.bag} already exists (a bag is never overwritten)")
    return scenario
