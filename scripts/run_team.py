#!/usr/bin/env python3
"""Run the decentralized foraging team on ROS 2 (world_sim + one process per robot + recorder).

    python scripts/run_team.py [--scenario FILE] [--trials N] [--seed S] [--policy FILE] [--learn]
                               [--lockstep | --rtf X] [--no-record] [--bag PATH]
    python scripts/run_team.py --params-only --run-dir DIR [options]   # DIR/team_params.yaml, nothing started

Prints one row per trial (physical and abstract-simulator completion time, roles chosen per robot,
conflicts avoided, aborted actions, distance travelled) and last ``real-time factor: <x>``.
Exit code 0 only when every trial completed; 2 for bad input (before any node starts).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.core.refcounts import use_plain_refcounts  # noqa: E402
from social_foraging.errors import run_cli  # noqa: E402
from social_foraging.scenario_file import load_scenario  # noqa: E402
from social_foraging.team_cli import add_team_arguments, team_options  # noqa: E402
from social_foraging.team_run import format_report, prepare_team, run_team  # noqa: E402


def main() -> int:
    """Parse the command line, run the team, print the table."""
    use_plain_refcounts()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_team_arguments(parser)
    parser.add_argument("--params-only", action="store_true",
                        help="write the run directory's team_params.yaml (training the policy if needed) and "
                             "start nothing: every node of a team on several hosts starts from it")
    args = parser.parse_args()
    options = team_options(args)
    if args.params_only:
        print(f"wrote {prepare_team(options).team_params}")
        return 0
    result = run_team(options)
    print(format_report(result, load_scenario(options.scenario)))
    if options.learn:
        print(f"learned tables saved to {result.policy_path}")
    return 0 if result.all_completed else 1


if __name__ == "__main__":
    run_cli(main)
