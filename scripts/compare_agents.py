#!/usr/bin/env python3
"""Compare team policies on the foraging task through the foraging_v0 environment, on the same placements.

    python scripts/compare_agents.py                                   # scenario 2, 10 placements x 1,000 trials
    python scripts/compare_agents.py --scenario scenario_3 --experiments 20 --trials 2000

The policies and the comparison are ``social_foraging.envs.agent_comparison``. Writes
``compare_agents.csv`` (every trial) and ``compare_agents.png`` (learning curves, or ``--plot PATH``)
to ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from social_foraging.errors import run_cli


def main() -> int:
    """Parse the command line, run the comparison and print its table."""
    from social_foraging.envs.agent_comparison import compare_agents
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario_2", help="scenario name or YAML path (default scenario_2)")
    parser.add_argument("--experiments", type=int, default=10, help="placements, each with fresh learners (default 10)")
    parser.add_argument("--trials", type=int, default=1000, help="trials per experiment (default 1000)")
    parser.add_argument("--final-window", type=int, default=100, help="trials averaged at each end (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the placements and the policies (default 0)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default results/compare_agents under the current directory)")
    parser.add_argument("--plot", type=Path, default=None, help="the plot's path (default OUT/compare_agents.png)")
    args = parser.parse_args()
    print(compare_agents(args.scenario, args.experiments, args.trials, args.final_window, args.seed, args.out,
                         args.plot))
    return 0


if __name__ == "__main__":
    run_cli(main, bound_stop=True, plain_refcounts=True)
