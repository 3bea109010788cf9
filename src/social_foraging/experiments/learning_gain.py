"""Why learning gains so little: what separates the first trials of learning from the last.

For each condition, under the study's default reading (paper_table_1) and under epsilon_both, the
report gives the mean completion time, the role mix, the path-action shares and the aborted actions
per trial over the first and the last ``window`` trials; then the final completion time with
alpha = 0.99 (Table I), 0.5 and 0.1, to see whether alpha = 0.99 (a standard Q value is then nearly
the last sampled return) limits the gain. Placements and learning streams are the study's (seed 0),
so every variant runs on the same experiments. ``scripts/learning_gain.py`` is its command line.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from social_foraging.core.trainer import Condition
from social_foraging.errors import InputError

CONDITIONS = {"social": Condition.social_default(), "non_social": Condition.non_social()}
EXPLORATIONS = ("paper_table_1", "epsilon_both")
ALPHAS = (0.99, 0.5, 0.1)      # Table I's first


def window_stats(result, window: slice) -> dict:
    """Over the trials in ``window`` of one experiment: mean completion time, sweeper share of the
    roles chosen, the path actions' shares and the aborted actions per trial."""
    roles = result.role_counts[window].sum(axis=(0, 1)).astype(float)
    actions = result.action_counts[window].sum(axis=(0, 1)).astype(float)
    return {"completion": result.completion_time[window].mean(), "sweeper_share": roles[1] / roles.sum(),
            "actions": actions / actions.sum(), "aborts": result.aborted_actions[window].mean()}


def run_variants(scenario_name: str, experiments: int, trials: int, window: int) -> dict:
    """Every (exploration, alpha, condition) on the study's experiments, with a progress bar:
    ``{(exploration, alpha, condition): [(first-window stats, last-window stats) per experiment]}``."""
    from tqdm import tqdm

    from social_foraging.core.scenario import place_entities
    from social_foraging.core.trainer import run_experiment
    from social_foraging.experiments.study import experiment_streams, with_exploration
    from social_foraging.experiments.study_config import StudyConfig, scenario_label
    from social_foraging.scenario_file import load_scenario
    config = StudyConfig()
    label = scenario_label(scenario_name)
    base = load_scenario(config.scenario_path(scenario_name))
    first, last = slice(0, window), slice(trials - window, trials)
    variants = [(exploration, alpha) for exploration in EXPLORATIONS for alpha in ALPHAS]
    rows: dict = {}
    jobs = [(v, c, e) for v in variants for c in CONDITIONS for e in range(experiments)]
    for (exploration, alpha), name, e in tqdm(jobs, desc="learning gain", unit="exp"):
        scenario = with_exploration(base, exploration)
        scenario = dataclasses.replace(scenario, learning=dataclasses.replace(scenario.learning, alpha=alpha))
        placement_stream, learning_stream = experiment_streams(config.seed, label, e)
        placement = place_entities(scenario, np.random.default_rng(placement_stream))
        result = run_experiment(scenario, CONDITIONS[name], placement, trials, np.random.default_rng(learning_stream))
        rows.setdefault((exploration, alpha, name), []).append((window_stats(result, first),
                                                                 window_stats(result, last)))
    return rows


def _change_line(exploration: str, name: str, data: list) -> str:
    from social_foraging.core.actions import ACTION_NAMES
    start = np.array([d[0]["completion"] for d in data])
    end = np.array([d[1]["completion"] for d in data])
    shares = np.mean([d[1]["actions"] - d[0]["actions"] for d in data], axis=0)
    top = np.argsort(-np.abs(shares))[:2]
    return (f"{exploration:<14} {name:<11} {start.mean():>9.1f} -> {end.mean():>9.1f} "
            f"{(start.mean() - end.mean()) / start.mean():>6.1%} "
            f"{np.mean([d[0]['sweeper_share'] for d in data]):>6.2f} -> "
            f"{np.mean([d[1]['sweeper_share'] for d in data]):.2f} "
            f"{np.mean([d[0]['aborts'] for d in data]):>6.1f} -> {np.mean([d[1]['aborts'] for d in data]):.1f}  "
            + ", ".join(f"{ACTION_NAMES[a]} {shares[a]:+.1%}" for a in top))


def report(rows: dict, label: str, experiments: int, trials: int, window: int) -> str:
    """The two tables of ``run_variants``' rows: first against last window at alpha = 0.99, then the
    final completion time by alpha (mean and 95 % CI over experiments)."""
    from social_foraging.experiments.stats import mean_ci
    lines = [f"\n{label}, {experiments} experiments x {trials} trials; first / last {window} trials",
             f"{'exploration':<14} {'condition':<11} {'completion (s)':>22} {'gain':>6} {'sweeper share':>15} "
             f"{'aborts/trial':>14}  largest action-share changes"]
    lines += [_change_line(exploration, name, rows[(exploration, ALPHAS[0], name)])
              for exploration in EXPLORATIONS for name in CONDITIONS]
    lines.append("\nfinal completion time (last window) by alpha, mean and 95 % CI over experiments:")
    for exploration in EXPLORATIONS:
        for name in CONDITIONS:
            cells = []
            for alpha in ALPHAS:
                ci = mean_ci(np.array([d[1]["completion"] for d in rows[(exploration, alpha, name)]]))
                cells.append(f"alpha {alpha:g}: {ci.mean:.1f} +- {ci.half_width:.1f}")
            lines.append(f"{exploration:<14} {name:<11} " + "; ".join(cells))
    return "\n".join(lines)


def learning_gain_study(scenario_name: str = "scenario_3", experiments: int = 20, trials: int = 5000,
                        window: int = 100) -> str:
    """Run every variant and return the report; InputError when the sizes leave no two windows."""
    from social_foraging.experiments.study_config import scenario_label
    if experiments < 2 or trials < 2 * window or window < 1:
        raise InputError("command line", "--experiments/--trials/--window",
                         "need at least 2 experiments and trials >= 2 x window >= 2")
    rows = run_variants(scenario_name, experiments, trials, window)
    return report(rows, scenario_label(scenario_name), experiments, trials, window)
