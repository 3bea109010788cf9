"""The policy a team runs: the one given, the cached one, or one trained now with the fast trainer.

The cache is ``<results>/policies/``; a cached file is reused only when it loads for the scenario.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.policy_table import PolicyTables, load_policy, save_policy, tables_from_result
from social_foraging.core.scenario import Scenario, experiment_placement
from social_foraging.core.trainer import CONDITIONS, Condition, run_experiment
from social_foraging.errors import InputError
from social_foraging.team.options import TeamOptions


def load_team_policy(path: Path, scenario: Scenario) -> PolicyTables:
    """The policy file's tables for this scenario (InputError naming the file when they do not fit)."""
    return load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario))


def policy_cache_path(scenario: Scenario, options: TeamOptions) -> Path:
    """Where the trained policy of (scenario, seed, condition, training length) is cached."""
    return (options.results_root() / "policies"
            / f"{scenario.name}_seed{options.seed}_{options.condition}_{options.train_trials}.npz")


def ensure_policy(scenario: Scenario, options: TeamOptions, say=print) -> tuple[Path, PolicyTables, bool]:
    """The policy to run, loaded once: the given file, the cached one, or one trained now (and cached).

    Returns its path, its tables and whether it was trained now.
    """
    if options.policy is not None:
        return Path(options.policy), load_team_policy(Path(options.policy), scenario), False
    path = policy_cache_path(scenario, options)
    if path.is_file():
        try:
            return path, load_team_policy(path, scenario), False
        except InputError:
            say(f"cached policy {path} is unreadable; training a new one")
    say(f"no policy given: training one with the fast trainer ({options.train_trials} trials on the "
        f"experiment's placement, seed {options.seed}); cached at {path}")
    train_policy(scenario, CONDITIONS[options.condition](), options.seed, options.train_trials, path)
    return path, load_team_policy(path, scenario), True


def train_policy(scenario: Scenario, condition: Condition, seed: int, trials: int, path: Path) -> Path:
    """Train the tables of experiment ``seed`` (its placement, its generator) with the fast trainer and
    save them to ``path`` atomically."""
    result = run_experiment(scenario, condition, experiment_placement(scenario, seed), trials,
                            np.random.default_rng(seed))
    save_policy(path, tables_from_result(scenario, condition, result))
    return path
