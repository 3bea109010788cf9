#!/usr/bin/env python3
"""Fuzz the scenario files for longer than the suite does: many mutants, every fault listed.

    python scripts/fuzz_scenarios.py [--examples 3000] [--seed 1] [--base FILE ...] [--out FILE]
    python scripts/fuzz_scenarios.py --seed 1 --only 1234          # mutant 1234 of seed 1 again

Mutants are drawn as in ``test/test_scenario_fuzz.py`` (``social_foraging.scenario_fuzz.mutate``): the
paper's three scenario files and the suite's ten-robot team (``--base`` names other files) with 1-3
fields changed or deleted, mutant k from a generator seeded (seed, k). Each must be refused with one
``InputError`` line naming the file and the field, or train 10 trials and run one physical trial. A
mutant that does neither is a fault; the run goes on and lists every fault at the end (its number, the
mutant and the exception's last line). ``--out`` gets the summary as JSON. Exit 0 with no fault, 1 with
any, 2 for bad input.
"""

from __future__ import annotations

import argparse
import collections
import json
import random
import sys
import tempfile
import traceback
from pathlib import Path

from social_foraging.errors import InputError, run_cli

REPO = Path(__file__).resolve().parents[1]
TEAM_10_40 = REPO / "test" / "fixtures" / "team_10_40.yaml"     # the ten-robot base beside the paper's


def fuzz(bases: tuple[Path, ...], numbers, seed: int, progress: bool = True) -> dict:
    """Check mutants ``numbers`` of ``bases`` under ``seed``; the tally and the faults."""
    from tqdm import tqdm

    from social_foraging.scenario_fuzz import check_mutant, load_bases, mutate

    documents = load_bases(bases)
    tally = {"refused": 0, "ran": 0, "completed": 0, "refused_fields": collections.Counter(), "faults": []}
    for k in tqdm(numbers, desc="mutants", unit="mutant", disable=not progress, file=sys.stderr):
        mutant = mutate(random.Random(f"{seed}:{k}"), documents)
        with tempfile.TemporaryDirectory() as directory:
            try:
                outcome = check_mutant(mutant, Path(directory))
            except Exception:   # noqa: BLE001 - a fault is listed, and the run goes on
                last = traceback.format_exc().strip().splitlines()[-1]
                tally["faults"].append({"number": k, "mutant": mutant.describe(), "error": last})
                continue
        if outcome.refusal is not None:
            tally["refused"] += 1
            tally["refused_fields"][outcome.refusal.split(": ")[1]] += 1
        else:
            tally["ran"] += 1
            tally["completed"] += outcome.completed
    tally["refused_fields"] = dict(tally["refused_fields"].most_common())
    return tally


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=3000, help="mutants to check (default 3000)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the run: mutant k is drawn from (seed, k)")
    parser.add_argument("--only", type=int, help="check only mutant number ONLY (a fault's number)")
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
        load_scenario(base)            # a base must itself be valid, or its mutants tell little
    numbers = [args.only] if args.only is not None else range(args.examples)
    tally = fuzz(bases, numbers, args.seed, not args.no_progress)
    print(f"{tally['refused'] + tally['ran'] + len(tally['faults'])} mutants: {tally['refused']} refused in one "
          f"line, {tally['ran']} ran ({tally['completed']} completed their trial), {len(tally['faults'])} faults")
    for fault in tally["faults"]:
        print(f"fault: mutant {fault['number']} ({fault['mutant']}): {fault['error']}")
    if args.out is not None:
        from social_foraging.atomic_write import write_text_atomic
        write_text_atomic(args.out, json.dumps(tally, indent=1))
    return 1 if tally["faults"] else 0


if __name__ == "__main__":
    run_cli(main)
