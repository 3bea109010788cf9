#!/usr/bin/env python3
"""Benchmark the learning core as the team grows: time, visited entries, policy bytes and memory.

    python scripts/bench_scale.py                          # m in 2 5 10 20 50, n in 20 50 100 200, 2,000 trials
    python scripts/bench_scale.py --robots 20 --entities 80 --trials 500

For each (m, n), on the team family of ``config/scenarios/team_<m>.yaml`` with n entities on a field
grown to keep scenario 3's density, each condition trains ``--trials`` trials in a fresh process on
one core. The table gives microseconds per trial, the distinct states and state-action pairs (the
team's union, and summed over the robots' own tables), the policy file's bytes and the process's
peak RSS. Then the targets of the issue "Teams of any size": the 10,000-trial policy file of the
20-robot team (n = 80) and the memory of one robot process that loads its own tables from it.
The last line is ``scale: m=50 n=200 social <x> ms/trial, policy <y> MB, peak <z> MB``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from social_foraging.errors import InputError, run_cli

CONDITIONS = ("social", "non_social")


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _train(m: int, n: int, condition: str, trials: int, policy: Path) -> dict:
    """One configuration, in this (fresh) process: train, save the policy, measure."""
    from social_foraging.core.policy_table import save_policy, tables_from_result
    from social_foraging.core.scenario import place_entities, validate_scenario
    from social_foraging.core.trainer import Condition, run_experiment
    from social_foraging.experiments.random_scenarios import team_scenario_dict
    scenario = validate_scenario(team_scenario_dict(m, n), f"team_{m}_{n}")
    cond = Condition.social_default() if condition == "social" else Condition.non_social()
    placement = place_entities(scenario, np.random.default_rng(0))
    run_experiment(scenario, cond, placement, 1, np.random.default_rng(0))       # compile or load the cache
    start = time.process_time()
    result = run_experiment(scenario, cond, placement, trials, np.random.default_rng(0))
    seconds = time.process_time() - start
    save_policy(policy, tables_from_result(scenario, cond, result))
    return {"m": m, "n": n, "condition": condition, "us_per_trial": seconds / trials * 1e6,
            "states": int(result.distinct_states[-1]), "state_actions": int(result.distinct_state_actions[-1]),
            "robot_states": int(result.robot_states[-1]), "robot_state_actions": int(result.robot_state_actions[-1]),
            "policy_bytes": policy.stat().st_size, "peak_mb": _peak_mb()}


def _robot_process(policy: Path, m: int, n: int) -> dict:
    """What one robot node holds: rclpy and the node module imported, robot 1's own tables loaded."""
    import rclpy  # noqa: F401  (the node's process imports it)
    from social_foraging.core.abstract_state import state_encoding
    from social_foraging.core.policy_table import load_policy
    from social_foraging.core.scenario import validate_scenario
    from social_foraging.experiments.random_scenarios import team_scenario_dict
    from social_foraging.nodes import robot  # noqa: F401
    from social_foraging.robot.agent import RobotAgent
    scenario = validate_scenario(team_scenario_dict(m, n), "team")
    start = time.perf_counter()
    tables = load_policy(policy, scenario_name=scenario.name, encoding=state_encoding(scenario), robot_ids=[1])
    RobotAgent(scenario, 1, np.random.default_rng(0), table=tables.robot(1), learn=False)
    return {"load_seconds": time.perf_counter() - start, "entries": tables.entries, "peak_mb": _peak_mb()}


def _in_fresh_process(*args: str) -> dict:
    done = subprocess.run([sys.executable, __file__, "--worker", *args], capture_output=True, text=True,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    if done.returncode != 0:
        raise RuntimeError(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "worker failed")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _positive_list(text: str, name: str) -> list[int]:
    try:
        values = [int(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise InputError("command line", name, f"expected integers, got '{text}'") from None
    if not values or min(values) < 1:
        raise InputError("command line", name, f"expected integers >= 1, got '{text}'")
    return values


def main() -> int:
    """Train every configuration in a fresh process (or be that process) and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="2 5 10 20 50", help="team sizes m (default '2 5 10 20 50')")
    parser.add_argument("--entities", default="20 50 100 200", help="entity counts n (default '20 50 100 200')")
    parser.add_argument("--trials", type=int, default=2000, help="trials per configuration (default 2000)")
    parser.add_argument("--target-trials", type=int, default=10_000,
                        help="training length of the m=20 n=80 policy-size target (default 10000; 0 = skip)")
    parser.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        kind, *rest = args.worker
        if kind == "train":
            m, n, condition, trials, policy = rest
            print(json.dumps(_train(int(m), int(n), condition, int(trials), Path(policy))))
        else:
            policy, m, n = rest
            print(json.dumps(_robot_process(Path(policy), int(m), int(n))))
        return 0
    robots = _positive_list(args.robots, "--robots")
    entities = _positive_list(args.entities, "--entities")
    if args.trials < 1:
        raise InputError("command line", "--trials", f"must be >= 1, got {args.trials}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        configs = [(m, n, c) for m in robots for n in entities for c in CONDITIONS]
        for m, n, condition in tqdm(configs, desc="bench_scale", unit="config"):
            rows.append(_in_fresh_process("train", str(m), str(n), condition, str(args.trials),
                                          str(Path(tmp) / f"{m}_{n}_{condition}.npz")))
        print(f"\n{args.trials} trials per configuration, one core, a fresh process each (team_<m> family, "
              f"scenario 3's density)")
        print(f"{'m':>3} {'n':>4} {'condition':<10} {'us/trial':>9} {'states':>7} {'s-a':>7} {'robot s':>8} "
              f"{'robot s-a':>9} {'policy KB':>9} {'peak MB':>8}")
        for r in rows:
            print(f"{r['m']:>3} {r['n']:>4} {r['condition']:<10} {r['us_per_trial']:>9.0f} {r['states']:>7} "
                  f"{r['state_actions']:>7} {r['robot_states']:>8} {r['robot_state_actions']:>9} "
                  f"{r['policy_bytes'] / 1024:>9.1f} {r['peak_mb']:>8.0f}")
        if args.target_trials:
            policy = Path(tmp) / "team_20_80.npz"
            trained = _in_fresh_process("train", "20", "80", "non_social", str(args.target_trials), str(policy))
            one = _in_fresh_process("robot", str(policy), "20", "80")
            print(f"m=20 n=80 non-social, {args.target_trials} trials: policy file {trained['policy_bytes'] / 1e6:.2f} MB "
                  f"({trained['robot_states']} entries); one robot process with its own tables: peak "
                  f"{one['peak_mb']:.0f} MB, tables loaded in {one['load_seconds'] * 1e3:.0f} ms")
    last = [r for r in rows if r["m"] == max(robots) and r["n"] == max(entities) and r["condition"] == "social"][0]
    print(f"scale: m={last['m']} n={last['n']} social {last['us_per_trial'] / 1e3:.2f} ms/trial, policy "
          f"{last['policy_bytes'] / 1e6:.2f} MB, peak {last['peak_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    run_cli(main, plain_refcounts=True)
