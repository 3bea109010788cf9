#!/usr/bin/env python3
"""Repair a bag cut short into a valid MCAP copy: ``social-foraging bag repair`` (see ``--help``)."""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.bag_repair:main")
