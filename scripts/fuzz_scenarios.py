#!/usr/bin/env python3
"""Fuzz the scenario files for longer than the suite does: many mutants, every fault listed.

    python scripts/fuzz_scenarios.py [--examples 3000] [--seed 1] [--base FILE ...] [--out FILE]

Mutants are drawn as in ``test/test_scenario_fuzz.py`` (``social_foraging.scenario_fuzz``): the paper's
three scenario files and the suite's ten-robot team (``--base`` names other files) with 1-3 fields
changed or deleted. Each must be refused
with one ``InputError`` line naming the file and the field, or train 10 trials and run one physical
trial. A mutant that does neither is a fault; the run goes on and lists every fault at the end (the
mutant and the exception's last line). ``--out`` gets the summary as JSON. Exit 0 with no fault, 1 with
any, 2 for bad input.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import tempfile
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
TEAM_10_40 = REPO / "test" / "fixtures" / "team_10_40.yaml"

from social_foraging.errors import InputError, run_cli  # noqa: E402


def fuzz(bases: tuple[Path, ...], examples: int, seed: int, progress: bool = True) -> dict:
    """Draw ``examples`` mutants of ``bases`` with hypothesis seeded by ``seed``; the tally and the faults."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as hypothesis_seed
    from tqdm import tqdm

    from social_foraging.scenario_fuzz import check_mutant, mutants

    tally = {"refused": 0, "ran": 0, "completed": 0, "refused_fields": collections.Counter(), "faults": []}
    bar = tqdm(total=examples, desc="mutants", unit="mutant", disable=not progress, file=sys.stderr)

    @hypothesis_seed(seed)
    @settings(max_examples=examples, deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck))
    @given(mutant=mutants(bases))
    def one(mutant):
        bar.update(1)
        with tempfile.TemporaryDirectory() as directory:
            try:
                outcome = check_mutant(mutant, Path(directory))
            except Exception as exc:   # noqa: BLE001 - a fault is listed, and the run goes on
                last = traceback.format_exc().strip().splitlines()[-1]
                tally["faults"].append({"mutant": mutant.describe(), "error": last or type(exc).__name__})
                return
        if outcome.refusal is not None:
            tally["refused"] += 1
            tally["refused_fields"][outcome.refusal.split(": ")[1]] += 1
        else:
            tally["ran"] += 1
            tally["completed"] += outcome.completed

    one()
    bar.close()
    tally["refused_fields"] = dict(tally["refused_fields"].most_common())
    return tally


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=3000, help="mutants to draw (default 3000)")
    parser.add_argument("--seed", type=int, default=1, help="hypothesis seed (the suite uses its derandomized draw)")
    parser.add_argument("--base", type=Path, action="append",
                        help="a scenario file to mutate (repeatable; default: the paper's three and team_10_40)")
    parser.add_argument("--out", type=Path, help="write the summary as JSON here")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args()
    if args.examples < 1:
        raise InputError("command line", "--examples", "must be >= 1")
    from social_foraging.scenario_file import load_scenario
    from social_foraging.scenario_fuzz import PAPER_SCENARIOS
    bases = tuple(args.base) if args.base else PAPER_SCENARIOS + (TEAM_10_40,)
    for base in bases:
        load_scenario(base)            # a base must itself be valid, or every mutant tells nothing
    tally = fuzz(bases, args.examples, args.seed, not args.no_progress)
    print(f"{tally['refused'] + tally['ran'] + len(tally['faults'])} mutants: {tally['refused']} refused in one "
          f"line, {tally['ran']} ran ({tally['completed']} completed their trial), {len(tally['faults'])} faults")
    for fault in tally["faults"]:
        print(f"fault: {fault['mutant']}: {fault['error']}")
    if args.out is not None:
        from social_foraging.experiments.atomic_write import write_text_atomic
        write_text_atomic(args.out, json.dumps(tally, indent=1))
    return 1 if tally["faults"] else 0


if __name__ == "__main__":
    run_cli(main)
