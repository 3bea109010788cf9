"""The ``social-foraging`` command line: one subcommand per job.

Each subcommand is a module here with ``DESCRIPTION`` (what the job does), ``EXAMPLE`` (one command
line), ``add_arguments(parser)`` and ``run(args) -> int``. ``scripts/*.py`` are thin wrappers of the
same modules (``main(argv)``), so ``python scripts/run_team.py`` and ``social-foraging team`` are one
program. A module is imported only when its subcommand runs: ``social-foraging --help`` imports no
numba, ROS or plotting library.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from social_foraging.errors import InputError, run_cli

# subcommand -> module of this package (or a group of them: ``bag analyze`` ...)
COMMANDS = {
    "team": "team",
    "hosts": "hosts",
    "study": "study",
    "scenarios": "scenarios",
    "soak": "soak",
}
GROUPS = {
    "bag": ("recorded trials (MCAP bags): analyse, replay, repair",
            {"analyze": "bag_analyze", "replay": "bag_replay", "repair": "bag_repair"}),
}


class OneLineParser(argparse.ArgumentParser):
    """A parser whose usage errors are bad input like any other: one line, exit code 2."""

    def error(self, message: str):
        raise InputError("command line", "", f"{message} (see {self.prog} --help)")


def _command(module: str):
    return importlib.import_module(f"social_foraging.cli.{module}")


def _describe(module) -> dict:
    return {"help": module.DESCRIPTION.split("\n")[0], "description": module.DESCRIPTION,
            "epilog": f"example:\n  {module.EXAMPLE}", "formatter_class": argparse.RawDescriptionHelpFormatter}


def run_command(module_name: str, prog: str, argv: list[str] | None = None) -> int:
    """Parse ``argv`` with one subcommand's options alone and run it (what a ``scripts/`` wrapper does)."""
    module = sys.modules[module_name]
    spec = _describe(module)
    spec.pop("help")
    parser = OneLineParser(prog=prog, **spec)
    module.add_arguments(parser)
    return module.run(parser.parse_args(argv))


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="social-foraging", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Socially augmented hierarchical Q-learning for decentralized multi-robot foraging "
                    "(Sun, Ray, Kralik, Shi), on ROS 2 Jazzy.",
        epilog="example:\n  social-foraging team --scenario scenario_2 --trials 3\n\n"
               "'social-foraging <command> --help' says what a command does, with an example.")
    commands = parser.add_subparsers(dest="command", metavar="command", required=True)
    _add_commands(commands, COMMANDS)
    for group, (help_text, members) in GROUPS.items():
        group_parser = commands.add_parser(group, help=help_text, description=help_text,
                                           epilog=f"example:\n  social-foraging {group} analyze bags/run.mcap",
                                           formatter_class=argparse.RawDescriptionHelpFormatter)
        _add_commands(group_parser.add_subparsers(dest="subcommand", metavar="subcommand", required=True), members)
    return parser


def _add_commands(subparsers, members: dict[str, str]) -> None:
    """One subparser per subcommand module, with its options and its ``run``."""
    for name, module_name in members.items():
        module = _command(module_name)
        sub = subparsers.add_parser(name, **_describe(module))
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)


def main(argv: list[str] | None = None) -> int:
    """``social-foraging <command> [options]``."""
    args = _parser().parse_args(argv)
    return args.run(args)


def entry_point() -> None:
    """The console script: bad input is one line and exit code 2; Ctrl-C ends it within 5 s."""
    run_cli(lambda: main(sys.argv[1:]), bound_stop=True, plain_refcounts=True)
