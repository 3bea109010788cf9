#!/usr/bin/env python3
"""Soak the physical team, every tick checked: ``social-foraging soak`` (see ``--help``)."""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.soak:main", bound_stop=True, plain_refcounts=True)
