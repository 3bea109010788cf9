#!/usr/bin/env python3
"""Compare the batch trainer's speed in two checkouts side by side, on one core, in CPU time.

    python scripts/bench_trainer_ab.py /path/to/main-checkout        # against this checkout
    python scripts/bench_trainer_ab.py A B --rounds 4 --repeats 15

Each round runs a fresh process per checkout (alternating, so the machine's drift hits both) that times
bench_trainer's fast workload (scenario 2, one placement, each condition 100 trials) and one 2,000-trial
experiment per scenario and condition, ``--repeats`` times each, and keeps the best CPU time
(``time.process_time``: work done by this process, whatever else the shared machine runs). The table
gives the best over rounds per item and checkout, and the ratio B / A.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from social_foraging.errors import InputError, run_cli  # noqa: E402

WORKER = r"""
import json, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1] + "/src")
try:
    from social_foraging.core.refcounts import use_plain_refcounts
except ImportError:     # a checkout from before the choice: its core chose (plain or not) on import
    pass
else:
    use_plain_refcounts()
from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.scenario_file import load_scenario
repeats = int(sys.argv[2])
items = [("scenario_2", 2024, 100), ("scenario_1", 0, 2000), ("scenario_2", 0, 2000), ("scenario_3", 0, 2000)]
out = {}
for name, placement_seed, trials in items:
    scenario = load_scenario(f"{sys.argv[1]}/config/scenarios/{name}.yaml")
    placement = place_entities(scenario, np.random.default_rng(placement_seed))
    for condition in (Condition.social_default(), Condition.non_social()):
        run_experiment(scenario, condition, placement, 20, np.random.default_rng(0))
        best = float("inf")
        for _ in range(repeats):
            start = time.process_time()
            run_experiment(scenario, condition, placement, trials, np.random.default_rng(7))
            best = min(best, time.process_time() - start)
        out[f"{name} {condition.label} x{trials}"] = best
print(json.dumps(out))
"""


def run_round(checkout: Path, repeats: int, core: int) -> dict[str, float]:
    """One fresh process timing every item in ``checkout``."""
    command = [sys.executable, "-c", WORKER, str(checkout), str(repeats)]
    if hasattr(os, "sched_setaffinity"):
        result = subprocess.run(command, capture_output=True, text=True, preexec_fn=lambda: os.sched_setaffinity(0, {core}))
    else:
        result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"{checkout}: worker failed: {result.stderr.strip().splitlines()[-1:]}")
    return json.loads(result.stdout)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="checkout A (e.g. main)")
    parser.add_argument("b", type=Path, nargs="?", default=ROOT, help="checkout B (default: this one)")
    parser.add_argument("--rounds", type=int, default=4, help="alternating rounds (default 4)")
    parser.add_argument("--repeats", type=int, default=15, help="timings per item in a round, the best kept (default 15)")
    args = parser.parse_args()
    for field, path in (("a", args.a), ("b", args.b)):
        if not (path / "src" / "social_foraging" / "core" / "trainer.py").is_file():
            raise InputError(field, "", f"{path} is not a checkout of this project")
    if args.rounds < 1 or args.repeats < 1:
        raise InputError("--rounds/--repeats", "", "must be >= 1")
    core = sorted(os.sched_getaffinity(0))[0] if hasattr(os, "sched_getaffinity") else 0
    best: dict[str, dict[str, float]] = {"a": {}, "b": {}}
    for _ in range(args.rounds):
        for side, path in (("a", args.a), ("b", args.b)):
            for item, seconds in run_round(path.resolve(), args.repeats, core).items():
                best[side][item] = min(best[side].get(item, float("inf")), seconds)
    print(f"A = {args.a}\nB = {args.b}\nbest CPU ms over {args.rounds} rounds x {args.repeats} repeats, one core")
    print("| item | A ms | B ms | B / A |\n| --- | --- | --- | --- |")
    for item, a in best["a"].items():
        b = best["b"][item]
        print(f"| {item} | {a * 1e3:.2f} | {b * 1e3:.2f} | {b / a:.3f} |")
    total_a, total_b = sum(best["a"].values()), sum(best["b"].values())
    print(f"| total | {total_a * 1e3:.2f} | {total_b * 1e3:.2f} | {total_b / total_a:.3f} |")
    return 0


if __name__ == "__main__":
    run_cli(main)
