#!/usr/bin/env python3
"""Where the physical team's time goes, against the abstract simulator's prediction, as the team grows.

    python scripts/physical_gap.py                              # teams of 5, 10, 20: 3 trials each, social
    python scripts/physical_gap.py --robots 10 --condition non_social --trials 5 --plot docs/physical_gap.png
    python scripts/physical_gap.py --scenarios my_team.yaml --condition both

The study and its robot-tick classes are ``social_foraging.team.physical_gap``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from social_foraging.errors import run_cli


def main() -> int:
    """Parse the command line and print the study's table."""
    from social_foraging.team.physical_gap import CONDITION_CHOICES, gap_study
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="5,10,20", help="team sizes (the shipped team_<m> scenarios)")
    parser.add_argument("--scenarios", help="comma-separated scenario names or files instead of --robots")
    parser.add_argument("--condition", choices=CONDITION_CHOICES, default="social")
    parser.add_argument("--trials", type=int, default=3, help="trials per team (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plot", type=Path, help="PNG of the classes per team")
    args = parser.parse_args()
    print(gap_study(args.robots, args.scenarios, args.condition, args.trials, args.seed, args.plot))
    return 0


if __name__ == "__main__":
    run_cli(main, bound_stop=True, plain_refcounts=True)
