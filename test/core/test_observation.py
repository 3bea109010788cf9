"""The observation model: the scenario block, what a robot sees (``core.observation.observe``) and the search rule."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from social_foraging.core import kernels
from social_foraging.core import observation as ob
from social_foraging.core.scenario import FULL_OBSERVATION, scenario_content, scenario_hash, validate_scenario
from social_foraging.errors import InputError
from social_foraging.resources import shipped_scenario

RAW = yaml.safe_load(Path(shipped_scenario("scenario_2")).read_text(encoding="utf-8"))


def with_block(block) -> dict:
    raw = copy.deepcopy(RAW)
    raw["observation"] = block
    return raw


def test_paper_scenarios_are_fully_observed_and_keep_their_content():
    for k in (1, 2, 3):
        raw = yaml.safe_load(Path(shipped_scenario(f"scenario_{k}")).read_text(encoding="utf-8"))
        scenario = validate_scenario(raw, f"scenario_{k}")
        assert scenario.observation == FULL_OBSERVATION
        assert "observation" not in scenario_content(scenario)


def test_a_full_block_is_no_block_and_a_partial_one_enters_the_hash():
    plain = scenario_hash(validate_scenario(RAW, "s"))
    full = validate_scenario(with_block({"entity_range": math.inf, "memory": False}), "s")
    assert full.observation == FULL_OBSERVATION and scenario_hash(full) == plain
    partial = validate_scenario(with_block({"entity_range": 4.0}), "s")
    assert partial.observation.entity_range == 4.0 and partial.observation.robot_range == math.inf
    assert partial.observation.memory is True and partial.observation.pose_noise == 0.0
    noisy = validate_scenario(with_block({"entity_range": 4.0, "pose_noise": 0.1}), "s")
    assert len({plain, scenario_hash(partial), scenario_hash(noisy)}) == 3


@pytest.mark.parametrize("block,field,fragment", [
    ({"entity_range": 0.5}, "observation.entity_range", "must be in [1, inf] m"),
    ({"robot_range": -1}, "observation.robot_range", "must be in [0, inf] m"),
    ({"pose_noise": 2.0}, "observation.pose_noise", "must be in [0, 1] m"),
    ({"pose_noise": math.nan}, "observation.pose_noise", "got nan"),
    ({"memory": "yes"}, "observation.memory", "expected true or false"),
    ({"range": 3.0}, "observation.range", "unknown key"),
    ([1, 2], "observation", "expected a mapping"),
])
def test_bad_observation_fields_are_refused_in_one_line(block, field, fragment):
    with pytest.raises(InputError) as info:
        validate_scenario(with_block(block), "file.yaml")
    assert info.value.field == field and fragment in info.value.problem and "\n" not in str(info.value)


def world(seed=3, n=40, m=6):
    rng = np.random.default_rng(seed)
    entity_xy = rng.uniform(-10.0, 10.0, (n, 2))
    state = rng.integers(0, 4, n)
    partner = np.full(n, -1, dtype=np.int64)
    poses = np.column_stack([rng.uniform(-10.0, 10.0, (m, 2)), rng.uniform(-3.0, 3.0, m)])
    return poses, entity_xy, state, partner


def test_plain_and_compiled_observe_know_and_draw_the_same():
    poses, entity_xy, state, partner = world()
    outcomes = []
    for kernel_set in (kernels.plain(), kernels.fast()):
        memory = ob.new_memory(len(entity_xy), poses)
        rng = np.random.default_rng(11)
        for observer in (0, 1, 0):
            kernel_set.observe(poses, entity_xy, state, partner, observer, 6.0, 5.0, 0.3, 0.4, True, rng, *memory)
        outcomes.append(([a.copy() for a in memory], rng.random()))
    (first, next_a), (second, next_b) = outcomes
    assert all(np.array_equal(a, b) for a, b in zip(first, second)) and next_a == next_b


def test_what_a_robot_sees_within_range_reach_and_memory():
    poses, entity_xy, state, partner = world()
    observer, view, reach, noise = 2, 6.0, 0.4, 0.3
    memory = ob.new_memory(len(entity_xy), poses)
    known, known_xy = memory[0], memory[1]
    entity_xy[0] = poses[observer, :2] + (0.3, 0.0)          # within grip reach, lying
    state[0] = ob.LYING_SINGLE
    kernels.plain().observe(poses, entity_xy, state, partner, observer, view, view, noise, reach, True,
                            np.random.default_rng(0), *memory)
    distance = np.hypot(*(entity_xy - poses[observer, :2]).T)
    lying = state <= ob.LYING_CLUSTERED
    assert np.array_equal(known, lying & (distance <= view))
    assert np.array_equal(known_xy[0], entity_xy[0])                      # exact within grip reach
    far_seen = known & (distance > reach)
    assert far_seen.any() and not np.allclose(known_xy[far_seen], entity_xy[far_seen])
    # The robot drives away: with memory it keeps what it saw; without, it forgets it.
    moved = poses.copy()
    moved[observer, :2] = poses[observer, :2] + 100.0
    kept = [a.copy() for a in memory]
    kernels.plain().observe(moved, entity_xy, state, partner, observer, view, view, noise, reach, True,
                            np.random.default_rng(1), *kept)
    assert np.array_equal(kept[0], known) and np.array_equal(kept[1], known_xy)
    forgot = [a.copy() for a in memory]
    kernels.plain().observe(moved, entity_xy, state, partner, observer, view, view, noise, reach, False,
                            np.random.default_rng(1), *forgot)
    assert not forgot[0].any()


def test_a_remembered_entity_taken_meanwhile_is_forgotten_when_its_place_comes_into_view():
    poses, entity_xy, state, partner = world(n=1, m=2)
    poses[0, :2] = (0.0, 0.0)
    entity_xy[0] = (3.0, 0.0)
    state[0] = ob.LYING_SINGLE
    memory = ob.new_memory(1, poses)
    args = (2.0, math.inf, 0.0, 0.3, True, np.random.default_rng(0))
    poses[0, :2] = (2.0, 0.0)
    kernels.plain().observe(poses, entity_xy, state, partner, 0, *args, *memory)
    assert memory[0][0]
    poses[0, :2] = (-5.0, 0.0)                  # out of view: remembered, even after someone takes it
    state[0] = 2
    entity_xy[0] = (8.0, 8.0)
    kernels.plain().observe(poses, entity_xy, state, partner, 0, *args, *memory)
    assert memory[0][0] and np.array_equal(memory[1][0], (3.0, 0.0))
    poses[0, :2] = (1.5, 0.0)                   # its believed place in view, nothing there
    kernels.plain().observe(poses, entity_xy, state, partner, 0, *args, *memory)
    assert not memory[0][0]


def test_without_noise_observing_draws_nothing():
    poses, entity_xy, state, partner = world()
    rng = np.random.default_rng(5)
    before = copy.deepcopy(rng.bit_generator.state)
    kernels.fast().observe(poses, entity_xy, state, partner, 0, 4.0, 4.0, 0.0, 0.4, True, rng,
                           *ob.new_memory(len(entity_xy), poses))
    assert rng.bit_generator.state == before


@pytest.mark.parametrize("view,width,height", [(2.0, 20.0, 20.0), (1.0, 13.0, 7.0), (8.0, 40.0, 20.0)])
def test_a_searcher_looks_at_every_cell_within_a_bounded_number_of_legs(view, width, height):
    columns, rows = ob.search_grid_shape(width, height, view)
    last_seen = np.full(columns * rows, -np.inf)
    point = np.zeros(2)
    x, y, now = 0.0, 0.0, 0.0
    kernel_set = kernels.fast()
    legs = 0
    while np.isinf(last_seen).any():
        kernel_set.mark_seen(last_seen, columns, rows, width, height, x, y, view, now)
        kernel_set.search_leg(last_seen, columns, rows, width, height, x, y, view, point)
        assert math.hypot(point[0] - x, point[1] - y) <= view + 1e-9
        x, y = point
        now += 1.0
        legs += 1
        # A tour of the cells, each reached in at most (diagonal / leg) legs, bounds the search.
        assert legs <= columns * rows * (math.hypot(width, height) / view + 2)
