#!/usr/bin/env python3
"""Run the team across simulated hosts (needs root): ``social-foraging hosts`` (see ``--help``)."""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.hosts:main", bound_stop=True, plain_refcounts=True)
