#!/usr/bin/env python3
"""Reproduce the paper's Monte Carlo study (Sec. IV); ``--help`` lists the options
(``social_foraging.experiments.study_cli``).

    python scripts/reproduce_paper.py                      # the full study: 3 scenarios x 200 x 10,000
    python scripts/reproduce_paper.py --quick --out /tmp/q # a tiny run
    python scripts/reproduce_paper.py --resume             # after a stop: only the experiments not saved yet
"""

import sys

from social_foraging.experiments.study_cli import main

if __name__ == "__main__":
    sys.exit(main())
