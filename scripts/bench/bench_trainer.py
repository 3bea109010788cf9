#!/usr/bin/env python3
"""Benchmark the batch trainer: compiled kernels against the same kernels as plain Python.

Prints agent-episodes per second (one episode = one robot's decision and action) for the fast and
the plain path on one fixed workload, checks that both give identical trial outcomes, prints
``ratio: <fast/plain>`` and ``full study: <seconds> s`` for 3 scenarios x 2 conditions x 200
experiments x 10,000 trials on ``--workers`` cores, extrapolated from measured experiments.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from social_foraging.core import kernels
from social_foraging.core.learners import tables_equal
from social_foraging.core.scenario import place_entities
from social_foraging.core.trainer import Condition, run_experiment
from social_foraging.errors import InputError, run_cli
from social_foraging.resources import scenario_path, shipped_scenario
from social_foraging.scenario_file import load_scenario

CONDITIONS = (Condition.social_default(), Condition.non_social())
STUDY_EXPERIMENTS = 200
STUDY_TRIALS = 10_000


def workload(scenario, placement, n_trials: int, fast: bool, seed: int):
    """The fixed workload: both conditions, one placement, n_trials each; returns (results, episodes)."""
    results = [run_experiment(scenario, c, placement, n_trials, np.random.default_rng(seed), fast=fast)
               for c in CONDITIONS]
    return results, int(sum(r.decisions.sum() for r in results))


def main() -> int:
    """Time the fast and the plain path, check they agree, estimate the full study."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario_2",
                        help="scenario name or YAML path of the fast/plain workload (default scenario_2)")
    parser.add_argument("--trials", type=int, default=100, help="trials per condition in the workload (default 100)")
    parser.add_argument("--sample-experiments", type=int, default=2,
                        help="experiments per scenario and condition measured for the study estimate (default 2)")
    parser.add_argument("--workers", type=int, default=2, help="cores the study runs on (default 2)")
    args = parser.parse_args()
    if args.trials < 1:
        raise InputError("--trials", "", f"must be >= 1, got {args.trials}")
    if args.sample_experiments < 1:
        raise InputError("--sample-experiments", "", f"must be >= 1, got {args.sample_experiments}")
    if args.workers < 1:
        raise InputError("--workers", "", f"must be >= 1, got {args.workers}")
    scenario = load_scenario(scenario_path(args.scenario))
    placement = place_entities(scenario, np.random.default_rng(2024))

    start = time.perf_counter()
    kernels.fast()
    workload(scenario, placement, 2, True, 0)
    compile_seconds = time.perf_counter() - start
    print(f"numba compile (or cache load) + warm-up: {compile_seconds:.2f} s (excluded from rates)")

    start = time.perf_counter()
    plain_results, episodes = workload(scenario, placement, args.trials, False, 7)
    plain_seconds = time.perf_counter() - start
    plain_rate = episodes / plain_seconds

    repeats = 0
    start = time.perf_counter()
    while True:
        fast_results, _ = workload(scenario, placement, args.trials, True, 7)
        repeats += 1
        if time.perf_counter() - start >= 1.0:
            break
    fast_seconds = (time.perf_counter() - start) / repeats
    fast_rate = episodes / fast_seconds
    identical = all(np.array_equal(a.completion_time, b.completion_time) and tables_equal(a.tables, b.tables)
                    for a, b in zip(fast_results, plain_results))
    print(f"workload: {scenario.name}, 2 conditions x {args.trials} trials, {episodes} agent-episodes")
    print(f"plain: {plain_rate:,.0f} agent-episodes/s ({plain_seconds:.2f} s)")
    print(f"fast: {fast_rate:,.0f} agent-episodes/s ({fast_seconds * 1e3:.1f} ms per workload, {repeats} repeats)")
    print(f"identical trial outcomes: {'yes' if identical else 'NO'}")
    print(f"ratio: {fast_rate / plain_rate:.1f}")

    total_single_core = 0.0
    for number in (1, 2, 3):
        study_scenario = load_scenario(shipped_scenario(f"scenario_{number}"))
        for condition in CONDITIONS:
            start = time.perf_counter()
            for e in range(args.sample_experiments):
                study_placement = place_entities(study_scenario, np.random.default_rng(e))
                run_experiment(study_scenario, condition, study_placement, STUDY_TRIALS, np.random.default_rng(e))
            per_experiment = (time.perf_counter() - start) / args.sample_experiments
            total_single_core += per_experiment * STUDY_EXPERIMENTS
            print(f"  scenario_{number} {condition.label}: {per_experiment:.2f} s per experiment of "
                  f"{STUDY_TRIALS} trials")
    estimate = total_single_core / args.workers
    print(f"full study: {estimate:.0f} s (extrapolated from {args.sample_experiments} measured experiments per "
          f"scenario and condition, 3 x 2 x {STUDY_EXPERIMENTS} x {STUDY_TRIALS:,} trials on {args.workers} cores)")
    return 0 if identical else 1


if __name__ == "__main__":
    run_cli(main, plain_refcounts=True)
