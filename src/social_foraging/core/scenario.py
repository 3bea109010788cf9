"""Scenario description: frozen dataclasses and the validator that builds them from a plain dict.

A scenario names the field, the entities, the robot types, the robots with their physical ranks
(Fig. 2, physical level), the social relations (association level) and the learning parameters
(Table I). ``validate_scenario`` checks every field and raises
``InputError(source, "<dotted.field>", "<problem>")`` on the first problem found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from social_foraging.errors import InputError

SCHEMA_VERSION = 1
KNOWN_ROBOT_TYPES = ("P2", "S_P1")
ROLE_NAMES = ("picker", "sweeper")


@dataclass(frozen=True)
class FieldSpec:
    """Rectangular field centred on the home disc (map frame)."""

    width: float
    height: float
    home_x: float
    home_y: float
    home_radius: float


@dataclass(frozen=True)
class EntitySpec:
    """Number and geometry of the foraging entities."""

    count: int
    radius: float
    min_spacing: float
    cluster_distance: float


@dataclass(frozen=True)
class RobotTypeSpec:
    """Capabilities of one robot type; speeds in m/s, times in s."""

    name: str
    capacity: int
    can_sweep: bool
    radius: float
    speed: float
    carry_speed: float
    sweep_speed: float
    grip_time: float
    release_time: float


@dataclass(frozen=True)
class RobotSpec:
    """One robot: id (1..m), type name, affiliation label and physical rank per feature (1 = best)."""

    id: int
    type: str
    affiliation: str
    physical_rank: Mapping[str, int]


@dataclass(frozen=True)
class SocialSpec:
    """Association level of Fig. 2: role weights over physical features and relational matrices.

    ``affiliation`` and ``kinship`` are m x m tuples in the order of ``Scenario.robots``.
    ``leader_reward_weight`` and ``leader_radius`` parameterise the leader-follower path reward
    (see ``docs/model.md``).
    """

    features: tuple[str, ...]
    role_weights: Mapping[str, Mapping[str, float]]
    affiliation: tuple[tuple[int, ...], ...]
    kinship: tuple[tuple[float, ...], ...]
    leader_reward_weight: float
    leader_radius: float


@dataclass(frozen=True)
class ScheduleSpec:
    """A value decaying geometrically from ``initial`` to ``final`` over ``decay_trials`` trials."""

    initial: float
    final: float
    decay_trials: int

    def at(self, trial_index: int) -> float:
        """Value at a 0-based trial index (constant ``final`` after ``decay_trials``)."""
        return schedule_value(self.initial, self.final, self.decay_trials, trial_index)


@dataclass(frozen=True)
class LearningSpec:
    """Learning parameters (Table I defaults alpha = 0.99, gamma = 0.9)."""

    alpha: float
    gamma: float
    temporal_weight: float
    temperature: ScheduleSpec
    exploration: ScheduleSpec


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``robots`` are ordered by id."""

    schema_version: int
    name: str
    description: str
    field: FieldSpec
    entities: EntitySpec
    robot_types: Mapping[str, RobotTypeSpec]
    robots: tuple[RobotSpec, ...]
    social: SocialSpec
    learning: LearningSpec

    @property
    def n_robots(self) -> int:
        """Team size m."""
        return len(self.robots)

    def robot_type(self, robot_index: int) -> RobotTypeSpec:
        """Type spec of the robot at 0-based position ``robot_index`` in ``robots``."""
        return self.robot_types[self.robots[robot_index].type]

    def count_of_type(self, type_name: str) -> int:
        """Number of robots of a type in the team."""
        return sum(1 for robot in self.robots if robot.type == type_name)


def schedule_value(initial: float, final: float, decay_trials: int, trial_index: int) -> float:
    """Geometric interpolation initial -> final over decay_trials (final when either is 0)."""
    if decay_trials <= 0 or trial_index >= decay_trials:
        return final
    if initial <= 0.0 or final <= 0.0:
        fraction = trial_index / decay_trials
        return initial + (final - initial) * fraction
    return initial * (final / initial) ** (trial_index / decay_trials)


