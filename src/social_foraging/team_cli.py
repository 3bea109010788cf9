"""The command line of a team run, shared by ``scripts/run_team.py`` and ``scripts/run_hosts.py``."""

from __future__ import annotations

import argparse
from pathlib import Path

from social_foraging.nodes.team_setup import EXECUTORS
from social_foraging.team_run import DEFAULT_SCENARIO, TeamOptions


def add_team_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of a team run (scenario, trials, seed, policy, stepping, recording, processes)."""
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario YAML (default: scenario 2)")
    parser.add_argument("--trials", type=int, default=3, help="trials to run (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed: placement and robots' generators")
    parser.add_argument("--policy", type=Path, help="Q tables (.npz from the trainer); default: train or reuse cache")
    parser.add_argument("--learn", action="store_true", help="keep learning online and save the tables at the end")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true", default=True, help="lockstep stepping (default)")
    mode.add_argument("--rtf", type=float, help="free-running at this real-time factor instead of lockstep")
    parser.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--bag", type=Path, help="bag file to record to (default bags/<scenario>_seed<S>_<time>.mcap)")
    parser.add_argument("--condition", choices=("social", "non_social"), default="social",
                        help="learning condition of the robots (default social)")
    parser.add_argument("--train-trials", type=int, default=10000, help="trials of the fast trainer when training")
    parser.add_argument("--control-period", type=float, default=0.25,
                        help="sim s per control tick (default 0.25; longer = faster runs, coarser control)")
    parser.add_argument("--step-timeout", type=float, default=5.0,
                        help="wall s a robot may take to answer a lockstep tick before it is stopped")
    parser.add_argument("--executor", choices=EXECUTORS, default="events",
                        help="rclpy executor of world_sim and the robots; events (experimental upstream) is faster")
    parser.add_argument("--robots-per-process", type=int, default=1,
                        help="robot nodes per process, sharing one DDS participant (default 1: a process each)")
    parser.add_argument("--pose-source", choices=("team_poses", "pose_topics"), default="team_poses",
                        help="robots read poses from /world/team_poses (default: one message per tick) or from "
                             "every /robot_<j>/pose")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID to use (default: a free one in 40..99)")
    parser.add_argument("--run-dir", type=Path, help="directory for parameter files, logs and summaries")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def team_options(args: argparse.Namespace) -> TeamOptions:
    """TeamOptions from parsed ``add_team_arguments`` options."""
    return TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, policy=args.policy,
                       learn=args.learn, lockstep=args.rtf is None, rtf=args.rtf if args.rtf is not None else 20.0,
                       record=not args.no_record, bag=args.bag, condition=args.condition,
                       train_trials=args.train_trials, control_period=args.control_period,
                       step_timeout=args.step_timeout, executor=args.executor, domain_id=args.domain_id,
                       robots_per_process=args.robots_per_process, pose_source=args.pose_source,
                       run_dir=args.run_dir, progress=not args.no_progress)
