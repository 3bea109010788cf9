"""``social-foraging team`` (``scripts/run_team.py``): the decentralized team on ROS 2."""

from __future__ import annotations

import argparse

DESCRIPTION = """Run the decentralized foraging team on ROS 2: world_sim, a process per robot, and the recorder.

Prints one row per trial (physical and abstract-simulator completion time, roles chosen per robot,
conflicts avoided, aborted actions, distance travelled) and last 'real-time factor: <x>'. Exit code 0
only when every trial completed; 2 for bad input (before any node starts). With --params-only it
writes the run directory's team_params.yaml (training the policy if needed) and starts nothing: the
file every node of the team starts from, with ros2 run / ros2 launch or on several hosts."""
EXAMPLE = "social-foraging team --scenario scenario_2 --trials 3 --bag bags/run.mcap"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The team run's options, and --params-only."""
    from social_foraging.team.options import add_team_arguments
    add_team_arguments(parser)
    parser.add_argument("--params-only", action="store_true",
                        help="write the run directory's team_params.yaml (training the policy if needed) and "
                             "start nothing: every node of a team on several hosts starts from it")


def run(args: argparse.Namespace) -> int:
    """Run the team (or only write its parameter file) and print the table."""
    from social_foraging.team.options import team_options, validate
    options = team_options(args)
    validate(options)      # bad input is named before the team's libraries (numba, ROS) load
    from social_foraging.team.report import format_report
    from social_foraging.team.run import prepare_team, run_team
    if args.params_only:
        print(f"wrote {prepare_team(options).team_params}")
        return 0
    result = run_team(options)
    print(format_report(result, result.scenario))
    if options.learn:
        print(f"learned tables saved to {result.policy_path}")
    return 0 if result.all_completed else 1


def main(argv: list[str] | None = None) -> int:
    """``python scripts/run_team.py [options]``."""
    from social_foraging.cli import run_command
    return run_command(__name__, "run_team.py", argv)
