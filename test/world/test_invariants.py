"""The world's physical invariants: the push-end crash's regression, the checking mode's errors, and a
bounded soak (hypothesis over paper and random valid scenarios and seeds) in the suite."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from social_foraging.core.policy_table import load_policy
from social_foraging.core.abstract_state import state_encoding
from social_foraging.experiments.random_scenarios import random_scenario
from social_foraging.core.scenario import experiment_placement
from social_foraging.team.in_process import agents_acting_on, run_local_team
from social_foraging.scenario_file import load_scenario
from social_foraging.core.condition import CONDITIONS
from social_foraging.team.policy import train_policy
from social_foraging.world.invariants import InvariantViolation
from social_foraging.world.physics_world import CARRIED, CLUSTERED, start_poses, world_from_scenario
from social_foraging.world.sequencer import WorldSequencer

REPO = Path(__file__).resolve().parents[2]

SCENARIOS = REPO / "config" / "scenarios"
S_P1 = 4   # an S_P1 of scenario 2


@pytest.fixture(scope="module")
def scenario_2():
    return load_scenario(SCENARIOS / "scenario_2.yaml")


def test_push_end_while_letting_go_is_refused_and_the_cluster_forms(scenario_2):
    # The cause of issue 11's KeyError: 0: a sweeper's push_end arriving during the release time after
    # the single reached its partner ended the push, and the release then ended it a second time.
    world = world_from_scenario(scenario_2, 0.05)
    poses = np.array([[-8.0 + 2 * k, -8.0, 0.0] for k in range(5)])
    poses[S_P1 - 1] = [0.0, 5.0, 0.0]
    world.reset(np.array([[0.45, 5.0], [2.0, 5.0]]), poses)
    assert world.request_push_start(S_P1, 1) is None
    world.set_command(S_P1, 1.0, 0.0)
    world.step(1.5)
    for _ in range(200):
        world.step(0.05)
        if world.robots[S_P1].pending is not None:
            break
    assert world.robots[S_P1].pending[0] == "cluster" and world.pushing(S_P1) == 1
    refused = world.request_push_end(S_P1)
    assert refused is not None and refused.detail == "already letting go"
    events = world.step(2.0)
    assert [e.kind for e in events] == ["clustered"] and world.pushing(S_P1) == 0
    assert {e.state for e in world.entity_views()} == {CLUSTERED}


def test_entity_id_zero_is_refused(scenario_2):
    world = world_from_scenario(scenario_2, 0.05)
    with pytest.raises(ValueError, match="positive"):
        world.reset(np.array([[3.0, 3.0], [5.0, 5.0]]), start_poses(scenario_2), entity_ids=[0, 1])


@pytest.mark.slow
def test_the_default_seed_runs_six_trials_without_a_crash(scenario_2, tmp_path):
    # The reproduction: scenario 2, seed 0, its 10,000-trial tables; trial 4 used to crash.
    policy = train_policy(scenario_2, CONDITIONS["social"](), 0, 10000, tmp_path / "policy.npz")
    tables = load_policy(policy, scenario_name=scenario_2.name, encoding=state_encoding(scenario_2))
    run = run_local_team(scenario_2, experiment_placement(scenario_2, 0), agents_acting_on(scenario_2, tables, 0), 6)
    assert [r.completed for r in run.records] == [True] * 6


def test_a_broken_invariant_is_named_with_trial_and_tick(scenario_2):
    sequencer = WorldSequencer(scenario_2, experiment_placement(scenario_2, 0), 1, check_invariants=True)
    sequencer.begin()
    for _ in range(3):
        sequencer.advance({}, {})
    world = sequencer.world
    world.entities[2].state = CARRIED            # carried, but no robot holds it
    with pytest.raises(InvariantViolation) as caught:
        sequencer.advance({}, {})
    assert caught.value.invariant == "one state" and caught.value.tick == 4 and caught.value.trial_index == 0
    assert "trial 0 at tick 4" in str(caught.value)


@pytest.mark.parametrize("breakage, invariant", [
    (lambda w: w.robots[1].carried.extend([1, 2, 3]), "capacity"),
    (lambda w: setattr(w.entities[1].body, "position", (math.nan, 0.0)), "no NaN"),
    (lambda w: setattr(w.entities[1].body, "position", (1e3, 0.0)), "inside the field"),
    (lambda w: setattr(w.robots[4], "pushing", 3), "one pusher"),
])
def test_each_invariant_has_its_name(scenario_2, breakage, invariant):
    sequencer = WorldSequencer(scenario_2, experiment_placement(scenario_2, 0), 1, check_invariants=True)
    sequencer.begin()
    breakage(sequencer.world)
    with pytest.raises(InvariantViolation) as caught:
        sequencer.check()
    assert caught.value.invariant == invariant


def test_the_suite_runs_the_sequencer_in_checking_mode(scenario_2):
    assert WorldSequencer(scenario_2, experiment_placement(scenario_2, 0), 1).check_invariants


@pytest.mark.slow
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(base=st.sampled_from([1, 2, 3]), seed=st.integers(0, 10_000), random_team=st.booleans())
def test_bounded_soak_keeps_every_invariant(tmp_path_factory, base, seed, random_team):
    # A short version of scripts/soak.py: a few trials per drawn (scenario, seed), checked every tick;
    # random teams (1-10 robots, 1-40 entities) from the shared generator, as the soak draws them.
    scenario = load_scenario(SCENARIOS / f"scenario_{base}.yaml")
    if random_team:
        scenario = random_scenario(np.random.default_rng(seed), robots=(1, 10), entities=(1, 40))
    policy = train_policy(scenario, CONDITIONS["social"](), seed, 300, tmp_path_factory.mktemp("soak") / "p.npz")
    tables = load_policy(policy, scenario_name=scenario.name, encoding=state_encoding(scenario))
    run = run_local_team(scenario, experiment_placement(scenario, seed), agents_acting_on(scenario, tables, seed), 2,
                         trial_timeout=900.0)
    assert len(run.records) == 2 and all(r.completed for r in run.records)
