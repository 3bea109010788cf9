"""``social-foraging soak`` (``scripts/soak.py``): the in-process team over many seeds, every tick checked."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """Soak the physical team: many seeds x trials of the in-process team, every tick checked.

Each experiment (a scenario and a seed: its placement and its tables from the fast trainer, as the
team run trains them, cached in --policy-dir) runs --trials trials of the in-process team (the ROS
lockstep run's twin, without ROS) with the physical invariants checked after every tick. --random N
adds N random valid teams (1-20 robots, 1-80 entities) per scenario and seed. An experiment that
raises (an invariant or any other error) is a failure, named by scenario, seed, trial, tick and
error; its remaining trials are not run. Prints 'soak: ... trials run, ... completed, ... failures'
and a 'failure:' line each; the summary is saved to --out (JSON) after every experiment. Exit code 0
when nothing failed, 1 otherwise, 2 for bad input."""
EXAMPLE = "social-foraging soak --seeds 20 --trials 500 --random 4 --workers 2"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The scenarios, seeds and trials of the soak, its workers and its files."""
    parser.add_argument("--scenarios", default="scenario_1,scenario_2,scenario_3",
                        help="comma-separated scenario names or files (default: the paper's three)")
    parser.add_argument("--seeds", type=int, default=20, help="seeds per scenario (default 20)")
    parser.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--trials", type=int, default=500, help="trials per experiment (default 500)")
    parser.add_argument("--random", type=int, default=0,
                        help="random valid scenarios per scenario and seed (default 0)")
    parser.add_argument("--random-trials", type=int, default=50,
                        help="trials per random-scenario experiment (default 50)")
    parser.add_argument("--train-trials", type=int, default=10000,
                        help="fast-trainer trials per policy (default 10000)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--policy-dir", type=Path, default=None,
                        help="policy cache (default results/policies under the current directory)")
    parser.add_argument("--out", type=Path, default=None,
                        help="summary JSON (default results/soak/soak.json under the current directory)")


def run(args: argparse.Namespace) -> int:
    """Build the jobs, run them with a progress bar, print the summary; 1 when anything failed."""
    from social_foraging.team.soak import run_soak, soak_jobs, summary_text
    from social_foraging.resources import results_dir
    policy_dir = args.policy_dir if args.policy_dir is not None else results_dir() / "policies"
    out = args.out if args.out is not None else results_dir() / "soak" / "soak.json"
    jobs = soak_jobs([s for s in args.scenarios.split(",") if s], args.seeds, args.first_seed, args.trials,
                     args.random, args.random_trials, args.train_trials, policy_dir)
    result = run_soak(jobs, args.workers, out)
    print(summary_text(result, out))
    return 1 if result["failures"] else 0


def main(argv: list[str] | None = None) -> int:
    """``python scripts/soak.py [options]``."""
    from social_foraging.cli import run_command
    return run_command(__name__, "soak.py", argv)
