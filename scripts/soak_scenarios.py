"""Random valid scenarios for the soak, drawn by perturbing the paper's scenario files.

A stand-in until ``social_foraging.experiments.random_scenarios`` (the shared generator of random
valid Scenario objects) is on main: the soak and its bounded test then draw from that instead.
Every draw comes from the generator passed in, and the result goes through the scenario validator,
so it is valid by the same rules as a file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from social_foraging.core.scenario import Scenario, validate_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"
# Teams of 7+ robots deadlock in the social condition until the learning core's fix lands. The fast
# trainer (core/abstract_sim.py) can also deadlock on some smaller teams (seen with 5 and 6 robots);
# the soak reports that as a training failure, the bounded test in the suite skips such draws.
TEAM_SIZES = range(2, 7)
ENTITY_COUNTS = range(1, 51)
COALITIONS = ("blue", "red", "yellow")


def perturbed_raw(base: dict, rng: np.random.Generator) -> dict:
    """A copy of a parsed scenario file with a new team (2-6 robots of its types, random ranks,
    coalitions and kinship), 1..50 entities and a field size near the base's."""
    raw = yaml.safe_load(yaml.safe_dump(base))
    m = int(rng.integers(TEAM_SIZES.start, TEAM_SIZES.stop))
    types = sorted(raw["robot_types"])
    features = raw["social"]["features"]
    chosen = [types[int(k)] for k in rng.integers(0, len(types), size=m)]
    labels = [COALITIONS[int(k)] for k in rng.integers(0, 2 if m < 4 else 3, size=m)]
    ranks = {f: rng.permutation(m) + 1 for f in features}
    raw["robots"] = [{"id": i + 1, "type": chosen[i], "affiliation": labels[i],
                      "physical_rank": {f: int(ranks[f][i]) for f in features}} for i in range(m)]
    raw["social"]["affiliation"] = [[int(labels[i] == labels[j]) for j in range(m)] for i in range(m)]
    kin = np.round(rng.uniform(0.0, 1.0, size=(m, m)), 2)
    kin = np.triu(kin, 1) + np.triu(kin, 1).T + np.eye(m)
    raw["social"]["kinship"] = kin.tolist()
    raw["entities"]["count"] = int(rng.integers(ENTITY_COUNTS.start, ENTITY_COUNTS.stop))
    side = float(np.round(rng.uniform(0.75, 1.2) * raw["field"]["width"], 1))
    raw["field"]["width"] = raw["field"]["height"] = side
    raw["name"] = f"{raw['name']}_perturbed"
    raw["description"] = f"soak: {m} robots ({', '.join(chosen)}), {raw['entities']['count']} entities"
    return raw


def perturbed_scenario(base: Scenario | str, rng: np.random.Generator) -> Scenario:
    """A random valid Scenario near the paper scenario ``base`` (a Scenario or its name, e.g. scenario_2)."""
    name = base if isinstance(base, str) else base.name
    path = SCENARIOS / f"{name}.yaml"
    raw = perturbed_raw(yaml.safe_load(path.read_text(encoding="utf-8")), rng)
    return validate_scenario(raw, f"{path} (perturbed)")
