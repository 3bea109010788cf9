"""The physical foraging field: a pymunk space with walls, a home disc, robots and entities.

No ROS and no drawing here: ``world_sim`` wraps this class in a node. Everything is in SI units in
the ``map`` frame (home disc centre at the origin). Time advances only through :meth:`PhysicsWorld.step`
in whole substeps of the constant ``physics_dt``, so a run is a pure function of its inputs.

Model (the physical counterpart of the abstract simulator's temporally abstract actions, paper
Sec. IV): a robot is a unicycle whose commanded linear and angular speeds are clamped to its type's
limits (unloaded ``speed``, loaded ``carry_speed``, pushing ``sweep_speed``). A grip of entities within
reach holds the robot still for its type's ``grip_time``, then the entities ride on it; a release holds
it still for ``release_time`` and puts them down where it stands, inside the home disc meaning
delivered (removed). A sweeper pushes a single in front of it; two lying singles whose centres come
within ``cluster_distance`` form a cluster (pymunk sensor shapes of radius ``cluster_distance / 2``
overlap exactly then). A sweep costs the type's grip time when the sweeper takes hold of the single
and its release time when the single reaches its partner, like the abstract sweep. A request to stop
pushing during that release is refused (the sweeper is letting go already): the cluster forms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import pymunk
import pymunk.batch

from social_foraging.core import kernels
from social_foraging.core.robot_motion import SQUARE, STATE_WIDTH, VELOCITY_WIDTH
from social_foraging.core.scenario import Scenario
from social_foraging.core.trainer import start_positions
from social_foraging.world.entity_view import CARRIED, CLUSTERED, DELIVERED, GRIP_MARGIN, SINGLE, EntityView


# Collision categories: robots collide with walls and each other; entity shapes are sensors that
# only serve contact queries (robots drive up to an entity and grip it, they do not shove it).
_CAT_WALL = 0b001
_CAT_ROBOT = 0b010
_CAT_ENTITY = 0b100
_ROBOT_FILTER = pymunk.ShapeFilter(categories=_CAT_ROBOT, mask=_CAT_WALL | _CAT_ROBOT)
_ENTITY_FILTER = pymunk.ShapeFilter(categories=_CAT_ENTITY, mask=_CAT_ENTITY)
_ENTITY_QUERY = pymunk.ShapeFilter(mask=_CAT_ENTITY)
# The chipmunk calls that pymunk's Body properties make, called directly where a body is read or moved often
# (pymunk 7.3, pinned): an attribute assignment on a body first passes through a Python-level __setattr__
# (pymunk's typing mixin) and then the property, two Python calls for the same C call on the same doubles.
_lib = pymunk._chipmunk.lib
_body_position = _lib.cpBodyGetPosition
_body_angle = _lib.cpBodyGetAngle
_set_body_position = _lib.cpBodySetPosition
# What a substep reads and writes of every body in one call each (pymunk.batch, rows as core.robot_motion's;
# pymunk calls the module experimental, hence the pinned version and the tests of the substep's outcome).
_FIELDS = pymunk.batch.BodyFields
_STATE_FIELDS = _FIELDS.BODY_ID | _FIELDS.POSITION | _FIELDS.ANGLE | _FIELDS.VELOCITY | _FIELDS.ANGULAR_VELOCITY
_POSITION_FIELDS = _FIELDS.POSITION
_VELOCITY_FIELDS = _FIELDS.VELOCITY | _FIELDS.ANGULAR_VELOCITY


def _speed_limit(robot: _Robot) -> float:
    """A robot's current linear speed limit: loaded, pushing or unloaded."""
    if robot.carried:
        return robot.spec.carry_speed
    if robot.pushing:
        return robot.spec.sweep_speed
    return robot.spec.speed


def _xy(body: pymunk.Body) -> tuple[float, float]:
    """A body's position as pymunk's ``Body.position`` reads it (the same doubles), without building a Vec2d:
    about 0.2 us instead of 0.6 (pymunk 7.3, pinned)."""
    position = _body_position(body._body)
    return position.x, position.y


def _handles(robot: _Robot) -> bool:
    """Whether a substep has more to do for the robot than move it: a single to push along, a wait to count.
    What it carries is not moved with it: a carried entity stands where its carrier does (``entity_xy``)."""
    return bool(robot.busy_steps or robot.pushing)


