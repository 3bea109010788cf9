"""Random valid scenarios and the committed team_<m> family."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from social_foraging.core.scenario import place_entities, validate_scenario
from social_foraging.core.trainer import start_positions
from social_foraging.experiments.random_scenarios import SCENARIO_3_DENSITY, random_scenario_dict
from social_foraging.scenario_file import load_scenario

REPO = Path(__file__).resolve().parents[2]


@settings(derandomize=True, deadline=None, database=None, max_examples=60)
@given(st.integers(0, 2 ** 32 - 1))
def test_random_scenarios_are_valid_placeable_and_start_clear(seed):
    rng = np.random.default_rng(seed)
    raw = random_scenario_dict(rng)
    scenario = validate_scenario(raw, "random")
    assert 1 <= scenario.n_robots <= 50 and 1 <= scenario.entities.count <= 200
    assert place_entities(scenario, rng).shape == (scenario.entities.count, 2)
    starts = start_positions(scenario)
    radii = np.array([scenario.robot_type(i).radius for i in range(scenario.n_robots)])
    gaps = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1)) - (radii[:, None] + radii[None])
    assert np.all(gaps[~np.eye(len(radii), dtype=bool)] >= -1e-9)      # nobody overlaps at the start


def test_team_files_are_the_generator_s_and_keep_scenario_3_density():
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "make_team_scenarios.py"), "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for m in (2, 5, 10, 20, 50):
        scenario = load_scenario(REPO / "config" / "scenarios" / f"team_{m}.yaml")
        assert scenario.n_robots == m and scenario.entities.count == 4 * m
        free = scenario.field.width * scenario.field.height - np.pi * scenario.field.home_radius ** 2
        assert abs(scenario.entities.count / free - SCENARIO_3_DENSITY) < 0.1 * SCENARIO_3_DENSITY
