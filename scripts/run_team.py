#!/usr/bin/env python3
"""Run the decentralized foraging team on ROS 2 (world_sim + one process per robot + recorder).

    python scripts/run_team.py [--scenario FILE] [--trials N] [--seed S] [--policy FILE] [--learn]
                               [--lockstep | --rtf X] [--no-record] [--bag PATH]

Prints one row per trial (physical and abstract-simulator completion time, roles chosen per robot,
conflicts avoided, aborted actions, distance travelled) and last ``real-time factor: <x>``.
Exit code 0 only when every trial completed; 2 for bad input (before any node starts).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.errors import run_cli  # noqa: E402
from social_foraging.nodes.team_setup import EXECUTORS  # noqa: E402
from social_foraging.scenario_file import load_scenario  # noqa: E402
from social_foraging.team_run import DEFAULT_SCENARIO, TeamOptions, format_report, run_team  # noqa: E402


def main() -> int:
    """Parse the command line, run the team, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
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
    args = parser.parse_args()
    options = TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, policy=args.policy,
                          learn=args.learn, lockstep=args.rtf is None, rtf=args.rtf if args.rtf is not None else 20.0,
                          record=not args.no_record, bag=args.bag, condition=args.condition,
                          train_trials=args.train_trials, control_period=args.control_period,
                          step_timeout=args.step_timeout, executor=args.executor, domain_id=args.domain_id,
                          robots_per_process=args.robots_per_process, pose_source=args.pose_source,
                          run_dir=args.run_dir, progress=not args.no_progress)
    result = run_team(options)
    print(format_report(result, load_scenario(options.scenario)))
    if options.learn:
        print(f"learned tables saved to {result.policy_path}")
    return 0 if result.all_completed else 1


if __name__ == "__main__":
    run_cli(main)
