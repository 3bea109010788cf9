#!/usr/bin/env python3
"""Reproduce the paper's Monte Carlo study (Sec. IV); ``--help`` lists the options
(``social_foraging.cli.study``).

    python scripts/reproduce_paper.py                      # the full study: 3 scenarios x 200 x 10,000
    python scripts/reproduce_paper.py --quick --out /tmp/q # a tiny run
    python scripts/reproduce_paper.py --scenario scenario_2 --experiments 20 --trials 2000
    python scripts/reproduce_paper.py --beyond-the-paper   # also teams of 2-50 robots ("Beyond the paper")
    python scripts/reproduce_paper.py --scheduler tcp://10.0.0.5:8786   # the experiments on a Dask cluster
    python scripts/reproduce_paper.py --resume             # after a stop: only the experiments not saved yet
"""

from social_foraging.errors import run_cli

if __name__ == "__main__":
    run_cli("social_foraging.cli.study:main", bound_stop=True, plain_refcounts=True)
