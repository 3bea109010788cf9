#!/usr/bin/env python3
"""Analyse a recorded team run, trial by trial: ``social-foraging bag analyze`` (see ``--help``)."""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.bag_analyze:main")
