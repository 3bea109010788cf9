"""A physical robot's sensor: the scenario's observation model applied to what the world publishes.

The world publishes every robot's pose and every entity each tick; a robot under partial observability
keeps of it only what ``core.observation.observe`` (the one rule) says it sees, into its memory, and the
robot agent decides on that alone (``docs/model.md``, "Partial observability" and "Partial observability
in the physical team"). This module is the physical side of that rule: it packs the published lists
into the rule's arrays, calls it once per tick, marks the search grid, and hands the agent the entities
and poses it sees. Under full observability no sensor is built and the agent reads the world's lists as
they are.

Two things a robot senses outside the observation model, both physical and short-range: what lies
within its grip reach (its gripper's own sensing: an entity it holds, has just delivered, or that lies
at its feet, exactly) and the robots its go-to-goal controller avoids (``Sensed.proximity``: true
poses, of which the controller reads only those within its avoid range, like a bumper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from social_foraging.core import kernels
from social_foraging.core import observation as model
from social_foraging.core.scenario import Scenario
from social_foraging.core.trainer import start_positions
from social_foraging.memo import last_call
from social_foraging.world.entity_view import CLUSTERED, SINGLE, EntityView

# m: a physical robot's search grid is sized for its entity range less this, so that a robot within this
# distance of a cell's centre sees all of the cell (the controller stops short of a point; the abstract
# simulator's searcher stands on it).
SEARCH_MARGIN = 0.1


@dataclass(frozen=True)
class EntityArrays:
    """Entities as arrays indexed like the trainer's (ascending entity id).

    ``exact``: which of them the robot sees exactly (None: all, full observability); an entity seen
    only with noise is where the robot believes it is, not necessarily where it lies.
    """

    ids: np.ndarray
    xy: np.ndarray
    state: np.ndarray
    partner_index: np.ndarray       # index of the cluster partner, -1 when not clustered
    carrier: np.ndarray
    exact: np.ndarray | None = None

    @cached_property
    def row_of(self) -> dict[int, int]:
        """Row of each entity id (built once per view: the running action looks its targets up every tick)."""
        return {eid: k for k, eid in enumerate(self.ids.tolist())}

    @cached_property
    def on_field(self) -> np.ndarray:
        """Which entities lie on the field, single or clustered (made once per view: the abort rule asks every tick)."""
        return (self.state == SINGLE) | (self.state == CLUSTERED)

    @cached_property
    def carriers(self) -> frozenset[int]:
        """Ids in ``carrier`` (0 included when some entity has no carrier)."""
        return frozenset(self.carrier.tolist())


# The agents of one process (the in-process team) receive the same tuple, and each converting it again was an
# eighth of a 50-robot tick. Views are never written to, so the agents share the arrays.
@last_call
def entity_arrays(entities: tuple[EntityView, ...]) -> EntityArrays:
    """The published entity list as arrays (every entity, exactly as published); the same tuple object
    (the same list) is converted once."""
    return _entity_arrays(entities)


def _entity_arrays(entities: tuple[EntityView, ...]) -> EntityArrays:
    entities = sorted(entities, key=lambda e: e.entity_id)
    ids = np.array([e.entity_id for e in entities], dtype=np.int64)
    position = {int(e.entity_id): k for k, e in enumerate(entities)}
    partner = np.array([position.get(e.cluster_id, -1) if e.state == CLUSTERED else -1 for e in entities],
                       dtype=np.int64)
    return EntityArrays(ids, np.array([[e.x, e.y] for e in entities], dtype=float).reshape(-1, 2),
                        np.array([e.state for e in entities], dtype=np.int64), partner,
                        np.array([e.carrier_id for e in entities], dtype=np.int64))


@dataclass(frozen=True)
class Sensed:
    """What the robot sees at one tick: the entities it knows of (``entities``), the robots it sees now at
    their seen poses (``poses``, its own exact), and the true poses for collision avoidance only."""

    entities: EntityArrays
    poses: dict[int, tuple[float, float, float]]
    proximity: dict[int, tuple[float, float, float]]


class Sensor:
    """One robot's observation model, memory and search grid over a trial (see the module docstring).

    ``rng`` is the robot's own noise generator (``core.observation.robot_generators``; ``observe`` draws
    from it only when the scenario has ``pose_noise`` > 0); ``grip_reach`` (m) is the distance within which
    the robot grips an entity and so sees it exactly.
    """

    def __init__(self, scenario: Scenario, robot_id: int, rng: np.random.Generator, grip_reach: float) -> None:
        self.spec = scenario.observation
        self.index = int(robot_id) - 1
        self.robot_id = int(robot_id)
        self.rng = rng
        self.grip_reach = float(grip_reach)
        self.n_robots = scenario.n_robots
        self.n_entities = scenario.entities.count
        field = scenario.field
        self.width, self.height = field.width, field.height
        self.searches = self.spec.entity_range != math.inf
        self.columns, self.rows = model.search_grid_shape(field.width, field.height,
                                                          self.spec.entity_range - SEARCH_MARGIN)
        # The start layout is static knowledge: a teammate not yet seen is believed at its start position
        # (its yaw is never read while it is unseen).
        self.start = np.column_stack([start_positions(scenario), np.zeros(scenario.n_robots)])
        self.trial_index: int | None = None
        self._reset(-1)

    def _reset(self, trial_index: int) -> None:
        """A new trial: nothing known, every teammate at its start pose, every search cell unseen."""
        self.trial_index = trial_index
        self.memory = model.new_memory(self.n_entities, self.start)
        self.last_seen = np.full(self.columns * self.rows, -math.inf)

    def sense(self, now: float, trial_index: int, poses: dict[int, tuple[float, float, float]],
              entities: tuple[EntityView, ...]) -> Sensed:
        """Observe the world's published poses and entities at sim time ``now`` (one ``observe`` call, one
        search-grid stamp) and return what the robot sees."""
        if trial_index != self.trial_index:
            self._reset(trial_index)
        truth = entity_arrays(entities)
        if self.robot_id not in poses:
            return Sensed(_select(truth, np.zeros(len(truth.ids), dtype=np.bool_), None, None), {}, poses)
        robot_pose = np.full((self.n_robots, 3), np.nan)     # a robot not in the world is seen by nobody
        for rid, pose in poses.items():
            robot_pose[rid - 1] = pose
        spec = self.spec
        kernels.fast().observe(robot_pose, truth.xy, truth.state, truth.partner_index, self.index,
                               spec.entity_range, spec.robot_range, spec.pose_noise, self.grip_reach, spec.memory,
                               self.rng, *self.memory)
        x, y, _ = poses[self.robot_id]
        if self.searches:
            kernels.fast().mark_seen(self.last_seen, self.columns, self.rows, self.width, self.height, x, y,
                                     spec.entity_range, now)
        robot_xy, robot_seen = self.memory[5], self.memory[4]
        seen = {k + 1: (float(robot_xy[k, 0]), float(robot_xy[k, 1]), float(robot_xy[k, 2]))
                for k in np.flatnonzero(robot_seen)}
        return Sensed(self._known_entities(truth, x, y), seen, poses)

    def _known_entities(self, truth: EntityArrays, x: float, y: float) -> EntityArrays:
        """The entities the robot at (x, y) knows of after this tick's ``observe``: its memory's, at their
        believed positions, and those it sees outside the model (at its gripper, carried by a robot in sight)."""
        known, known_xy, known_state, known_partner, robot_seen, _ = self.memory
        # observe's in_view(..., 0, grip_reach) on every entity at once, the same arithmetic
        dx = truth.xy[:, 0] - x
        dy = truth.xy[:, 1] - y
        at_hand = dx * dx + dy * dy <= self.grip_reach * self.grip_reach
        seen_by_id = np.concatenate(([False], robot_seen))       # carrier 0 is nobody
        held_in_sight = seen_by_id[truth.carrier]
        lying = (truth.state == model.LYING_SINGLE) | (truth.state == model.LYING_CLUSTERED)
        # Not lying on the field, the observation model forgets an entity; the robot still sees one at its
        # gripper (held, or just delivered) and one a robot in sight carries.
        extra = ~lying & (at_hand | held_in_sight)
        believed = EntityArrays(truth.ids, known_xy, known_state, known_partner, np.zeros(len(truth.ids), np.int64))
        return _select(_merge(believed, truth, extra), known | extra, at_hand, extra)

    def last_pose(self, robot_id: int) -> tuple[float, float]:
        """Where the robot last saw robot ``robot_id`` (its start position until first seen)."""
        x, y, _ = self.memory[5][robot_id - 1]
        return float(x), float(y)

    def search_target(self, x: float, y: float) -> tuple[float, float]:
        """The centre of the search cell a robot at (x, y) drives to (``core.observation.search_cell``: the one
        it saw all of least recently, then the nearest). A cell counts as seen once the robot has seen all of
        it (``mark_seen``), so the target holds until the robot is near enough to its centre."""
        fast = kernels.fast()
        cell = fast.search_cell(self.last_seen, self.columns, self.rows, self.width, self.height, x, y)
        return fast.cell_centre(cell, self.columns, self.rows, self.width, self.height)


def _merge(believed: EntityArrays, truth: EntityArrays, exact_rows: np.ndarray) -> EntityArrays:
    """``believed`` with the rows ``exact_rows`` taken from ``truth``."""
    pick = exact_rows[:, None]
    return EntityArrays(truth.ids, np.where(pick, truth.xy, believed.xy),
                        np.where(exact_rows, truth.state, believed.state),
                        np.where(exact_rows, truth.partner_index, believed.partner_index),
                        np.where(exact_rows, truth.carrier, believed.carrier))


def _select(arrays: EntityArrays, rows: np.ndarray, at_hand: np.ndarray | None, extra: np.ndarray | None) -> EntityArrays:
    """The rows ``rows`` of ``arrays``, partners re-indexed into them (-1 for a partner left out); ``exact``:
    the rows at hand (seen exactly) or taken from the truth."""
    keep = np.flatnonzero(rows)
    new_index = np.full(len(arrays.ids) + 1, -1, dtype=np.int64)     # the extra slot maps index -1 to -1
    new_index[keep] = np.arange(len(keep))
    exact = None if at_hand is None else (at_hand | extra)[keep]
    return EntityArrays(arrays.ids[keep], arrays.xy[keep], arrays.state[keep], new_index[arrays.partner_index[keep]],
                        arrays.carrier[keep], np.zeros(len(keep), np.bool_) if exact is None else exact)
