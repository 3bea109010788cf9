"""``social-foraging study`` (``scripts/reproduce_paper.py``): the paper's Monte Carlo study.

``main(argv, job_runner=...)`` lets the tests run the study on synthetic jobs. Importing it loads no
numba or plotting library."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Callable

from social_foraging.errors import EXIT_INTERRUPTED
from social_foraging.experiments.study_config import (BEYOND_PAPER_TEAMS, EXPLORATIONS, PAPER_SCENARIOS, QUICK_OVERRIDES,
                                                      STATE_COUNTS, StudyConfig)

DESCRIPTION = """Reproduce the paper's Monte Carlo study (Sec. IV): figures 6-8, the ablation, report.md and its tables.

Runs every experiment (one random placement, fresh learners, --trials learning trials) of each condition on
each scenario, on local worker processes or a Dask cluster, and writes the figures, report.md, the CSV
tables, claims.json and run.json in --out; the same seed gives the same bytes whatever the workers. Each
finished experiment is saved in OUT/experiments as it completes; after a stop, --resume runs only the ones
not saved yet, and the results are byte for byte an uninterrupted run's. Exit codes: 0 done; 1 the study
stopped (its workers are gone, or an experiment killed every worker it ran on), what finished is saved;
2 bad input; 130 Ctrl-C, what finished is saved. Ctrl-C ends the command within 5 s."""
EXAMPLE = "social-foraging study --quick --out /tmp/quick"
EXIT_STOPPED = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The study's options (--quick fills what is not given explicitly)."""
    defaults = StudyConfig()
    parser.add_argument("--scenario", action="append", metavar="NAME|PATH|all",
                        help="scenario to run (repeatable); 'all' (default) runs " + ", ".join(PAPER_SCENARIOS))
    parser.add_argument("--experiments", type=int,
                        help=f"Monte Carlo experiments per scenario ({defaults.experiments})")
    parser.add_argument("--trials", type=int, help=f"learning trials per experiment ({defaults.trials})")
    parser.add_argument("--workers", type=int, help=f"worker processes (os.cpu_count() = {defaults.workers})")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run the experiments on this Dask scheduler's workers (default: local processes)")
    parser.add_argument("--worker-timeout", type=float, metavar="S",
                        help=f"with --scheduler: stop (exit 1) when the cluster has had no worker for S s "
                             f"({defaults.worker_timeout:g}); local workers are not replaced, so a local study "
                             "stops when its last worker is gone")
    parser.add_argument("--seed", type=int, help=f"root seed ({defaults.seed})")
    parser.add_argument("--out", help=f"output directory ({defaults.out}); finished experiments are saved in "
                                      "OUT/experiments as they complete, until the report is written")
    parser.add_argument("--resume", action="store_true",
                        help="reuse the experiments a stopped run saved in OUT/experiments and run only the "
                             "missing ones; the results are byte for byte an uninterrupted run's. A saved "
                             "experiment is reused only if its settings, seed, scenario content (what the trainer "
                             "reads) and social_foraging sources are this run's; any other runs again (the count "
                             "is shown)")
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
    parser.add_argument("--observability", action="store_true",
                        help="run the partial-observability study instead (scenarios 2, 3, team_10, team_20; sensor "
                             "range and pose-noise sweeps; docs/model.md): observability.md, .csv and .png in --out; "
                             "finished experiments are saved in OUT/observability_experiments, and --resume reuses "
                             "them")
    parser.add_argument("--quick", action="store_true",
                        help="tiny run for tests: " + ", ".join(f"{k}={v}" for k, v in QUICK_OVERRIDES.items()))


def study_config(args: argparse.Namespace) -> StudyConfig:
    """StudyConfig from parsed ``add_arguments`` options."""
    values: dict = dict(QUICK_OVERRIDES) if args.quick else {}
    scenarios = args.scenario or ["all"]
    values["scenarios"] = PAPER_SCENARIOS if "all" in scenarios else tuple(scenarios)
    for name in ("experiments", "trials", "workers", "scheduler", "worker_timeout", "seed", "out", "final_window",
                 "beyond_experiments", "beyond_trials", "exploration", "state_count"):
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    if args.readings is not None:
        values["readings"] = tuple(r.strip() for r in args.readings.split(",") if r.strip())
    if args.beyond_the_paper:
        values["beyond_paper"] = BEYOND_PAPER_TEAMS
    values["ablation"] = not args.no_ablation
    values["fast"] = not args.plain
    values["resume"] = args.resume
    return dataclasses.replace(StudyConfig(), **values)


def run(args: argparse.Namespace, job_runner: Callable | None = None) -> int:
    """Run the study and print the claims' verdicts; a study that stops (exit 1) or is interrupted (exit 130)
    prints one line saying what finished and where it is saved. ``job_runner`` runs one experiment
    (default ``study.run_job``; tests pass their own)."""
    from social_foraging.experiments.pipeline import StudyInterrupted, reproduce
    from social_foraging.experiments.study import run_job
    from social_foraging.experiments.workers import StudyStopped

    config = study_config(args)
    try:
        if args.observability:
            from social_foraging.experiments.observability import run_observability
            written = run_observability(Path(config.out), quick=args.quick, workers=config.workers, seed=config.seed,
                                        experiments=args.experiments, trials=args.trials, resume=config.resume)
            print(f"wrote {written}")
            return 0
        claims = reproduce(config, argv=sys.argv, job_runner=job_runner or run_job)
    except StudyStopped as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    except StudyInterrupted as exc:
        print(f"interrupted: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    for claim in claims:
        verdict = "holds" if claim.holds else "DOES NOT HOLD"
        print(f"{verdict:>13}  {claim.scenario or '-':<11} {claim.statement}")
    print(f"wrote {config.out}")
    return 0


def main(argv: list[str] | None = None, *, job_runner: Callable | None = None) -> int:
    """``python scripts/reproduce_paper.py [options]`` (``argv`` default ``sys.argv[1:]``)."""
    from social_foraging.cli import OneLineParser
    parser = OneLineParser(prog="reproduce_paper.py", description=DESCRIPTION,
                           epilog=f"example:\n  {EXAMPLE}", formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    return run(parser.parse_args(argv), job_runner)