_ffi = pymunk._chipmunk.ffi
_each_body = _lib.cpSpaceEachBody
_GET_BODIES = _ffi.addressof(_lib, "pmSpaceBodyGetIteratorFuncBatched")
_SET_BODIES = _ffi.addressof(_lib, "pmSpaceBodySetIteratorFuncBatched")
_FLOAT_SIZE = _ffi.sizeof("cpFloat")


class _BodyBatch:
    """A pymunk.batch buffer of some fields of every body, read or written with its call record made once.

    ``pymunk.batch.get_space_bodies`` and ``set_space_bodies`` make the same C calls, but allocate and fill that
    record (``pmBatchedData``) at every call: about a third of a substep's 3.8 us read of 23 bodies (timeit)."""

    def __init__(self, fields) -> None:
        self.buffer = pymunk.batch.Buffer()
        self._floats = self.buffer._float_arr
        self._ints = self.buffer._int_arr
        self._record = _ffi.new("pmBatchedData *")
        self._record.fields = fields.value
        self._record.floatArray = self._floats
        self._record.intArray = self._ints

    def read(self, space: pymunk.Space) -> np.ndarray:
        """The fields of every body of the space, one row per body in the space's order (a view of the buffer,
        valid until its next read)."""
        self._floats.num = 0
        self._ints.num = 0
        _each_body(space._space, _GET_BODIES, self._record)
        return np.frombuffer(_ffi.buffer(self._floats.arr, _FLOAT_SIZE * self._floats.num), dtype=np.float64)

    def write(self, space: pymunk.Space) -> None:
        """Set the fields of every body of the space from the buffer's rows (``buffer.set_float_buf``)."""
        count = self._floats.num
        self._floats.num = 0         # the setter reads the rows from the array's start
        _each_body(space._space, _SET_BODIES, self._record)
        self._floats.num = count


# Robots closer than this gap (m) are the pairs the overlap pass takes in a team of at least
# PAIR_FILTER_MIN_ROBOTS (in a smaller one every pair costs less than finding the near ones).
SEPARATION_MARGIN = 0.1
PAIR_FILTER_MIN_ROBOTS = 10


@dataclass(frozen=True)
class RobotPhysics:
    """One robot's physical parameters (from its type in the scenario file)."""

    robot_id: int
    type_name: str
    radius: float
    speed: float
    carry_speed: float
    sweep_speed: float
    capacity: int
    can_sweep: bool
    grip_time: float
    release_time: float


@dataclass(frozen=True)
class FieldGeometry:
    """The field rectangle, the home disc and the entity geometry."""

    width: float
    height: float
    home_x: float
    home_y: float
    home_radius: float
    entity_radius: float
    cluster_distance: float


@dataclass(frozen=True)
class WorldEvent:
    """Something that happened during a step, for logs and counters."""

    time: float
    kind: str            # gripped, released, delivered, clustered, push_started, push_ended, rejected, stopped
    robot_id: int
    entity_ids: tuple[int, ...] = ()
    detail: str = ""


@dataclass
class _Entity:
    entity_id: int
    body: pymunk.Body
    shape: pymunk.Circle
    state: int = SINGLE
    cluster_id: int = 0
    carrier_id: int = 0
    pushed_by: int = 0
    reserved_by: int = 0


@dataclass
class _Robot:
    spec: RobotPhysics
    body: pymunk.Body
    shape: pymunk.Circle
    linear: float = 0.0
    angular: float = 0.0
    carried: list[int] = field(default_factory=list)
    pushing: int = 0
    busy_steps: int = 0          # substeps left of a grip or release
    pending: tuple[str, tuple[int, ...]] | None = None
    active: bool = True
    distance: float = 0.0
    half_w: float = 0.0          # the centre's bounds inside the walls (half the field less the radius)
    half_h: float = 0.0


