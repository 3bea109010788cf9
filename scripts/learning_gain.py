#!/usr/bin/env python3
"""Why learning gains so little: what separates the first trials of learning from the last.

    python scripts/learning_gain.py                       # scenario 3, 20 experiments x 5,000 trials
    python scripts/learning_gain.py --scenario scenario_2 --experiments 10 --trials 2000

The variants (two explorations, three alphas) and the report are
``social_foraging.experiments.learning_gain``.
"""

from __future__ import annotations

import argparse

from social_foraging.errors import run_cli


def main() -> int:
    """Parse the command line and print the report."""
    from social_foraging.experiments.learning_gain import learning_gain_study
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario_3", help="scenario name or YAML path (default scenario_3)")
    parser.add_argument("--experiments", type=int, default=20, help="experiments per variant (default 20)")
    parser.add_argument("--trials", type=int, default=5000, help="trials per experiment (default 5000)")
    parser.add_argument("--window", type=int, default=100, help="trials in the first and the last window (default 100)")
    args = parser.parse_args()
    print(learning_gain_study(args.scenario, args.experiments, args.trials, args.window))
    return 0


if __name__ == "__main__":
    run_cli(main, bound_stop=True, plain_refcounts=True)
