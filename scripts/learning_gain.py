#!/usr/bin/env python3
"""Why learning gains so little: what separates the first trials of learning from the last.

    python scripts/learning_gain.py                       # scenario 3, 20 experiments x 5,000 trials
    python scripts/learning_gain.py --scenario scenario_2 --experiments 10 --trials 2000

For each condition (under the study's default reading, paper_table_1, and under epsilon_both) it prints
the mean completion time, the role mix, the path-action shares and the aborted actions per trial over
the first and the last ``--window`` trials; then the final completion time with alpha = 0.99 (Table I),
0.5 and 0.1, to see whether alpha = 0.99 (a standard Q value is then nearly the last sampled return)
limits the gain. Placements and learning streams are the study's (seed 0), so every variant runs on the
same experiments.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from social_foraging.core.actions import ACTION_NAMES  # noqa: E402
from social_foraging.core.refcounts import use_plain_refcounts  # noqa: E402
from social_foraging.core.scenario import place_entities  # noqa: E402
from social_foraging.core.trainer import Condition, run_experiment  # noqa: E402
from social_foraging.errors import InputError, run_cli  # noqa: E402
from social_foraging.experiments.stats import mean_ci  # noqa: E402
from social_foraging.experiments.study import experiment_streams, with_exploration  # noqa: E402
from social_foraging.experiments.study_config import StudyConfig, scenario_label  # noqa: E402
from social_foraging.scenario_file import load_scenario  # noqa: E402

CONDITIONS = {"social": Condition.social_default(), "non_social": Condition.non_social()}


def _window_stats(result, window: slice) -> dict:
    roles = result.role_counts[window].sum(axis=(0, 1)).astype(float)
    actions = result.action_counts[window].sum(axis=(0, 1)).astype(float)
    return {"completion": result.completion_time[window].mean(), "sweeper_share": roles[1] / roles.sum(),
            "actions": actions / actions.sum(), "aborts": result.aborted_actions[window].mean()}


def main() -> int:
    use_plain_refcounts()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenario_3")
    parser.add_argument("--experiments", type=int, default=20)
    parser.add_argument("--trials", type=int, default=5000)
    parser.add_argument("--window", type=int, default=100)
    args = parser.parse_args()
    if args.experiments < 2 or args.trials < 2 * args.window or args.window < 1:
        raise InputError("command line", "--experiments/--trials/--window",
                         "need at least 2 experiments and trials >= 2 x window >= 2")
    config = StudyConfig()
    label = scenario_label(args.scenario)
    base = load_scenario(config.scenario_path(args.scenario))
    first, last = slice(0, args.window), slice(args.trials - args.window, args.trials)
    variants = [(exploration, alpha) for exploration in ("paper_table_1", "epsilon_both") for alpha in (0.99, 0.5, 0.1)]
    rows: dict = {}
    jobs = [(v, c, e) for v in variants for c in CONDITIONS for e in range(args.experiments)]
    for (exploration, alpha), name, e in tqdm(jobs, desc="learning gain", unit="exp"):
        scenario = with_exploration(base, exploration)
        scenario = dataclasses.replace(scenario, learning=dataclasses.replace(scenario.learning, alpha=alpha))
        placement_stream, learning_stream = experiment_streams(config.seed, label, e)
        placement = place_entities(scenario, np.random.default_rng(placement_stream))
        result = run_experiment(scenario, CONDITIONS[name], placement, args.trials,
                                np.random.default_rng(learning_stream))
        rows.setdefault((exploration, alpha, name), []).append((_window_stats(result, first),
                                                                 _window_stats(result, last)))
    print(f"\n{label}, {args.experiments} experiments x {args.trials} trials; first / last {args.window} trials")
    print(f"{'exploration':<14} {'condition':<11} {'completion (s)':>22} {'gain':>6} {'sweeper share':>15} "
          f"{'aborts/trial':>14}  largest action-share changes")
    for exploration in ("paper_table_1", "epsilon_both"):
        for name in CONDITIONS:
            data = rows[(exploration, 0.99, name)]
            start = np.array([d[0]["completion"] for d in data])
            end = np.array([d[1]["completion"] for d in data])
            shares = np.mean([d[1]["actions"] - d[0]["actions"] for d in data], axis=0)
            top = np.argsort(-np.abs(shares))[:2]
            print(f"{exploration:<14} {name:<11} {start.mean():>9.1f} -> {end.mean():>9.1f} "
                  f"{(start.mean() - end.mean()) / start.mean():>6.1%} "
                  f"{np.mean([d[0]['sweeper_share'] for d in data]):>6.2f} -> "
                  f"{np.mean([d[1]['sweeper_share'] for d in data]):.2f} "
                  f"{np.mean([d[0]['aborts'] for d in data]):>6.1f} -> {np.mean([d[1]['aborts'] for d in data]):.1f}  "
                  + ", ".join(f"{ACTION_NAMES[a]} {shares[a]:+.1%}" for a in top))
    print("\nfinal completion time (last window) by alpha, mean and 95 % CI over experiments:")
    for exploration in ("paper_table_1", "epsilon_both"):
        for name in CONDITIONS:
            cells = []
            for alpha in (0.99, 0.5, 0.1):
                ci = mean_ci(np.array([d[1]["completion"] for d in rows[(exploration, alpha, name)]]))
                cells.append(f"alpha {alpha:g}: {ci.mean:.1f} +- {ci.half_width:.1f}")
            print(f"{exploration:<14} {name:<11} " + "; ".join(cells))
    return 0


if __name__ == "__main__":
    run_cli(main)
