"""``social-foraging scenarios``: the shipped scenarios, by name, with their teams."""

from __future__ import annotations

import argparse

DESCRIPTION = """List the scenarios shipped with the package: the names that --scenario takes.

Each line gives the name, the team (robots by type) and the entities; --path prints the file of one,
to copy and edit."""
EXAMPLE = "social-foraging scenarios --path scenario_2"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--path NAME."""
    parser.add_argument("--path", metavar="NAME", help="print the file of this scenario instead")


def run(args: argparse.Namespace) -> int:
    """Print the list, or one scenario's path."""
    from collections import Counter

    from social_foraging.resources import scenario_names, shipped_scenario
    from social_foraging.scenario_file import load_scenario
    if args.path:
        print(shipped_scenario(args.path))
        return 0
    for name in scenario_names():
        scenario = load_scenario(shipped_scenario(name))
        team = ", ".join(f"{n} {kind}" for kind, n in sorted(Counter(r.type for r in scenario.robots).items()))
        print(f"{name:<12} {scenario.n_robots:>3} robots ({team}), {scenario.entities.count} entities")
    return 0
