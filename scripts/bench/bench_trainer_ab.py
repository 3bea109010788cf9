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

from social_foraging.errors import InputError, run_cli

THIS_CHECKOUT = Path(__file__).resolve().parents[2]      # scripts/bench/ is two below the root

# Run with the checkout's src/ first on PYTHONPATH, so it imports that checkout's package, whichever is installed.
WORKER = r"""
import json, sys, time
import numpy as np
import social_foraging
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
print(json.dumps({"package": social_foraging.__file__, "best": out}))
"""


def run_round(checkout: Path, repeats: int, core: int) -> dict[str, float]:
    """One fresh process timing every item in ``checkout``."""
    command = [sys.executable, "-c", WORKER, str(checkout), str(repeats)]
    source = checkout / "src"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(source), os.environ.get("PYTHONPATH")) if p)}
    pin = {"preexec_fn": lambda: os.sched_setaffinity(0, {core})} if hasattr(os, "sched_setaffinity") else {}
    result = subprocess.run(command, capture_output=True, text=True, env=env, **pin)
    if result.returncode != 0:
        raise RuntimeError(f"{checkout}: worker failed: {result.stderr.strip().splitlines()[-1:]}")
    done = json.loads(result.stdout)
    if source not in Path(done["package"]).resolve().parents:
        raise RuntimeError(f"{checkout}: the worker imported {done['package']}, not this checkout's package")
    return done["best"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="checkout A (e.g. main)")
    parser.add_argument("b", type=Path, nargs="?", default=THIS_CHECKOUT, help="checkout B (default: this one)")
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
