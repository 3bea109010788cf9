"""The policy a team runs: the one given, the cached one, or one trained now with the fast trainer.

A policy follows its scenario: a given file trained on other content of the scenario (its
``scenario_hash``) is refused unless ``--force-policy``; the cache ``<results>/policies/`` is keyed by the
scenario's name, seed, condition and training length and by ``policy_cache_key`` (the scenario's content
and the kernels' sources), and a cached file is reused only when it records that content.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.condition import CONDITIONS, Condition
from social_foraging.core.policy_table import (PolicyTables, check_trained_on, load_policy, policy_cache_key,
                                               save_policy, tables_from_result)
from social_foraging.core.scenario import Scenario, experiment_placement, scenario_hash
from social_foraging.core.trainer import run_experiment
from social_foraging.errors import InputError
from social_foraging.team.options import TeamOptions


def load_team_policy(path: Path, scenario: Scenario) -> PolicyTables:
    """The policy file's tables for this scenario (InputError naming the file when they do not fit)."""
    return load_policy(path, scenario_name=scenario.name, encoding=state_encoding(scenario))


def _cache_stem(scenario: Scenario, options: TeamOptions) -> str:
    return f"{scenario.name}_seed{options.seed}_{options.condition}_{options.train_trials}"


def policy_cache_path(scenario: Scenario, options: TeamOptions) -> Path:
    """Where the trained policy of (scenario content, seed, condition, training length, kernels) is cached."""
    return options.results_root() / "policies" / f"{_cache_stem(scenario, options)}_{policy_cache_key(scenario)}.npz"


def _cached(path: Path, scenario: Scenario, options: TeamOptions) -> tuple[PolicyTables | None, str]:
    """The cached tables at ``path`` when they are this scenario's, else None and why they are not."""
    if not path.is_file():
        stem = _cache_stem(scenario, options)
        others = path.parent.is_dir() and any(path.parent.glob(f"{stem}*.npz"))
        return None, (f"the cached {stem} policies were trained on other content of {scenario.name} or by other "
                      f"kernels" if others else "none is cached")
    try:
        policy = load_team_policy(path, scenario)
    except InputError as error:
        return None, f"the cached policy is unreadable ({error.problem})"
    if policy.scenario_hash != scenario_hash(scenario):
        return None, "the cached policy does not record this scenario's content"
    return policy, ""


def ensure_policy(scenario: Scenario, options: TeamOptions, say=print) -> tuple[Path, PolicyTables, bool]:
    """The policy to run, loaded once: the given file, the cached one, or one trained now (and cached).

    Returns its path, its tables and whether it was trained now. A given file of other scenario
    content is an InputError unless ``options.force_policy``; its warnings are said.
    """
    if options.policy is not None:
        path = Path(options.policy)
        policy = load_team_policy(path, scenario)
        warning = check_trained_on(policy, scenario_hash(scenario), str(path), options.force_policy)
        if warning:
            say(f"warning: {warning}")
        return path, policy, False
    path = policy_cache_path(scenario, options)
    policy, why = _cached(path, scenario, options)
    if policy is not None:
        return path, policy, False
    say(f"no policy given and {why}: training one for {scenario.name} (scenario hash "
        f"{scenario_hash(scenario)[:12]}) with the fast trainer ({options.train_trials} trials on the experiment's "
        f"placement, seed {options.seed}); cached at {path}")
    train_policy(scenario, CONDITIONS[options.condition](), options.seed, options.train_trials, path)
    return path, load_team_policy(path, scenario), True


def train_policy(scenario: Scenario, condition: Condition, seed: int, trials: int, path: Path) -> Path:
    """Train the tables of experiment ``seed`` (its placement, its generator) with the fast trainer and
    save them to ``path`` atomically."""
    result = run_experiment(scenario, condition, experiment_placement(scenario, seed), trials,
                            np.random.default_rng(seed))
    save_policy(path, tables_from_result(scenario, condition, result))
    return path
