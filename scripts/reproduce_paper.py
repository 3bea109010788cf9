#!/usr/bin/env python3
"""Reproduce the paper's Monte Carlo study (Sun, Ray, Kralik, Shi; Sec. IV): figures 6-8, the ablation,
report.md, CSV tables and run.json in --out.

    python scripts/reproduce_paper.py                      # the full study: 3 scenarios x 200 x 10,000
    python scripts/reproduce_paper.py --quick --out /tmp/q # a tiny run
    python scripts/reproduce_paper.py --scenario scenario_2 --experiments 20 --trials 2000
    python scripts/reproduce_paper.py --beyond-the-paper   # also teams of 2-50 robots ("Beyond the paper")
    python scripts/reproduce_paper.py --scheduler tcp://10.0.0.5:8786   # the experiments on a Dask cluster
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from social_foraging.core.refcounts import use_plain_refcounts
from social_foraging.errors import InputError, run_cli
from social_foraging.experiments.study_config import (BEYOND_PAPER_TEAMS, EXPLORATIONS, PAPER_SCENARIOS, QUICK_OVERRIDES,
                                                      STATE_COUNTS, StudyConfig)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, like every other bad input
        raise InputError("command line", "", message)


def parse_config(argv: list[str]) -> StudyConfig:
    """StudyConfig from command-line arguments (--quick fills what is not given explicitly)."""
    defaults = StudyConfig()
    parser = _Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", metavar="NAME|PATH|all",
                        help="scenario to run (repeatable); 'all' (default) runs " + ", ".join(PAPER_SCENARIOS))
    parser.add_argument("--experiments", type=int,
                        help=f"Monte Carlo experiments per scenario ({defaults.experiments})")
    parser.add_argument("--trials", type=int, help=f"learning trials per experiment ({defaults.trials})")
    parser.add_argument("--workers", type=int, help=f"worker processes (os.cpu_count() = {defaults.workers})")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run the experiments on this Dask scheduler's workers (default: local processes)")
    parser.add_argument("--seed", type=int, help=f"root seed ({defaults.seed})")
    parser.add_argument("--out", help=f"output directory ({defaults.out})")
    parser.add_argument("--final-window", type=int,
                        help=f"trials averaged for final performance ({defaults.final_window})")
    parser.add_argument("--no-ablation", action="store_true", help="skip the ablation on scenario 3")
    parser.add_argument("--plain", action="store_true", help="use the plain-Python core (slow reference)")
    parser.add_argument("--exploration", choices=EXPLORATIONS,
                        help=f"path exploration reading of the main study ({defaults.exploration})")
    parser.add_argument("--readings", help="comma-separated exploration readings of the readings table "
                                           f"({','.join(defaults.readings)})")
    parser.add_argument("--state-count", choices=STATE_COUNTS,
                        help=f"what the Fig. 8 claims count ({defaults.state_count})")
    parser.add_argument("--beyond-the-paper", action="store_true",
                        help="add the report's 'Beyond the paper' section: " + ", ".join(BEYOND_PAPER_TEAMS))
    parser.add_argument("--beyond-experiments", type=int,
                        help=f"experiments per team beyond the paper ({defaults.beyond_experiments})")
    parser.add_argument("--beyond-trials", type=int,
                        help=f"trials per experiment beyond the paper ({defaults.beyond_trials})")
    parser.add_argument("--quick", action="store_true",
                        help="tiny run for tests: " + ", ".join(f"{k}={v}" for k, v in QUICK_OVERRIDES.items()))
    args = parser.parse_args(argv)

    values: dict = dict(QUICK_OVERRIDES) if args.quick else {}
    scenarios = args.scenario or ["all"]
    values["scenarios"] = PAPER_SCENARIOS if "all" in scenarios else tuple(scenarios)
    for name in ("experiments", "trials", "workers", "scheduler", "seed", "out", "final_window"):
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    for name in ("beyond_experiments", "beyond_trials", "exploration", "state_count"):
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    if args.readings is not None:
        values["readings"] = tuple(r.strip() for r in args.readings.split(",") if r.strip())
    if args.beyond_the_paper:
        values["beyond_paper"] = BEYOND_PAPER_TEAMS
    values["ablation"] = not args.no_ablation
    values["fast"] = not args.plain
    return dataclasses.replace(defaults, **values)


def main() -> int:
    use_plain_refcounts()
    from social_foraging.experiments.pipeline import reproduce

    config = parse_config(sys.argv[1:])
    claims = reproduce(config, argv=sys.argv)
    for claim in claims:
        verdict = "holds" if claim.holds else "DOES NOT HOLD"
        print(f"{verdict:>13}  {claim.scenario or '-':<11} {claim.statement}")
    print(f"wrote {config.out}")
    return 0


if __name__ == "__main__":
    run_cli(main)