class _Reader:
    """Typed access to one mapping of the raw scenario, naming fields in errors."""

    def __init__(self, source: str, raw: Any, prefix: str) -> None:
        self.source = source
        self.prefix = prefix
        if not isinstance(raw, Mapping):
            raise InputError(source, prefix or "<root>", f"expected a mapping, got {type(raw).__name__}")
        self.raw = raw

    def name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def only(self, *known: str) -> None:
        """Reject keys outside ``known`` (a typo must not silently fall back to a default)."""
        for key in self.raw:
            if key not in known:
                raise InputError(self.source, self.name(str(key)),
                                 f"unknown key '{key}' (known: {', '.join(known)})")

    def has(self, key: str) -> bool:
        return key in self.raw

    def get(self, key: str) -> Any:
        if key not in self.raw:
            raise InputError(self.source, self.name(key), "missing")
        return self.raw[key]

    def sub(self, key: str) -> "_Reader":
        return _Reader(self.source, self.get(key), self.name(key))

    def number(self, key: str, *, minimum: float | None = None, positive: bool = False,
               default: float | None = None) -> float:
        if default is not None and key not in self.raw:
            return float(default)
        value = self.get(key)
        return check_number(self.source, self.name(key), value, minimum=minimum, positive=positive)

    def integer(self, key: str, *, minimum: int | None = None) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(self.source, self.name(key), f"expected an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise InputError(self.source, self.name(key), f"must be >= {minimum}, got {value}")
        return int(value)

    def boolean(self, key: str) -> bool:
        value = self.get(key)
        if not isinstance(value, bool):
            raise InputError(self.source, self.name(key), f"expected true or false, got {value!r}")
        return value

    def text(self, key: str, default: str | None = None) -> str:
        if default is not None and key not in self.raw:
            return default
        value = self.get(key)
        if not isinstance(value, str) or not value:
            raise InputError(self.source, self.name(key), f"expected a non-empty string, got {value!r}")
        return value


def check_number(source: str, field: str, value: Any, *, minimum: float | None = None,
                 positive: bool = False) -> float:
    """Return ``value`` as a finite float or raise InputError naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, field, f"expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise InputError(source, field, f"must be finite, got {value!r}")
    if positive and number <= 0.0:
        raise InputError(source, field, f"must be > 0, got {value!r}")
    if minimum is not None and number < minimum:
        raise InputError(source, field, f"must be >= {minimum}, got {value!r}")
    return number


def _matrix(source: str, field: str, raw: Any, m: int) -> tuple[tuple[float, ...], ...]:
    if not isinstance(raw, list) or len(raw) != m:
        got = len(raw) if isinstance(raw, list) else type(raw).__name__
        raise InputError(source, field, f"expected {m} rows (one per robot), got {got}")
    rows = []
    for i, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != m:
            got = len(row) if isinstance(row, list) else type(row).__name__
            raise InputError(source, f"{field}[{i}]", f"expected {m} columns (one per robot), got {got}")
        rows.append(tuple(check_number(source, f"{field}[{i}][{j}]", v) for j, v in enumerate(row)))
    return tuple(rows)


def _schedule(reader: _Reader, key: str) -> ScheduleSpec:
    sub = reader.sub(key)
    sub.only("initial", "final", "decay_trials")
    initial = sub.number("initial", minimum=0.0)
    final = sub.number("final", minimum=0.0)
    decay = sub.integer("decay_trials", minimum=0)
    return ScheduleSpec(initial, final, decay)


def _field(root: _Reader) -> FieldSpec:
    field = root.sub("field")
    field.only("width", "height", "home")
    width = field.number("width", positive=True)
    height = field.number("height", positive=True)
    home = field.sub("home")
    home.only("x", "y", "radius")
    home_x = home.number("x")
    home_y = home.number("y")
    home_radius = home.number("radius", positive=True)
    if abs(home_x) > 1e-9 or abs(home_y) > 1e-9:
        raise InputError(root.source, "field.home", "the home disc must be at the map origin (x = y = 0)")
    if 2.0 * home_radius >= min(width, height):
        raise InputError(root.source, "field.home.radius", "home disc does not fit inside the field")
    return FieldSpec(width, height, home_x, home_y, home_radius)


def _entities(root: _Reader, field: FieldSpec) -> EntitySpec:
    ent = root.sub("entities")
    ent.only("count", "radius", "min_spacing", "cluster_distance")
    count = ent.integer("count", minimum=1)
    radius = ent.number("radius", positive=True)
    min_spacing = ent.number("min_spacing", positive=True)
    cluster_distance = ent.number("cluster_distance", positive=True)
    if cluster_distance < 2.0 * radius:
        raise InputError(root.source, "entities.cluster_distance",
                         f"must be >= 2 * radius = {2.0 * radius} (entities cannot overlap)")
    if min_spacing <= cluster_distance:
        raise InputError(root.source, "entities.min_spacing",
                         f"must exceed cluster_distance = {cluster_distance} (no cluster at t = 0)")
    free_area = field.width * field.height - math.pi * field.home_radius ** 2
    # Random sequential packing of discs of diameter min_spacing jams near 55 % coverage; stay well below.
    needed = count * math.pi * (min_spacing / 2.0) ** 2
    if needed > 0.35 * free_area:
        raise InputError(root.source, "entities.count",
                         f"{count} entities with min_spacing {min_spacing} m do not fit in the field")
    return EntitySpec(count, radius, min_spacing, cluster_distance)


def _robot_types(root: _Reader) -> dict[str, RobotTypeSpec]:
    types_reader = root.sub("robot_types")
    result: dict[str, RobotTypeSpec] = {}
    for name in types_reader.raw:
        if name not in KNOWN_ROBOT_TYPES:
            raise InputError(root.source, f"robot_types.{name}",
                             f"unknown robot type '{name}' (known: {', '.join(KNOWN_ROBOT_TYPES)})")
        spec = types_reader.sub(name)
        spec.only("capacity", "can_sweep", "radius", "speed", "carry_speed", "sweep_speed", "grip_time",
                  "release_time")
        capacity = spec.integer("capacity", minimum=1)
        expected_capacity = 2 if name == "P2" else 1
        if capacity != expected_capacity:
            raise InputError(root.source, spec.name("capacity"),
                             f"{name} carries {expected_capacity} (paper Sec. III.B), got {capacity}")
        can_sweep = spec.boolean("can_sweep")
        if can_sweep != (name == "S_P1"):
            raise InputError(root.source, spec.name("can_sweep"),
                             f"only S_P1 can sweep (paper Sec. III.B); {name} has can_sweep={can_sweep}")
        speed = spec.number("speed", positive=True)
        sweep_speed = spec.number("sweep_speed", positive=True) if can_sweep else spec.number(
            "sweep_speed", positive=True, default=speed)
        result[name] = RobotTypeSpec(
            name=name, capacity=capacity, can_sweep=can_sweep,
            radius=spec.number("radius", positive=True), speed=speed,
            carry_speed=spec.number("carry_speed", positive=True), sweep_speed=sweep_speed,
            grip_time=spec.number("grip_time", minimum=0.0),
            release_time=spec.number("release_time", minimum=0.0))
    if not result:
        raise InputError(root.source, "robot_types", "no robot type defined")
    return result


def _robots(root: _Reader, types: Mapping[str, RobotTypeSpec], features: tuple[str, ...]) -> tuple[RobotSpec, ...]:
    raw = root.get("robots")
    if not isinstance(raw, list) or not raw:
        raise InputError(root.source, "robots", "expected a non-empty list of robots")
    robots = []
    seen: set[int] = set()
    for i, item in enumerate(raw):
        robot = _Reader(root.source, item, f"robots[{i}]")
        robot.only("id", "type", "affiliation", "physical_rank")
        robot_id = robot.integer("id", minimum=1)
        if robot_id in seen:
            raise InputError(root.source, robot.name("id"), f"duplicate robot id {robot_id}")
        seen.add(robot_id)
        type_name = robot.get("type")
        if type_name not in types:
            known = ", ".join(sorted(types)) if types else "none"
            raise InputError(root.source, robot.name("type"), f"unknown robot type '{type_name}' (known: {known})")
        affiliation = robot.text("affiliation")
        ranks_reader = robot.sub("physical_rank")
        ranks = {}
        for feature in features:
            ranks[feature] = ranks_reader.integer(feature, minimum=1)
        for key in ranks_reader.raw:
            if key not in features:
                raise InputError(root.source, ranks_reader.name(key),
                                 f"feature '{key}' is not in social.features ({', '.join(features)})")
        robots.append(RobotSpec(robot_id, type_name, affiliation, MappingProxyType(ranks)))
    m = len(robots)
    robots.sort(key=lambda r: r.id)
    if [r.id for r in robots] != list(range(1, m + 1)):
        raise InputError(root.source, "robots", f"robot ids must be 1..{m}, got {sorted(seen)}")
    for feature in features:
        ranks = sorted(r.physical_rank[feature] for r in robots)
        if ranks != list(range(1, m + 1)):
            raise InputError(root.source, f"robots[*].physical_rank.{feature}",
                             f"ranks must be a permutation of 1..{m}, got {ranks}")
    if not any(types[r.type].capacity >= 1 for r in robots):
        raise InputError(root.source, "robots", "no robot can carry entities")
    return tuple(robots)


def _social(root: _Reader, m: int) -> tuple[SocialSpec, tuple[str, ...]]:
    social = root.sub("social")
    social.only("features", "role_weights", "affiliation", "kinship", "leader_reward_weight", "leader_radius")
    features_raw = social.get("features")
    if (not isinstance(features_raw, list) or not features_raw
            or not all(isinstance(f, str) and f for f in features_raw)):
        raise InputError(root.source, "social.features", "expected a non-empty list of feature names")
    if len(set(features_raw)) != len(features_raw):
        raise InputError(root.source, "social.features", "duplicate feature name")
    features = tuple(features_raw)
    weights_reader = social.sub("role_weights")
    role_weights: dict[str, Mapping[str, float]] = {}
    for role in ROLE_NAMES:
        role_reader = weights_reader.sub(role)
        weights = {f: role_reader.number(f, minimum=0.0) for f in features}
        for key in role_reader.raw:
            if key not in features:
                raise InputError(root.source, role_reader.name(key),
                                 f"feature '{key}' is not in social.features ({', '.join(features)})")
        if sum(weights.values()) <= 0.0:
            raise InputError(root.source, role_reader.name(""), "role weights must not all be zero")
        role_weights[role] = MappingProxyType(weights)
    for key in weights_reader.raw:
        if key not in ROLE_NAMES:
            raise InputError(root.source, weights_reader.name(key), f"unknown role '{key}' (known: picker, sweeper)")
    affiliation = _matrix(root.source, "social.affiliation", social.get("affiliation"), m)
    for i, row in enumerate(affiliation):
        for j, v in enumerate(row):
            if v not in (0.0, 1.0):
                raise InputError(root.source, f"social.affiliation[{i}][{j}]", f"must be 0 or 1, got {v:g}")
            if v != affiliation[j][i]:
                raise InputError(root.source, f"social.affiliation[{i}][{j}]", "matrix must be symmetric")
        if row[i] != 1.0:
            raise InputError(root.source, f"social.affiliation[{i}][{i}]", "a robot is affiliated with itself (1)")
    kinship = _matrix(root.source, "social.kinship", social.get("kinship"), m)
    for i, row in enumerate(kinship):
        for j, v in enumerate(row):
            if not 0.0 <= v <= 1.0:
                raise InputError(root.source, f"social.kinship[{i}][{j}]", f"must be in [0, 1], got {v:g}")
            if v != kinship[j][i]:
                raise InputError(root.source, f"social.kinship[{i}][{j}]", "matrix must be symmetric")
    leader_weight = social.number("leader_reward_weight", minimum=0.0, default=0.2)
    if leader_weight >= 1.0:
        raise InputError(root.source, "social.leader_reward_weight",
                         f"must be < 1 so rewards stay non-positive, got {leader_weight:g}")
    leader_radius = social.number("leader_radius", positive=True, default=3.0)
    spec = SocialSpec(features, MappingProxyType(role_weights),
                      tuple(tuple(int(v) for v in row) for row in affiliation), kinship,
                      leader_weight, leader_radius)
    return spec, features


def _learning(root: _Reader) -> LearningSpec:
    learning = root.sub("learning")
    learning.only("alpha", "gamma", "temporal_weight", "temperature", "exploration")
    alpha = learning.number("alpha", positive=True)
    if alpha > 1.0:
        raise InputError(root.source, "learning.alpha", f"must be in (0, 1], got {alpha:g}")
    gamma = learning.number("gamma", minimum=0.0)
    if gamma >= 1.0:
        raise InputError(root.source, "learning.gamma", f"must be in [0, 1), got {gamma:g}")
    temporal_weight = learning.number("temporal_weight", minimum=0.0)
    temperature = _schedule(learning, "temperature")
    if temperature.initial <= 0.0 or temperature.final <= 0.0:
        raise InputError(root.source, "learning.temperature", "initial and final temperature must be > 0")
    if learning.has("exploration"):
        exploration = _schedule(learning, "exploration")
    else:
        exploration = ScheduleSpec(0.2, 0.01, temperature.decay_trials)
    for key, value in (("initial", exploration.initial), ("final", exploration.final)):
        if value > 1.0:
            raise InputError(root.source, f"learning.exploration.{key}", f"a probability must be <= 1, got {value:g}")
    return LearningSpec(alpha, gamma, temporal_weight, temperature, exploration)


def validate_scenario(raw: dict, source: str) -> Scenario:
    """Check a raw scenario mapping field by field and return a frozen ``Scenario``.

    Raises ``InputError(source, field, problem)`` naming the first wrong field, e.g.
    ``InputError(source, "robots[2].type", "unknown robot type 'X' (known: P2, S_P1)")``.
    """
    root = _Reader(source, raw, "")
    root.only("schema_version", "name", "description", "field", "entities", "robot_types", "robots", "social",
              "learning")
    version = root.integer("schema_version", minimum=1)
    if version != SCHEMA_VERSION:
        raise InputError(source, "schema_version", f"unsupported version {version} (supported: {SCHEMA_VERSION})")
    name = root.text("name")
    description = root.text("description", default=name)
    field = _field(root)
    entities = _entities(root, field)
    robot_types = _robot_types(root)
    robots_raw = root.get("robots")
    if not isinstance(robots_raw, list) or not robots_raw:
        raise InputError(source, "robots", "expected a non-empty list of robots")
    social, features = _social(root, len(robots_raw))
    robots = _robots(root, robot_types, features)
    learning = _learning(root)
    _check_start_fits(source, field, robots, robot_types)
    return Scenario(version, name, description, field, entities, MappingProxyType(robot_types), robots,
                    social, learning)


def _check_start_fits(source: str, field: FieldSpec, robots, robot_types) -> None:
    """Robots start evenly spaced on the home disc's rim; neighbours must not overlap there, or the
    physical team could not even start the trial (the start layout of ``trainer.start_positions``)."""
    m = len(robots)
    if m < 2:
        return
    radii = [robot_types[r.type].radius for r in robots]
    needed = max(radii[i] + radii[(i + 1) % m] for i in range(m)) / (2.0 * math.sin(math.pi / m))
    if field.home_radius < needed:
        raise InputError(source, "field.home.radius",
                         f"{m} robots do not fit side by side on the home rim: the radius must be at least "
                         f"{needed:.2f} m, got {field.home_radius:g}")


def place_entities(scenario: Scenario, rng: np.random.Generator, max_attempts: int = 200_000) -> np.ndarray:
    """Draw the n entity positions, shape (n, 2): uniform in the field outside the home disc.

    Rejection sampling keeps every pair at least ``entities.min_spacing`` apart (so there is no
    cluster at t = 0, d = 0 in the eq. 6 bound) and every entity clear of the field edge and the
    home disc by its radius.
    """
    field = scenario.field
    ent = scenario.entities
    half_w = field.width / 2.0 - ent.radius
    half_h = field.height / 2.0 - ent.radius
    keep_out = field.home_radius + ent.radius
    positions = np.empty((ent.count, 2))
    placed = 0
    attempts = 0
    while placed < ent.count:
        attempts += 1
        if attempts > max_attempts:
            raise InputError(scenario.name, "entities.count",
                             f"could not place {ent.count} entities with min_spacing {ent.min_spacing} m")
        x = rng.uniform(-half_w, half_w)
        y = rng.uniform(-half_h, half_h)
        if math.hypot(x - field.home_x, y - field.home_y) < keep_out:
            continue
        if placed:
            d2 = (positions[:placed, 0] - x) ** 2 + (positions[:placed, 1] - y) ** 2
            if d2.min() < ent.min_spacing ** 2:
                continue
        positions[placed] = (x, y)
        placed += 1
    return positions


def experiment_placement(scenario: Scenario, seed: int) -> np.ndarray:
    """Experiment ``seed``'s entity positions, shape (n, 2), kept for all its trials (Sec. IV).

    Every process of a team (the world, each robot, the team run) computes it from (scenario, seed),
    so no copy of it travels between them.
    """
    return place_entities(scenario, np.random.default_rng(int(seed)))
