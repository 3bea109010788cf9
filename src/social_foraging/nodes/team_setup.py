"""What every team process derives the same way from the one scenario file and the experiment seed.

world_sim, each robot node and run_team must agree on the entity placement of an experiment; they
all compute it here from (scenario, seed), so no copy of it travels between processes.
"""

from __future__ import annotations

import numpy as np

from social_foraging.core.scenario import Scenario, place_entities
from social_foraging.errors import InputError
from social_foraging.scenario_file import load_scenario

# The rclpy executors a team node can be spun by (nodes/spin.py); run_team validates against this
# without importing rclpy.
EXECUTORS = ("single_threaded", "events")

EXIT_CRASH = 70       # a node ended by an unexpected exception (sysexits EX_SOFTWARE); run_team names it


def check_executor(source: str, kind: str) -> str:
    """``kind`` when it names one of EXECUTORS; otherwise InputError naming ``source`` and ``executor``."""
    if kind not in EXECUTORS:
        raise InputError(source, "executor", f"must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    return kind


def load_team_scenario(path: str) -> Scenario:
    """Load and validate a scenario file (InputError naming file and field when it is wrong)."""
    if not path:
        raise InputError("parameters", "scenario_file", "not set")
    return load_scenario(path)


def experiment_placement(scenario: Scenario, seed: int) -> np.ndarray:
    """The experiment's entity positions, shape (n, 2), kept for all its trials (Sec. IV)."""
    return place_entities(scenario, np.random.default_rng(int(seed)))
