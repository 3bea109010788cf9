"""Scenario description: frozen dataclasses and the validator that builds them from a plain dict.

A scenario names the field, the entities, the robot types, the robots with their physical ranks
(Fig. 2, physical level), the social relations (association level) and the learning parameters
(Table I). ``validate_scenario`` checks every field and raises
``InputError(source, "<dotted.field>", "<problem>")`` on the first problem found.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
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
class ObservationSpec:
    """What each robot senses (the Dec-POMDP extension, ``docs/model.md`` "Partial observability").

    ``entity_range`` / ``robot_range`` (m, ``inf`` = the whole field): the entities and the other robots a
    robot sees; ``pose_noise`` (m): sd of the Gaussian noise on every seen position but its own and those
    within grip reach; ``memory``: whether a robot keeps the last seen state of entities out of range.
    """

    entity_range: float = math.inf
    robot_range: float = math.inf
    pose_noise: float = 0.0
    memory: bool = True

    @property
    def full(self) -> bool:
        """Every robot sees everything exactly: the paper's full observability (the model is off)."""
        return self.entity_range == math.inf and self.robot_range == math.inf and self.pose_noise == 0.0


FULL_OBSERVATION = ObservationSpec()


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``robots`` are ordered by id; ``observation`` is ``FULL_OBSERVATION`` unless the
    file's ``observation:`` block says otherwise."""

    schema_version: int
    name: str
    description: str
    field: FieldSpec
    entities: EntitySpec
    robot_types: Mapping[str, RobotTypeSpec]
    robots: tuple[RobotSpec, ...]
    social: SocialSpec
    learning: LearningSpec
    observation: ObservationSpec = FULL_OBSERVATION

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


@dataclass(frozen=True)
class Range:
    """The interval a number of a scenario file must lie in; ``open_low`` / ``open_high`` exclude a bound,
    ``why`` is said with a refusal where the reason is not plain."""

    low: float
    high: float
    unit: str = ""
    open_low: bool = False
    open_high: bool = False
    why: str = ""

    def holds(self, value) -> bool:
        """``value`` lies in the interval (NaN never does; a huge int is compared exactly, never converted)."""
        above = value > self.low if self.open_low else value >= self.low
        below = value < self.high if self.open_high else value <= self.high
        return bool(above and below)

    def problem(self, value) -> str:
        """The refusal of ``value``: ``must be in [0.05, 2] m/s, got 1e+12``."""
        why = f" ({self.why})" if self.why else ""
        return f"must be {'' if self.low == self.high else 'in '}{self}{why}, got {value!r}"

    def __str__(self) -> str:
        if self.low == self.high:
            text = f"{self.low:g}"
        else:
            text = f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}{')' if self.open_high else ']'}"
        return f"{text} {self.unit}" if self.unit else text