class _Motion:
    """The active robots, in id order, with the arrays that the substep kernels (core.robot_motion) take.

    Their commands and waits are taken at each step (``take_commands``) and again for a robot whose load or
    wait changed (``take_command``); the distances are the robots' own, added to in the arrays during a step
    and given back after it (``give_distances``).
    """

    def __init__(self, robots: list[_Robot]) -> None:
        self.robots = robots
        self.ids = tuple(sorted(robot.spec.robot_id for robot in robots))
        n = len(robots)
        self.body_ids = [robot.body.id for robot in robots]
        self.radii = np.array([robot.spec.radius for robot in robots], dtype=float)
        self.half_w = np.array([robot.half_w for robot in robots], dtype=float)
        self.half_h = np.array([robot.half_h for robot in robots], dtype=float)
        self.first, self.second, self.reach_squared = _pair_table(tuple(robot.spec.radius for robot in robots))
        self.margin = SEPARATION_MARGIN if n >= PAIR_FILTER_MIN_ROBOTS else 0.0
        self.linear, self.angular, self.distance = np.zeros(n), np.zeros(n), np.zeros(n)
        self.busy = np.zeros(n, dtype=bool)
        self.xs, self.ys, self.moved = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
        self.handling: list[int] = []
        self._rows = np.zeros(n, dtype=np.int64)
        self._row_key = b""

    def take_commands(self) -> None:
        """Every robot's command, wait and distance, as a step begins."""
        for i in range(len(self.robots)):
            self.take_command(i)
        self.distance[:] = [robot.distance for robot in self.robots]
        self.handling = [i for i, robot in enumerate(self.robots) if _handles(robot)]

    def take_command(self, i: int) -> None:
        """Robot i's linear speed within its current limit, its turn rate, and whether it waits."""
        robot = self.robots[i]
        limit = _speed_limit(robot)
        self.linear[i] = min(max(robot.linear, -limit), limit)
        self.angular[i] = robot.angular
        self.busy[i] = robot.busy_steps > 0

    def give_distances(self) -> None:
        """The distances added during the step, back to the robots."""
        for robot, distance in zip(self.robots, self.distance.tolist()):
            robot.distance = distance

    def rows(self, batch: pymunk.batch.Buffer) -> np.ndarray:
        """Each robot's row in a batch read of the space, found again whenever the space's bodies changed
        (an entity gripped or put down changes their order)."""
        key = bytes(batch.int_buf())
        if key != self._row_key:
            row_of = {body_id: row for row, body_id in enumerate(np.frombuffer(key, dtype=np.uint64).tolist())}
            self._rows = np.array([row_of[body_id] for body_id in self.body_ids], dtype=np.int64)
            self._row_key = key
        return self._rows


