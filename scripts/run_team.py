#!/usr/bin/env python3
"""Run the decentralized foraging team on ROS 2: ``social-foraging team`` (see ``--help``)."""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.team:main", bound_stop=True, plain_refcounts=True)
