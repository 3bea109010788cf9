#!/usr/bin/env python3
"""Run the decentralized foraging team on ROS 2: ``social-foraging team`` (see ``--help``)."""

from social_foraging.cli.team import main
from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli(main)
