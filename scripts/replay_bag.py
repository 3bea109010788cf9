#!/usr/bin/env python3
"""Republish a recorded bag with its original timing: ``social-foraging bag replay`` (see ``--help``)."""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.bag_replay:main", bound_stop=True)
