"""Random valid scenarios, and the family of teams beyond the paper's five robots.

``random_scenario_dict(rng, ...)`` draws a scenario mapping in the scenario-file format (so it can be
written as YAML and loaded by any tool): 1-50 robots of both types in any mix, 1-200 entities, random
physical ranks, role weights, affiliations (coalitions) and kinship, a field sized for the entity
density and a home disc large enough for the team to start on its rim. Every robot type picks, so
every such team can clear the field. ``team_scenario_dict(m)`` is the deterministic family of
``config/scenarios/team_<m>.yaml``: scenario 3's entity density and scenario 2's four entities per
robot, three P2 for every two S_P1 as in the paper.
"""

from __future__ import annotations

import math

import numpy as np

from social_foraging.core.scenario import Scenario, validate_scenario

FEATURES = ("mobility", "sensing", "capacity")
ROBOT_TYPES = {
    "P2": {"capacity": 2, "can_sweep": False, "radius": 0.25, "speed": 0.5, "carry_speed": 0.4,
           "grip_time": 2.0, "release_time": 1.0},
    "S_P1": {"capacity": 1, "can_sweep": True, "radius": 0.2, "speed": 0.6, "carry_speed": 0.5,
             "sweep_speed": 0.4, "grip_time": 1.5, "release_time": 1.0},
}
ENTITIES = {"radius": 0.1, "min_spacing": 0.8, "cluster_distance": 0.3}
LEARNING = {"alpha": 0.99, "gamma": 0.9, "temporal_weight": 1.0e-6,
            "temperature": {"initial": 5.0, "final": 0.05, "decay_trials": 2000},
            "exploration": {"initial": 0.2, "final": 0.01, "decay_trials": 2000}}
SCENARIO_3_DENSITY = 50 / 400.0      # entities per m^2 (50 on a 20 m x 20 m field)
ENTITIES_PER_ROBOT = 4               # scenario 2: 20 entities for 5 robots
START_SPACING = 0.6                  # m of home rim per robot: the widest robot (P2, 0.5 m) and a gap


def home_radius_for(m: int) -> float:
    """The paper's 1.5 m home disc, grown so that m robots start on its rim without touching."""
    return max(1.5, m * START_SPACING / (2.0 * math.pi))


def field_side_for(n: int, m: int, density: float) -> float:
    """Side of a square field holding n entities at ``density`` outside the team's home disc."""
    home = home_radius_for(m)
    side = math.sqrt(n / density + math.pi * home ** 2)
    return round(max(side, 2.0 * home + 4.0), 1)


def _scenario(name: str, description: str, types: list[str], side: float, n: int, ranks: np.ndarray,
              role_weights: dict, coalition: list[int], kinship: np.ndarray) -> dict:
    m = len(types)
    labels = [f"coalition_{c}" for c in coalition]
    return {
        "schema_version": 1, "name": name, "description": description,
        "field": {"width": side, "height": side, "home": {"x": 0.0, "y": 0.0, "radius": round(home_radius_for(m), 3)}},
        "entities": {"count": int(n), **ENTITIES},
        "robot_types": {t: dict(ROBOT_TYPES[t]) for t in sorted(set(types))},
        "robots": [{"id": i + 1, "type": types[i], "affiliation": labels[i],
                    "physical_rank": {f: int(ranks[k, i]) for k, f in enumerate(FEATURES)}} for i in range(m)],
        "social": {"features": list(FEATURES), "role_weights": role_weights,
                   "affiliation": [[int(coalition[i] == coalition[j]) for j in range(m)] for i in range(m)],
                   "kinship": [[float(kinship[i, j]) for j in range(m)] for i in range(m)],
                   "leader_reward_weight": 0.2, "leader_radius": 3.0},
        "learning": {k: (dict(v) if isinstance(v, dict) else v) for k, v in LEARNING.items()},
    }


def random_scenario_dict(rng: np.random.Generator, robots: tuple[int, int] = (1, 50),
                         entities: tuple[int, int] = (1, 200), name: str = "random") -> dict:
    """A random valid scenario mapping (see module docstring); bounds are inclusive."""
    m = int(rng.integers(robots[0], robots[1] + 1))
    n = int(rng.integers(entities[0], entities[1] + 1))
    share_p2 = rng.uniform(0.0, 1.0)
    types = ["P2" if rng.random() < share_p2 else "S_P1" for _ in range(m)]
    ranks = np.array([rng.permutation(m) + 1 for _ in FEATURES])
    role_weights = {role: {f: round(float(w), 3) for f, w in zip(FEATURES, rng.dirichlet(np.ones(len(FEATURES))))}
                    for role in ("picker", "sweeper")}
    for weights in role_weights.values():
        weights[FEATURES[0]] = round(weights[FEATURES[0]] + 0.01, 3)    # never all zero after rounding
    coalition = rng.integers(0, int(rng.integers(1, max(1, m // 2) + 1)), size=m).tolist()
    kinship = np.round(rng.uniform(0.0, 1.0, size=(m, m)), 2)
    kinship = np.triu(kinship, 1) + np.triu(kinship, 1).T + np.eye(m)
    density = rng.uniform(0.3, 1.0) * SCENARIO_3_DENSITY
    return _scenario(name, f"random team: {m} robots, {n} entities", types, field_side_for(n, m, density), n, ranks,
                     role_weights, coalition, kinship)


def random_scenario(rng: np.random.Generator, **bounds) -> Scenario:
    """A random valid ``Scenario`` (``random_scenario_dict`` validated)."""
    return validate_scenario(random_scenario_dict(rng, **bounds), "random scenario")


def team_scenario_dict(m: int, n: int | None = None) -> dict:
    """The team of m robots beyond the paper (``config/scenarios/team_<m>.yaml``), deterministic.

    Three P2 for every two S_P1 (scenario 2's mix), 4 m entities at scenario 3's density, ranks
    and coalitions as in the paper's scenarios: P2 lead the picker ranks, S_P1 the mobility ranks,
    first-order coalitions of three (Sec. I: "two to three individuals"), kinship 0.5 within a
    coalition and 0.1 across.
    """
    n_s_p1 = max(1, round(m * 2 / 5)) if m > 1 else 0
    types = ["P2"] * (m - n_s_p1) + ["S_P1"] * n_s_p1
    order = np.arange(m)
    mobility = np.concatenate([order[m - n_s_p1:], order[:m - n_s_p1]])     # S_P1 most mobile
    ranks = np.empty((len(FEATURES), m), dtype=int)
    ranks[0, mobility] = order + 1
    ranks[1] = order + 1
    ranks[2] = order + 1
    coalition = [i // 3 for i in range(m)]
    kinship = np.array([[1.0 if i == j else (0.5 if coalition[i] == coalition[j] else 0.1) for j in range(m)]
                        for i in range(m)])
    role_weights = {"picker": {"mobility": 0.3, "sensing": 0.2, "capacity": 0.5},
                    "sweeper": {"mobility": 0.7, "sensing": 0.3, "capacity": 0.0}}
    n = ENTITIES_PER_ROBOT * m if n is None else n
    name = f"team_{m}" if n == ENTITIES_PER_ROBOT * m else f"team_{m}_{n}"
    return _scenario(name, f"{m - n_s_p1} P2 and {n_s_p1} S_P1 robots, {n} entities at scenario 3's "
                     f"density", types, field_side_for(n, m, SCENARIO_3_DENSITY), n, ranks, role_weights,
                     coalition, kinship)