class PhysicsWorld:
    """The pymunk field with robots and entities, stepped at a constant ``physics_dt``."""

    def __init__(self, field_spec: FieldGeometry, robots: list[RobotPhysics], physics_dt: float,
                 max_angular_speed: float = math.pi) -> None:
        """Build the space: four walls, one body per robot. Entities come with :meth:`reset`."""
        if not physics_dt > 0.0:
            raise ValueError("physics_dt must be positive")
        self.field = field_spec
        self.physics_dt = float(physics_dt)
        self.max_angular_speed = float(max_angular_speed)
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.iterations = 10
        self._add_walls()
        self.robots: dict[int, _Robot] = {}
        for spec in robots:
            body = pymunk.Body(mass=10.0, moment=pymunk.moment_for_circle(10.0, 0.0, spec.radius))
            shape = pymunk.Circle(body, spec.radius)
            shape.filter = _ROBOT_FILTER
            shape.friction = 0.0
            self.space.add(body, shape)
            self.robots[spec.robot_id] = _Robot(spec=spec, body=body, shape=shape,
                                                half_w=field_spec.width / 2.0 - spec.radius,
                                                half_h=field_spec.height / 2.0 - spec.radius)
        self.entities: dict[int, _Entity] = {}
        self._in_id_order: list[_Entity] = []     # the entities by ascending id (made at each reset)
        self._delivered = 0                        # of them, delivered
        self._entity_of_shape: dict[int, _Entity] = {}
        self._events: list[WorldEvent] = []
        self.substeps = 0
        self._active: _Motion | None = None    # the substep's active robots and their arrays (``_motion``)
        # One batch per use: a buffer given its array (set_float_buf) must never be filled by a read.
        self._state_batch, self._position_batch, self._velocity_batch = (
            _BodyBatch(fields) for fields in (_STATE_FIELDS, _POSITION_FIELDS, _VELOCITY_FIELDS))
        self._velocity_rows = np.empty(0)
        self.version = 0            # bumped whenever an entity's state or a resting position changes
        self.trial_start = 0.0
        self.last_delivery = 0.0

    # -- setup -------------------------------------------------------------------------------
    def _add_walls(self) -> None:
        half_w, half_h = self.field.width / 2.0, self.field.height / 2.0
        corners = [(-half_w, -half_h), (half_w, -half_h), (half_w, half_h), (-half_w, half_h)]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            wall = pymunk.Segment(self.space.static_body, a, b, 0.05)
            wall.filter = pymunk.ShapeFilter(categories=_CAT_WALL)
            wall.friction = 0.0
            self.space.add(wall)

    @property
    def time(self) -> float:
        """Sim time in seconds (a whole number of substeps, so no drift)."""
        return self.substeps * self.physics_dt

    def pass_time(self, substeps: int) -> None:
        """Let sim time pass without moving anything (the pause between two trials)."""
        self.substeps += int(substeps)

    def reset(self, entity_positions: np.ndarray, robot_poses: np.ndarray, entity_ids: list[int] | None = None) -> None:
        """Start a trial: every robot active at its pose (x, y, yaw), entities lying at the positions."""
        entity_positions = np.asarray(entity_positions, dtype=float).reshape(-1, 2)
        robot_poses = np.asarray(robot_poses, dtype=float).reshape(-1, 3)
        if len(robot_poses) != len(self.robots):
            raise ValueError(f"expected {len(self.robots)} robot poses, got {len(robot_poses)}")
        for entity in self.entities.values():
            if entity.body.space is not None:
                self.space.remove(entity.body, entity.shape)
        self.entities = {}
        self._entity_of_shape = {}
        ids = list(range(1, len(entity_positions) + 1)) if entity_ids is None else list(entity_ids)
        if any(int(e) <= 0 for e in ids) or len(set(ids)) != len(ids):
            # 0 means "none" in carrier_id, pushed_by, cluster_id and a robot's pushing.
            raise ValueError("entity ids must be distinct and positive")
        for entity_id, (x, y) in zip(ids, entity_positions):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = (float(x), float(y))
            shape = pymunk.Circle(body, self.field.cluster_distance / 2.0)
            shape.sensor = True
            shape.filter = _ENTITY_FILTER
            self.space.add(body, shape)
            entity = _Entity(entity_id=int(entity_id), body=body, shape=shape)
            self.entities[entity.entity_id] = entity
            self._entity_of_shape[id(shape)] = entity
        self._in_id_order = sorted(self.entities.values(), key=lambda e: e.entity_id)
        self._delivered = 0
        for robot, (x, y, yaw) in zip(self.robots.values(), robot_poses):
            robot.body.position = (float(x), float(y))
            robot.body.angle = float(yaw)
            robot.body.velocity = (0.0, 0.0)
            robot.body.angular_velocity = 0.0
            robot.linear = robot.angular = 0.0
            robot.carried = []
            robot.pushing = 0
            robot.busy_steps = 0
            robot.pending = None
            robot.distance = 0.0
            if not robot.active:
                self.space.add(robot.body, robot.shape)
                robot.active = True
        self._active = None
        self.space.reindex_shapes_for_body(self.space.static_body)
        self.trial_start = self.time
        self.last_delivery = self.time
        self.version += 1
        self._cluster_all()

    # -- commands ----------------------------------------------------------------------------
    def speed_limit(self, robot_id: int) -> float:
        """The robot's current linear speed limit: loaded, pushing or unloaded."""
        return _speed_limit(self.robots[robot_id])

    def set_command(self, robot_id: int, linear: float, angular: float) -> None:
        """Set a robot's velocity command, clamped to its current limits (non-finite values -> 0)."""
        robot = self.robots[robot_id]
        limit = _speed_limit(robot)
        linear = float(linear) if math.isfinite(linear) else 0.0
        angular = float(angular) if math.isfinite(angular) else 0.0
        robot.linear = min(max(linear, -limit), limit)
        robot.angular = min(max(angular, -self.max_angular_speed), self.max_angular_speed)

    def _reach(self, robot: _Robot, entity: _Entity) -> bool:
        dx, dy = entity.body.position - robot.body.position
        return math.hypot(dx, dy) <= robot.spec.radius + self.field.entity_radius + GRIP_MARGIN

    def request_grip(self, robot_id: int, entity_ids: list[int]) -> WorldEvent | None:
        """Start gripping the entities (within reach, lying, unreserved, within capacity).

        Returns a ``rejected`` event naming the reason, or None when the grip started. A cluster is
        taken whole: asking for one member of a cluster takes both.
        """
        robot = self.robots[robot_id]
        wanted: list[int] = []
        for entity_id in entity_ids:
            entity = self.entities.get(int(entity_id))
            if entity is None:
                return self._rejected(robot_id, entity_ids, "unknown entity")
            if entity.entity_id not in wanted:
                wanted.append(entity.entity_id)
            if entity.state == CLUSTERED and entity.cluster_id not in wanted:
                wanted.append(entity.cluster_id)
        problem = None
        if not robot.active:
            problem = "robot stopped"
        elif robot.busy_steps or robot.pushing:
            problem = "robot busy"
        elif not wanted:
            problem = "no entity named"
        elif len(robot.carried) + len(wanted) > robot.spec.capacity:
            problem = "over capacity"
        else:
            for entity_id in wanted:
                entity = self.entities[entity_id]
                if entity.state not in (SINGLE, CLUSTERED) or entity.pushed_by or entity.reserved_by:
                    problem = f"entity {entity_id} not free"
                    break
                if not self._reach(robot, entity):
                    problem = f"entity {entity_id} out of reach"
                    break
        if problem:
            return self._rejected(robot_id, wanted, problem)
        for entity_id in wanted:
            self.entities[entity_id].reserved_by = robot_id
        robot.pending = ("grip", tuple(wanted))
        robot.busy_steps = max(1, round(robot.spec.grip_time / self.physics_dt))
        return None

    def request_release(self, robot_id: int) -> WorldEvent | None:
        """Start putting down everything the robot carries (delivered when it stands in the home disc)."""
        robot = self.robots[robot_id]
        if not robot.active or robot.busy_steps or not robot.carried:
            return self._rejected(robot_id, tuple(robot.carried), "nothing to release" if robot.active else "robot stopped")
        robot.pending = ("release", tuple(robot.carried))
        robot.busy_steps = max(1, round(robot.spec.release_time / self.physics_dt))
        return None

    def request_push_start(self, robot_id: int, entity_id: int) -> WorldEvent | None:
        """A sweeper starts pushing a lying single within reach."""
        robot = self.robots[robot_id]
        entity = self.entities.get(int(entity_id))
        problem = None
        if not robot.active:
            problem = "robot stopped"
        elif not robot.spec.can_sweep:
            problem = "robot type cannot sweep"
        elif robot.busy_steps or robot.carried or robot.pushing:
            problem = "robot busy"
        elif entity is None:
            problem = "unknown entity"
        elif entity.state != SINGLE or entity.pushed_by or entity.reserved_by:
            problem = f"entity {entity_id} not a free single"
        elif not self._reach(robot, entity):
            problem = f"entity {entity_id} out of reach"
        if problem:
            return self._rejected(robot_id, (int(entity_id),), problem)
        # Taking hold of the single costs the type's grip time, as in the abstract sweep.
        entity.reserved_by = robot_id
        robot.pending = ("push", (entity.entity_id,))
        robot.busy_steps = max(1, round(robot.spec.grip_time / self.physics_dt))
        return None

    def request_push_end(self, robot_id: int) -> WorldEvent | None:
        """The sweeper leaves the single it pushes where it is (or lets go of it while taking hold)."""
        robot = self.robots[robot_id]
        if robot.pending is not None and robot.pending[0] == "push":
            entity_id = robot.pending[1][0]
            self.entities[entity_id].reserved_by = 0
            robot.pending = None
            robot.busy_steps = 0
            self._events.append(WorldEvent(self.time, "push_ended", robot_id, (entity_id,)))
            return None
        if not robot.pushing:
            return self._rejected(robot_id, (), "not pushing")
        if robot.pending is not None and robot.pending[0] == "cluster":
            # The single reached its partner and the sweeper is already letting go (release time);
            # ending the push now as well would leave the pending cluster without a push to end.
            return self._rejected(robot_id, (robot.pushing,), "already letting go")
        entity_id = self._end_push(robot)
        self._events.append(WorldEvent(self.time, "push_ended", robot_id, (entity_id,)))
        return None

    def stop_robot(self, robot_id: int, reason: str) -> WorldEvent:
        """Take a robot out (fault): what it carries or pushes is dropped where it stands."""
        robot = self.robots[robot_id]
        if not robot.active:
            return WorldEvent(self.time, "stopped", robot_id, (), reason)
        dropped = tuple(robot.carried)
        if robot.pushing:
            self._end_push(robot)
        if robot.pending:
            for entity_id in robot.pending[1]:
                if self.entities[entity_id].reserved_by == robot_id:
                    self.entities[entity_id].reserved_by = 0
        robot.pending = None
        robot.busy_steps = 0
        self._put_down(robot, deliver=False)
        robot.linear = robot.angular = 0.0
        robot.active = False
        self._active = None
        self.space.remove(robot.body, robot.shape)
        return WorldEvent(self.time, "stopped", robot_id, dropped, reason)

    # -- stepping ----------------------------------------------------------------------------
    def step(self, duration: float) -> list[WorldEvent]:
        """Advance by ``duration`` (rounded to whole substeps, at least one); return what happened."""
        motion = self._motion()
        motion.take_commands()
        for _ in range(max(1, round(duration / self.physics_dt))):
            self._substep(motion)
        motion.give_distances()
        events, self._events = self._events, []
        return events

    def _substep(self, motion: _Motion) -> None:
        # The bodies are read and written in batches and the per-robot arithmetic is compiled
        # (core.robot_motion): per robot and substep, five to seven pymunk calls and their Python cost
        # (2.6 us at 50 robots) were three times pymunk's own step.
        fast = kernels.fast()
        state = self._state_batch.read(self.space)
        rows = motion.rows(self._state_batch.buffer)
        fast.robot_velocities(state, rows, motion.linear, motion.angular, motion.busy,
                              self._velocities(len(state) // STATE_WIDTH))
        self._velocity_batch.write(self.space)
        self.space.step(self.physics_dt)
        self.substeps += 1
        after = self._position_batch.read(self.space)
        if fast.settle_robots(after, state, rows, motion.radii, motion.half_w, motion.half_h, motion.first,
                              motion.second, motion.reach_squared, motion.margin, motion.distance, motion.xs, motion.ys,
                              motion.moved, SQUARE):
            for i in np.flatnonzero(motion.moved).tolist():
                _set_body_position(motion.robots[i].body._body, (float(motion.xs[i]), float(motion.ys[i])))
        if motion.handling:
            self._handle(motion)

    def _handle(self, motion: _Motion) -> None:
        """What pushes or waits on a grip or release: the single it pushes follows it, its wait counts down."""
        for i in motion.handling:
            robot = motion.robots[i]
            if robot.pushing:
                self._push_along(robot, float(motion.xs[i]), float(motion.ys[i]))
            if robot.busy_steps:
                robot.busy_steps -= 1
                if robot.busy_steps == 0:
                    self._finish_pending(robot)
            # A load or speed limit changes only as a wait begins or ends.
            if motion.busy[i] != (robot.busy_steps > 0):
                motion.take_command(i)
        motion.handling = [i for i in motion.handling if _handles(motion.robots[i])]

    def _motion(self) -> _Motion:
        """The active robots' arrays for the substep kernels; made again only after a robot is stopped or a
        trial starts (the only changes of who is active)."""
        if self._active is None:
            self._active = _Motion([robot for robot in self.robots.values() if robot.active])
        return self._active

    def _velocities(self, bodies: int) -> np.ndarray:
        """The velocity batch's array, one row per body of the space (its buffer points into it)."""
        if len(self._velocity_rows) != VELOCITY_WIDTH * bodies:
            self._velocity_rows = np.empty(VELOCITY_WIDTH * bodies)
            self._velocity_batch.buffer.set_float_buf(self._velocity_rows)
        return self._velocity_rows

    def _push_along(self, robot: _Robot, x: float, y: float) -> None:
        """Move the single the robot pushes ahead of it; (x, y) is the robot's position."""
        entity = self.entities[robot.pushing]
        ahead = robot.spec.radius + self.field.entity_radius
        angle = _body_angle(robot.body._body)
        ex = x + ahead * math.cos(angle)
        ey = y + ahead * math.sin(angle)
        half_w = self.field.width / 2.0 - self.field.entity_radius
        half_h = self.field.height / 2.0 - self.field.entity_radius
        _set_body_position(entity.body._body, (min(max(ex, -half_w), half_w), min(max(ey, -half_h), half_h)))
        self.space.reindex_shapes_for_body(entity.body)
        if robot.pending is None:
            partner = self._touching_single(entity)
            if partner is not None:
                # A reached B: the sweeper lets go (release time); then they are a cluster.
                robot.pending = ("cluster", (entity.entity_id, partner.entity_id))
                robot.busy_steps = max(1, round(robot.spec.release_time / self.physics_dt))

    def _finish_pending(self, robot: _Robot) -> None:
        kind, entity_ids = robot.pending
        robot.pending = None
        if kind == "push":
            entity = self.entities[entity_ids[0]]
            entity.reserved_by = 0
            entity.pushed_by = robot.spec.robot_id
            robot.pushing = entity.entity_id
            self._push_along(robot, *robot.body.position)
            self._events.append(WorldEvent(self.time, "push_started", robot.spec.robot_id, entity_ids))
        elif kind == "cluster":
            moved, partner = (self.entities[e] for e in entity_ids)
            self._end_push(robot)
            if partner.state == SINGLE and not partner.pushed_by and not partner.reserved_by:
                self._make_cluster(moved, partner, robot.spec.robot_id)
            else:
                self._events.append(WorldEvent(self.time, "push_ended", robot.spec.robot_id, (moved.entity_id,)))
        elif kind == "grip":
            for entity_id in entity_ids:
                entity = self.entities[entity_id]
                entity.reserved_by = 0
                entity.state = CARRIED
                entity.carrier_id = robot.spec.robot_id
                entity.cluster_id = 0
                entity.body.position = robot.body.position
                self.space.remove(entity.body, entity.shape)
                robot.carried.append(entity_id)
            self.version += 1
            self._events.append(WorldEvent(self.time, "gripped", robot.spec.robot_id, entity_ids))
        else:
            delivered = self._put_down(robot, deliver=True)
            self._events.append(WorldEvent(self.time, "released", robot.spec.robot_id, entity_ids))
            if delivered:
                self._events.append(WorldEvent(self.time, "delivered", robot.spec.robot_id, entity_ids))

    def _put_down(self, robot: _Robot, deliver: bool) -> bool:
        """Put the carried entities down at the robot; True when they were delivered home."""
        if not robot.carried:
            return False
        x, y = robot.body.position
        at_home = math.hypot(x - self.field.home_x, y - self.field.home_y) <= self.field.home_radius
        placed = []
        for k, entity_id in enumerate(robot.carried):
            entity = self.entities[entity_id]
            entity.carrier_id = 0
            if deliver and at_home:
                entity.state = DELIVERED
                self._delivered += 1
                entity.body.position = (x, y)
                self.last_delivery = self.time
                continue
            # Two entities put down side by side, a cluster's width apart, so they stay one cluster.
            offset = (k - (len(robot.carried) - 1) / 2.0) * 2.0 * self.field.entity_radius
            entity.body.position = (x + offset * -math.sin(robot.body.angle), y + offset * math.cos(robot.body.angle))
            entity.state = SINGLE
            self.space.add(entity.body, entity.shape)
            placed.append(entity)
        robot.carried = []
        self.version += 1
        for entity in placed:
            if entity.state == SINGLE:
                partner = self._touching_single(entity)
                if partner is not None:
                    self._make_cluster(entity, partner, robot.spec.robot_id)
        return deliver and at_home

    def _end_push(self, robot: _Robot) -> int:
        entity = self.entities[robot.pushing]
        entity.pushed_by = 0
        robot.pushing = 0
        self.version += 1
        return entity.entity_id

    def _touching_single(self, entity: _Entity) -> _Entity | None:
        """The lowest-id free single whose cluster sensor overlaps this entity's (None if none)."""
        touching = []
        for hit in self.space.shape_query(entity.shape):
            other = self._entity_of_shape.get(id(hit.shape))
            if other is not None and other is not entity and other.state == SINGLE and not other.pushed_by \
                    and not other.reserved_by:
                touching.append(other)
        return min(touching, key=lambda e: e.entity_id) if touching else None

    def _make_cluster(self, a: _Entity, b: _Entity, robot_id: int) -> None:
        a.state = b.state = CLUSTERED
        a.cluster_id, b.cluster_id = b.entity_id, a.entity_id
        self.version += 1
        self._events.append(WorldEvent(self.time, "clustered", robot_id, (a.entity_id, b.entity_id)))

    def _cluster_all(self) -> None:
        for entity in sorted(self.entities.values(), key=lambda e: e.entity_id):
            if entity.state == SINGLE:
                partner = self._touching_single(entity)
                if partner is not None:
                    self._make_cluster(entity, partner, 0)

    def _rejected(self, robot_id: int, entity_ids, problem: str) -> WorldEvent:
        return WorldEvent(self.time, "rejected", robot_id, tuple(int(e) for e in entity_ids), problem)

    # -- observation -------------------------------------------------------------------------
    def robot_pose(self, robot_id: int) -> tuple[float, float, float]:
        """(x, y, yaw) of a robot, yaw wrapped to (-pi, pi]."""
        body = self.robots[robot_id].body
        angle = _body_angle(body._body)
        x, y = _xy(body)
        return x, y, math.atan2(math.sin(angle), math.cos(angle))

    def active_ids(self) -> tuple[int, ...]:
        """Ids of the robots still stepped, ascending (the same tuple until one is stopped or a trial starts)."""
        return self._motion().ids

    def active_robot_ids(self) -> list[int]:
        """Ids of the robots still stepped, ascending, as a list of the caller's own."""
        return list(self._motion().ids)

    def _placing_body(self, entity: _Entity) -> pymunk.Body:
        """The body whose position is the entity's: a carried one stands where its carrier is (the same doubles a
        body moved along with the carrier at every substep would hold), any other at its own body."""
        return self.robots[entity.carrier_id].body if entity.state == CARRIED else entity.body

    def entity_xy(self, entity_id: int) -> tuple[float, float]:
        """Where an entity is (``_placing_body``)."""
        return _xy(self._placing_body(self.entities[entity_id]))

    def entity_views(self) -> list[EntityView]:
        """Every entity of the trial, ascending id (delivered ones included, at their drop point)."""
        views = []
        for e in self._in_id_order:
            x, y = _xy(self._placing_body(e))
            views.append(EntityView(e.entity_id, x, y, e.state, e.cluster_id, e.carrier_id))
        return views

    def all_delivered(self) -> bool:
        """True when every entity of the trial is home (counted as they are delivered: asked every tick)."""
        return bool(self.entities) and self._delivered == len(self.entities)

    def distance_travelled(self, robot_id: int) -> float:
        """Path length the robot has driven this trial, m."""
        return self.robots[robot_id].distance

    def is_busy(self, robot_id: int) -> bool:
        """True while the robot grips or releases (it cannot move)."""
        return self.robots[robot_id].busy_steps > 0

    def pushing(self, robot_id: int) -> int:
        """Id of the single the robot pushes, 0 when none."""
        return self.robots[robot_id].pushing


@lru_cache(maxsize=8)
def _pair_table(radii: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pair (i < j) in loop order, as index arrays, and each pair's squared reach (r_i + r_j + margin)^2.

    A team's radii do not change, so this is made once per set of active robots, not every substep."""
    first, second = np.triu_indices(len(radii), 1)
    r = np.array(radii)
    reach = r[first] + r[second] + SEPARATION_MARGIN
    return first, second, reach * reach


def robot_physics_from_scenario(scenario: Scenario) -> list[RobotPhysics]:
    """Each robot's physical parameters from its type in the scenario, in robot-id order."""
    result = []
    for robot in scenario.robots:
        kind = scenario.robot_types[robot.type]
        result.append(RobotPhysics(robot.id, kind.name, kind.radius, kind.speed, kind.carry_speed, kind.sweep_speed,
                                   kind.capacity, kind.can_sweep, kind.grip_time, kind.release_time))
    return result


def field_geometry_from_scenario(scenario: Scenario) -> FieldGeometry:
    """Field, home disc and entity geometry of the scenario."""
    f, e = scenario.field, scenario.entities
    return FieldGeometry(f.width, f.height, f.home_x, f.home_y, f.home_radius, e.radius, e.cluster_distance)


def start_poses(scenario: Scenario) -> np.ndarray:
    """Where robots stand at the start of every trial, shape (m, 3): the abstract simulator's start
    positions (evenly on the home disc's rim, ``core.trainer.start_positions``), facing outward."""
    xy = start_positions(scenario)
    yaw = np.arctan2(xy[:, 1] - scenario.field.home_y, xy[:, 0] - scenario.field.home_x)
    return np.column_stack([xy, yaw])


def world_from_scenario(scenario: Scenario, physics_dt: float, max_angular_speed: float = math.pi) -> PhysicsWorld:
    """A PhysicsWorld with the scenario's field and robots (entities come with ``reset``)."""
    return PhysicsWorld(field_geometry_from_scenario(scenario), robot_physics_from_scenario(scenario), physics_dt,
                        max_angular_speed)


def load_kernels(scenario: Scenario, physics_dt: float) -> None:
    """Load the substep's compiled kernels into this process now, by stepping a throwaway world of the
    scenario once: a process's first numba call loads its runtime and code (0.8 s of CPU in world_sim),
    which a node pays while it starts rather than in its first tick."""
    world_from_scenario(scenario, physics_dt).step(physics_dt)
