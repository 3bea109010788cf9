#!/usr/bin/env python3
"""Write the team scenarios beyond the paper, the package's team_<m>.yaml (m = 2, 5, 10, 20, 50).

    python scripts/make_team_scenarios.py            # (re)write all five
    python scripts/make_team_scenarios.py --check    # exit 1 if a committed file differs from the generator

Each team keeps scenario 3's entity density and scenario 2's four entities per robot, three P2 for
every two S_P1, coalitions of three (``experiments.random_scenarios.team_scenario_dict``; the files
are ``experiments.team_scenario_files``).
"""

from __future__ import annotations

import argparse
import sys

from social_foraging.errors import run_cli


def main() -> int:
    """Write the files, or with --check name those that differ (exit 1)."""
    from social_foraging.experiments.team_scenario_files import stale_team_files, write_team_files
    from social_foraging.resources import shipped_scenario_dir
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args()
    if not args.check:
        for path in write_team_files(shipped_scenario_dir()):
            print(f"wrote {path}")
        return 0
    stale = stale_team_files(shipped_scenario_dir())
    if stale:
        print(f"differ from the generator: {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    run_cli(main)