_SPEED = Range(0.05, 2.0, "m/s")
_HANDLING = Range(0.0, 60.0, "s")
_TEMPERATURE = Range(1e-3, 1e3)
_PROBABILITY = Range(0.0, 1.0)
_DECAY = Range(0, 10 ** 8, "trials")
_AT_LEAST_ONE = Range(1, math.inf)     # ids and ranks: 1..m, checked as a whole (a permutation)
# The range of every number of a scenario file, by field (``<type>``, ``<role>``, ``<feature>`` and
# ``[i][j]`` stand for any of them). docs/model.md "Scenario file: ranges" gives the reason of each.
RANGES: Mapping[str, Range] = MappingProxyType({
    "field.width": Range(2.0, 200.0, "m"),
    "field.height": Range(2.0, 200.0, "m"),
    "field.home.x": Range(0.0, 0.0, "m", why="the home disc is at the map origin"),
    "field.home.y": Range(0.0, 0.0, "m", why="the home disc is at the map origin"),
    "field.home.radius": Range(0.5, 50.0, "m"),
    "entities.count": Range(1, 500),
    "entities.radius": Range(0.01, 0.5, "m"),
    "entities.min_spacing": Range(0.02, 10.0, "m"),
    "entities.cluster_distance": Range(0.02, 2.0, "m"),
    "robot_types.<type>.radius": Range(0.1, 1.0, "m"),
    "robot_types.<type>.speed": _SPEED,
    "robot_types.<type>.carry_speed": _SPEED,
    "robot_types.<type>.sweep_speed": _SPEED,
    "robot_types.<type>.grip_time": _HANDLING,
    "robot_types.<type>.release_time": _HANDLING,
    "robots": Range(1, 100, "robots"),
    "social.role_weights.<role>.<feature>": Range(0.0, 100.0),
    "social.affiliation[i][j]": Range(0, 1),
    "social.kinship[i][j]": Range(0.0, 1.0),
    "social.leader_reward_weight": Range(0.0, 1.0, open_high=True, why="so rewards stay non-positive"),
    "social.leader_radius": Range(0.0, 300.0, "m", open_low=True),
    "learning.alpha": Range(0.0, 1.0, open_low=True, why="Table I"),
    "learning.gamma": Range(0.0, 1.0, open_high=True, why="the fresh path value -T_max / (1 - gamma) is finite"),
    "learning.temporal_weight": Range(0.0, 1e-5, why="eq. 8: w * eta must stay below the Q differences"),
    "learning.temperature.initial": _TEMPERATURE,
    "learning.temperature.final": _TEMPERATURE,
    "learning.temperature.decay_trials": _DECAY,
    "learning.exploration.initial": _PROBABILITY,
    "learning.exploration.final": _PROBABILITY,
    "learning.exploration.decay_trials": _DECAY,
    "observation.entity_range": Range(1.0, math.inf, "m", why="the search grid's cells are sqrt(2) x the range"),
    "observation.robot_range": Range(0.0, math.inf, "m"),
    "observation.pose_noise": Range(0.0, 1.0, "m"),
})
# The name names files (policy cache, run directories, bags): no path separators, no leading dot.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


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

    def number(self, key: str, rule: str | None = None, default: float | None = None) -> float:
        """The number at ``key`` in ``RANGES[rule]`` (``rule`` defaults to the field's own name)."""
        if default is not None and key not in self.raw:
            return float(default)
        return check_number(self.source, self.name(key), self.get(key), RANGES[rule or self.name(key)])

    def integer(self, key: str, allowed: Range) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(self.source, self.name(key), f"expected an integer in {allowed}, got {value!r}")
        if not allowed.holds(value):
            raise InputError(self.source, self.name(key), allowed.problem(value))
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


def check_number(source: str, field: str, value: Any, allowed: Range) -> float:
    """Return ``value`` as a float in ``allowed`` or raise InputError naming ``field`` and the range."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, field, f"expected a number in {allowed}, got {value!r}")
    if not allowed.holds(value):
        raise InputError(source, field, allowed.problem(value))
    return float(value)


def _matrix(source: str, field: str, raw: Any, m: int, rule: str) -> tuple[tuple[float, ...], ...]:
    if not isinstance(raw, list) or len(raw) != m:
        got = len(raw) if isinstance(raw, list) else type(raw).__name__
        raise InputError(source, field, f"expected {m} rows (one per robot), got {got}")
    rows = []
    for i, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != m:
            got = len(row) if isinstance(row, list) else type(row).__name__
            raise InputError(source, f"{field}[{i}]", f"expected {m} columns (one per robot), got {got}")
        rows.append(tuple(check_number(source, f"{field}[{i}][{j}]", v, RANGES[rule]) for j, v in enumerate(row)))
    for i, row in enumerate(rows):
        for j, v in enumerate(row):
            if v != rows[j][i]:
                raise InputError(source, f"{field}[{i}][{j}]", "matrix must be symmetric")
    return tuple(rows)


def _schedule(reader: _Reader, key: str) -> ScheduleSpec:
    sub = reader.sub(key)
    sub.only("initial", "final", "decay_trials")
    initial = sub.number("initial")
    final = sub.number("final")
    decay = sub.integer("decay_trials", RANGES[sub.name("decay_trials")])
    return ScheduleSpec(initial, final, decay)


def _field(root: _Reader) -> FieldSpec:
    field = root.sub("field")
    field.only("width", "height", "home")
    width = field.number("width")
    height = field.number("height")
    home = field.sub("home")
    home.only("x", "y", "radius")
    home_x = home.number("x")
    home_y = home.number("y")
    home_radius = home.number("radius")
    if 2.0 * home_radius >= min(width, height):
        raise InputError(root.source, "field.home.radius", "home disc does not fit inside the field")
    return FieldSpec(width, height, home_x, home_y, home_radius)


def _entities(root: _Reader, field: FieldSpec) -> EntitySpec:
    ent = root.sub("entities")
    ent.only("count", "radius", "min_spacing", "cluster_distance")
    count = ent.integer("count", RANGES["entities.count"])
    radius = ent.number("radius")
    min_spacing = ent.number("min_spacing")
    cluster_distance = ent.number("cluster_distance")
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


def _robot_type(root: _Reader, types_reader: _Reader, name) -> RobotTypeSpec:
    if name not in KNOWN_ROBOT_TYPES:
        raise InputError(root.source, f"robot_types.{name}",
                         f"unknown robot type '{name}' (known: {', '.join(KNOWN_ROBOT_TYPES)})")
    spec = types_reader.sub(name)
    spec.only("capacity", "can_sweep", "radius", "speed", "carry_speed", "sweep_speed", "grip_time",
              "release_time")
    expected_capacity = 2 if name == "P2" else 1
    capacity = spec.integer("capacity", Range(1, 2))
    if capacity != expected_capacity:
        raise InputError(root.source, spec.name("capacity"),
                         f"{name} carries {expected_capacity} (paper Sec. III.B), got {capacity}")
    can_sweep = spec.boolean("can_sweep")
    if can_sweep != (name == "S_P1"):
        raise InputError(root.source, spec.name("can_sweep"),
                         f"only S_P1 can sweep (paper Sec. III.B); {name} has can_sweep={can_sweep}")

    def number(key: str, default: float | None = None) -> float:
        return spec.number(key, f"robot_types.<type>.{key}", default)

    speed = number("speed")
    return RobotTypeSpec(
        name=name, capacity=capacity, can_sweep=can_sweep, radius=number("radius"), speed=speed,
        carry_speed=number("carry_speed"), sweep_speed=number("sweep_speed", None if can_sweep else speed),
        grip_time=number("grip_time"), release_time=number("release_time"))


def _robot_types(root: _Reader) -> dict[str, RobotTypeSpec]:
    types_reader = root.sub("robot_types")
    result = {name: _robot_type(root, types_reader, name) for name in types_reader.raw}
    if not result:
        raise InputError(root.source, "robot_types", "no robot type defined")
    return result


def _robot(root: _Reader, item: Any, i: int, types: Mapping[str, RobotTypeSpec],
           features: tuple[str, ...]) -> RobotSpec:
    robot = _Reader(root.source, item, f"robots[{i}]")
    robot.only("id", "type", "affiliation", "physical_rank")
    robot_id = robot.integer("id", _AT_LEAST_ONE)
    type_name = robot.get("type")
    if not isinstance(type_name, str) or type_name not in types:
        known = ", ".join(sorted(types)) if types else "none"
        raise InputError(root.source, robot.name("type"), f"unknown robot type {type_name!r} (known: {known})")
    affiliation = robot.text("affiliation")
    ranks_reader = robot.sub("physical_rank")
    ranks = {feature: ranks_reader.integer(feature, _AT_LEAST_ONE) for feature in features}
    for key in ranks_reader.raw:
        if key not in features:
            raise InputError(root.source, ranks_reader.name(key),
                             f"feature '{key}' is not in social.features ({', '.join(features)})")
    return RobotSpec(robot_id, type_name, affiliation, MappingProxyType(ranks))


def _robots(root: _Reader, raw: list, types: Mapping[str, RobotTypeSpec],
            features: tuple[str, ...]) -> tuple[RobotSpec, ...]:
    m = len(raw)
    robots = []
    seen: set[int] = set()
    for i, item in enumerate(raw):
        robot = _robot(root, item, i, types, features)
        if robot.id in seen:
            raise InputError(root.source, f"robots[{i}].id", f"duplicate robot id {robot.id}")
        seen.add(robot.id)
        robots.append(robot)
    robots.sort(key=lambda r: r.id)
    if [r.id for r in robots] != list(range(1, m + 1)):
        raise InputError(root.source, "robots", f"robot ids must be 1..{m}, got {sorted(seen)}")
    for feature in features:
        ranks = sorted(r.physical_rank[feature] for r in robots)
        if ranks != list(range(1, m + 1)):
            raise InputError(root.source, f"robots[*].physical_rank.{feature}",
                             f"ranks must be a permutation of 1..{m}, got {ranks}")
    return tuple(robots)


def _role_weights(root: _Reader, social: _Reader, features: tuple[str, ...]) -> dict[str, Mapping[str, float]]:
    weights_reader = social.sub("role_weights")
    role_weights: dict[str, Mapping[str, float]] = {}
    for role in ROLE_NAMES:
        role_reader = weights_reader.sub(role)
        weights = {f: role_reader.number(f, "social.role_weights.<role>.<feature>") for f in features}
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
    return role_weights


def _social(root: _Reader, m: int) -> SocialSpec:
    social = root.sub("social")
    social.only("features", "role_weights", "affiliation", "kinship", "leader_reward_weight", "leader_radius")
    features_raw = social.get("features")
    if (not isinstance(features_raw, list) or not features_raw
            or not all(isinstance(f, str) and f for f in features_raw)):
        raise InputError(root.source, "social.features", "expected a non-empty list of feature names")
    if len(set(features_raw)) != len(features_raw):
        raise InputError(root.source, "social.features", "duplicate feature name")
    features = tuple(features_raw)
    role_weights = _role_weights(root, social, features)
    affiliation = _matrix(root.source, "social.affiliation", social.get("affiliation"), m,
                          "social.affiliation[i][j]")
    for i, row in enumerate(affiliation):
        for j, v in enumerate(row):
            if v not in (0.0, 1.0):
                raise InputError(root.source, f"social.affiliation[{i}][{j}]", f"must be 0 or 1, got {v:g}")
    kinship = _matrix(root.source, "social.kinship", social.get("kinship"), m, "social.kinship[i][j]")
    for i in range(m):
        if kinship[i][i] != 1.0:
            raise InputError(root.source, f"social.kinship[{i}][{i}]",
                             f"a robot's kinship with itself is 1, got {kinship[i][i]:g}")
    leader_weight = social.number("leader_reward_weight", default=0.2)
    leader_radius = social.number("leader_radius", default=3.0)
    return SocialSpec(features, MappingProxyType(role_weights),
                      tuple(tuple(int(v) for v in row) for row in affiliation), kinship,
                      leader_weight, leader_radius)


def _check_affiliations(source: str, robots: tuple[RobotSpec, ...], social: SocialSpec) -> None:
    """The affiliation matrix says what the robots' labels say: 1 exactly between robots of one coalition
    (so it is symmetric, 1 on the diagonal, and its coalitions are the labels' groups)."""
    for i, a in enumerate(robots):
        for j, b in enumerate(robots):
            same = int(a.affiliation == b.affiliation)
            if social.affiliation[i][j] != same:
                raise InputError(source, f"social.affiliation[{i}][{j}]",
                                 f"must be {same}: robots {a.id} and {b.id} are '{a.affiliation}' and "
                                 f"'{b.affiliation}' (rows and columns in robot id order)")


def _learning(root: _Reader) -> LearningSpec:
    learning = root.sub("learning")
    learning.only("alpha", "gamma", "temporal_weight", "temperature", "exploration")
    alpha = learning.number("alpha")
    gamma = learning.number("gamma")
    temporal_weight = learning.number("temporal_weight")
    temperature = _schedule(learning, "temperature")
    if learning.has("exploration"):
        exploration = _schedule(learning, "exploration")
    else:
        exploration = ScheduleSpec(0.2, 0.01, temperature.decay_trials)
    return LearningSpec(alpha, gamma, temporal_weight, temperature, exploration)


def _observation(root: _Reader) -> ObservationSpec:
    """The optional ``observation:`` block; absent, or equal to full observability, it is ``FULL_OBSERVATION``."""
    if not root.has("observation"):
        return FULL_OBSERVATION
    block = root.sub("observation")
    block.only("entity_range", "robot_range", "pose_noise", "memory")
    spec = ObservationSpec(
        entity_range=block.number("entity_range", default=math.inf),
        robot_range=block.number("robot_range", default=math.inf),
        pose_noise=block.number("pose_noise", default=0.0),
        memory=block.boolean("memory") if block.has("memory") else True)
    return FULL_OBSERVATION if spec.full else spec


def _name(root: _Reader) -> str:
    name = root.text("name")
    if not NAME_PATTERN.fullmatch(name):
        raise InputError(root.source, "name", f"must be 1-64 letters, digits, '_', '-' or '.' (it names the "
                                              f"policy and run files), not starting with '.', '-' or '_', got {name!r}")
    return name


def validate_scenario(raw: dict, source: str) -> Scenario:
    """Check a raw scenario mapping field by field and return a frozen ``Scenario``.

    Every number must lie in its ``RANGES`` entry. Raises ``InputError(source, field, problem)``
    naming the first wrong field, e.g.
    ``InputError(source, "robots[2].type", "unknown robot type 'X' (known: P2, S_P1)")``.
    """
    root = _Reader(source, raw, "")
    root.only("schema_version", "name", "description", "field", "entities", "robot_types", "robots", "social",
              "learning", "observation")
    version = root.integer("schema_version", Range(SCHEMA_VERSION, SCHEMA_VERSION))
    name = _name(root)
    description = root.text("description", default=name)
    field = _field(root)
    entities = _entities(root, field)
    robot_types = _robot_types(root)
    robots_raw = root.get("robots")
    if not isinstance(robots_raw, list) or not RANGES["robots"].holds(len(robots_raw)):
        raise InputError(source, "robots", f"expected a list of {RANGES['robots']}, got "
                                           f"{len(robots_raw) if isinstance(robots_raw, list) else repr(robots_raw)}")
    social = _social(root, len(robots_raw))
    robots = _robots(root, robots_raw, robot_types, social.features)
    _check_affiliations(source, robots, social)
    learning = _learning(root)
    observation = _observation(root)
    _check_start_fits(source, field, robots, robot_types)
    return Scenario(version, name, description, field, entities, MappingProxyType(robot_types), robots,
                    social, learning, observation)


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


def scenario_content(scenario: Scenario) -> dict:
    """Everything of a scenario that the trainer, the robots and the world read, as plain JSON values:
    not its name, description or schema version, nor anything of the file's formatting (defaults
    filled in, numbers as floats or ints as validated). The observation model enters only when it is on
    (an infinite range as the string ``"inf"``), so a file without the block keeps the hash it had."""
    def plain(value):
        if hasattr(value, "__dataclass_fields__"):
            return {f: plain(getattr(value, f)) for f in value.__dataclass_fields__}
        if isinstance(value, Mapping):
            return {str(k): plain(v) for k, v in value.items()}
        if isinstance(value, (tuple, list)):
            return [plain(v) for v in value]
        if isinstance(value, float) and math.isinf(value):
            return "inf"
        return value

    keys = ("field", "entities", "robot_types", "robots", "social", "learning")
    if not scenario.observation.full:
        keys += ("observation",)
    return {key: plain(getattr(scenario, key)) for key in keys}


def scenario_hash(scenario: Scenario) -> str:
    """SHA-256 (hex) of ``scenario_content``: equal for two files that train and run the same, whatever
    their names and layout; different after any change the trainer would see (a rank, a size, a rate)."""
    text = json.dumps(scenario_content(scenario), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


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
