"""One robot's decisions and action execution, without ROS: what the ``robot`` node runs each tick.

The robot node translates its subscriptions into an :class:`Observation` (sim time, the active
robots' poses, the entity list), calls :meth:`RobotAgent.step`, and publishes the returned command,
gripper requests and decision records. Everything here is a function of the observations and the
robot's own seeded generator, so in lockstep the same seed replays the same trial.

Decisions use the core (the same code as the batch trainer): the eq. 6 abstract state from counted
entities and active robots, the role learner (Boltzmann, eq. 4), the path learner (eq. 7 update,
eq. 8 choice), the action masks and target rules, and the intent estimator on the other robots'
pose histories for eq. 9's filtering and the abort rule. Execution (go to the target, grip, go
home, release; or go behind single A, push it to single B) uses the fixed go-to-goal controller.

Under a scenario's ``observation:`` block the agent first filters the observation through its sensor
(``sense``, ``robot.sensor``: the core's observation rule on the world's lists), and everything above
works on what the robot sees: the entities it knows of at their believed positions, the robots in
sight. A robot that knows of nothing it could do searches the field (``searches``).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from social_foraging.core import actions as act
from social_foraging.core import kernels
from social_foraging.core.abstract_state import build_abstract_state, state_encoding
from social_foraging.core.learners import (IntentEstimator, PathLearner, QTable, RoleLearner, SharedPoses,
                                           available_actions)
from social_foraging.core.observation import robot_generators
from social_foraging.core.scenario import ROLE_NAMES, Scenario
from social_foraging.core.social_structure import build_social_structure
from social_foraging.core.trainer import Condition, q_floor
from social_foraging.memo import last_call
from social_foraging.robot.go_to_goal import ControllerGains, Neighbour, arrived, go_to_goal, turn_to, wrap_angle
from social_foraging.robot.sensor import SEARCH_MARGIN, EntityArrays, Sensor, entity_arrays
from social_foraging.world.entity_view import CLUSTERED, DELIVERED, GRIP_MARGIN, SINGLE, EntityView

GRIP, RELEASE, PUSH_START, PUSH_END = 0, 1, 2, 3     # GripperCommand constants
STRAIGHT_TOLERANCE = 0.3                              # rad between displacement and yaw for "driving straight"
# Parking slots on a ring around home, one per robot, at least this many widest-robot diameters apart:
# a gap of two diameters lets a carrier through. Closer slots fence home in once most robots are idle
# (at 50 robots on a ring 1 m outside the disc the gaps were a quarter of a diameter: carriers never got in).
PARK_SPACING_DIAMETERS = 3.0
PARK_STOP = 0.1                                       # m from its slot at which a robot counts as parked
STARTED, COMPLETED, ABORTED = 0, 1, 2                 # ActionState status constants
_NO_HEADINGS = np.zeros((0, 5))                       # the rows of no robot approaching (``RobotAgent._approaching``)


def robot_noise(seed: int, robot_id: int, n_robots: int) -> np.random.Generator:
    """Robot ``robot_id``'s noise generator for experiment ``seed``: the core's (``robot_generators``), the
    same in the in-process team, the ROS robot nodes, ``physical_v0`` and the abstract simulator."""
    return robot_generators(seed, n_robots)[robot_id - 1]


@last_call
def pose_table(poses: dict[int, tuple[float, float, float]]) -> tuple[list[int], np.ndarray]:
    """The robot ids of ``poses`` in its order and their (x, y) as an (n, 2) array; the same dict object (the
    same tick's poses: an observation's dicts are never changed once made) is converted once, for every agent of
    the process."""
    return list(poses), np.array([pose[:2] for pose in poses.values()], dtype=float).reshape(-1, 2)


@last_call
def pose_distances(poses: dict[int, tuple[float, float, float]]) -> tuple[list[int], dict[int, int], np.ndarray]:
    """``pose_table``'s ids, the row of each id, and the squared distances between every two robots (row i, column
    j: dx * dx + dy * dy with dx = x_j - x_i, as each robot would work out from its own pose); the same dict
    object is worked out once, for every agent of the process."""
    ids, xy = pose_table(poses)
    dx = xy[None, :, 0] - xy[:, None, 0]
    dy = xy[None, :, 1] - xy[:, None, 1]
    return ids, {rid: k for k, rid in enumerate(ids)}, dx * dx + dy * dy


# Up to this many robots an agent finds its near robots by a loop over the poses (``near_by_loop``), not from the
# shared table of squared gaps (``near_by_table``): at 10 robots the loop took 3.0 us, a row of the shared table
# 4.5 and a table of its own 20.4 (timeit; one robot to a process makes its own).
SMALL_TEAM = 10


def near_by_loop(poses: dict[int, tuple[float, float, float]], x: float, y: float, near: float) -> list[int]:
    """The ids of ``poses``, in its order, with dx * dx + dy * dy < ``near`` (dx = x_j - x, dy = y_j - y): 0.9 us
    at 5 robots (timeit)."""
    found = []
    for rid, (ox, oy, _) in poses.items():
        dx, dy = ox - x, oy - y
        if dx * dx + dy * dy < near:
            found.append(rid)
    return found


def near_by_table(poses: dict[int, tuple[float, float, float]], robot_id: int, x: float, y: float,
                  near: float, bound: float) -> list[int]:
    """``near_by_loop`` from the table of ``pose_distances`` (the same subtractions and products), which the agents
    of a process share: robot ``robot_id``'s pairs under ``bound`` (``near_pairs``), those under ``near`` of them
    (``near`` at most ``bound``); from a point that is not the robot's pose, its own gaps to every pose."""
    ids, row_of, squared = pose_distances(poses)
    if robot_id in row_of and poses[robot_id][:2] == (x, y) and near <= bound:
        return [ids[k] for k, gap in near_pairs(poses, bound).get(row_of[robot_id], ()) if gap < near]
    xy = pose_table(poses)[1]
    dx, dy = xy[:, 0] - x, xy[:, 1] - y
    return [ids[k] for k in np.flatnonzero(dx * dx + dy * dy < near).tolist()]


@last_call
def near_pairs(poses: dict[int, tuple[float, float, float]], bound: float) -> dict[int, list[tuple[int, float]]]:
    """Each row of ``pose_distances``' table with the rows under squared distance ``bound`` of it, ascending, and
    those squared distances; one pass over the table for every agent of the process (at 50 robots a row's own test
    took each agent 8.4 us a tick, the whole table 9.6 us, timeit)."""
    _ids, _row_of, squared = pose_distances(poses)
    rows, columns = np.nonzero(squared < bound)
    pairs: dict[int, list[tuple[int, float]]] = {}
    for row, column, gap in zip(rows.tolist(), columns.tolist(), squared[rows, columns].tolist()):
        pairs.setdefault(row, []).append((column, gap))
    return pairs


def _midpoint(xy: np.ndarray, ks: list[int]) -> tuple[float, float, float]:
    """The mean position of the entities at rows ``ks`` of ``xy`` and the largest distance from it to one of them.

    numpy's own arithmetic (a left-to-right sum, then C's hypot) on Python floats: for the one or two targets of an
    action, the array calls cost several times the sums. One target is its own midpoint, at a distance of 0."""
    if len(ks) == 1:
        tx, ty = xy[ks[0]].tolist()
        return tx, ty, 0.0
    points = [xy[k].tolist() for k in ks]
    tx, ty = points[0]
    for px, py in points[1:]:
        tx, ty = tx + px, ty + py
    tx, ty = tx / len(points), ty / len(points)
    return tx, ty, max(float(np.hypot(px - tx, py - ty)) for px, py in points)


def parking_ring_radius(scenario: Scenario) -> float:
    """Radius of the ring around home where idle robots park, one slot each, ``PARK_SPACING_DIAMETERS``
    widest diameters apart, inside the field."""
    widest = 2.0 * max(kind.radius for kind in scenario.robot_types.values())
    spec = scenario.field
    return min(max(spec.home_radius + 1.0, scenario.n_robots * PARK_SPACING_DIAMETERS * widest / (2.0 * math.pi)),
               max(spec.home_radius + 1.0, min(spec.width, spec.height) / 2.0 - widest))


@dataclass(frozen=True)
class Observation:
    """What a robot receives at one tick (the world's lists), or what it sees of them (``RobotAgent.sense``:
    then ``poses`` are the robots in sight, ``seen`` the entities it knows of, ``proximity`` the true poses
    its controller avoids)."""

    now: float                                       # sim time, s
    trial_index: int
    trial_running: bool
    active_ids: tuple[int, ...]
    poses: dict[int, tuple[float, float, float]]     # active robots' (x, y, yaw), own included
    entities: tuple[EntityView, ...]
    seen: EntityArrays | None = None                 # None: every entity of ``entities``, exactly
    proximity: dict[int, tuple[float, float, float]] | None = None    # None: ``poses``

    @cached_property
    def active(self) -> frozenset[int]:
        """``active_ids`` as a set."""
        return frozenset(self.active_ids)


@dataclass(frozen=True)
class RoleRecord:
    """A role choice, for /robot_N/role."""

    now: float
    role: str
    q_values: tuple[float, ...]
    probabilities: tuple[float, ...]
    temperature: float
    singles: int
    clusters: int
    active_p2: int
    active_s_p1: int
    mu: bool
    state_index: int


@dataclass(frozen=True)
class ActionRecord:
    """An action start, completion or abort, for /robot_N/action."""

    now: float
    role: str
    action: str
    target_ids: tuple[int, ...]
    episode_index: int
    trial_index: int
    status: int
    last_reward: float
    filtered_by_higher_rank: bool
    aborted_by_higher_rank: bool


@dataclass
class StepOutput:
    """What the robot does at one tick."""

    linear: float = 0.0
    angular: float = 0.0
    gripper: list[tuple[int, tuple[int, ...]]] = field(default_factory=list)
    roles: list[RoleRecord] = field(default_factory=list)
    actions: list[ActionRecord] = field(default_factory=list)


@dataclass
class TrialTally:
    """Per-trial counts reported by run_team."""

    roles: list[str] = field(default_factory=list)
    completed: int = 0
    aborted: int = 0
    aborted_by_higher_rank: int = 0
    filtered_choices: int = 0


@dataclass
class _Action:
    role: int
    action: int
    targets: tuple[int, ...]        # entity ids; sweep: (moved single A, partner B)
    state_index: int
    started: float
    phase: str
    reward_factor: float = 1.0      # leader-follower factor of the path reward (social condition)
    deadline: float = math.inf
    filtered: bool = False


@dataclass(frozen=True)
class _Episode:
    """An ended episode waiting for its update at the next decision (as in the trainer)."""

    state_index: int
    role: int
    action: int
    reward: float


class RobotAgent:
    """The decision and execution logic of one robot (see module docstring).

    The decision rules mirror ``core.abstract_sim`` one for one, on observed data: the trainer's
    "higher-ranked robot approaching" becomes "higher-ranked robot seen moving and carrying
    nothing", its known heading becomes the heading estimated from the pose history.
    """

    def __init__(self, scenario: Scenario, robot_id: int, rng: np.random.Generator,
                 condition: Condition | None = None, learn: bool = True, gains: ControllerGains | None = None,
                 trial_offset: int = 0, table: QTable | None = None,
                 noise_rng: np.random.Generator | None = None, shared_poses: SharedPoses | None = None) -> None:
        """``trial_offset``: trials already learned (a loaded policy's count), for the schedules.

        ``table``: this robot's learned table from a policy (an empty one when None); a learning
        agent updates it in place. ``noise_rng``: the robot's own noise generator under the scenario's
        observation model (``robot_noise``), needed only when the scenario has an ``observation:`` block.
        ``shared_poses``: the pose histories of agents given the same observations every tick (one team's
        agents in one process); used under full observability only, where it gives the same results.
        """
        self.scenario = scenario
        self.robot_id = int(robot_id)
        self.index = self.robot_id - 1
        self.kind = scenario.robot_types[scenario.robots[self.index].type]
        self.park_radius = parking_ring_radius(scenario)
        self.rng = rng
        self.condition = condition or Condition.social_default()
        self.learn = bool(learn)
        self.gains = gains or ControllerGains()
        self.trial_offset = int(trial_offset)
        self.structure = build_social_structure(scenario)
        self.encoding = state_encoding(scenario)
        self.rank = int(self.structure.rank[self.index])
        # Only higher-ranked robots' motion is ever read (their right of way, eq. 9's filtering, the abort rule):
        # the others' poses are not tracked.
        self.superiors = frozenset(rid for rid in range(1, scenario.n_robots + 1)
                                   if self.structure.rank[rid - 1] < self.rank)
        self.superior_ids = tuple(sorted(self.superiors))
        self.robots_by_rank = tuple(sorted(range(1, scenario.n_robots + 1),
                                           key=lambda rid: (int(self.structure.rank[rid - 1]), rid)))
        self._aligned_out = np.zeros(scenario.n_robots, dtype=np.int64)    # aligned_targets' output, reused
        self._active_p2: tuple[tuple[int, ...] | None, int] = (None, 0)   # (active ids, how many are P2)
        self._roles_possible: tuple | None = None     # (entity view, active ids, whether a role can be available)
        self.radius_of = [0.0] + [scenario.robot_types[r.type].radius for r in scenario.robots]   # by robot id
        social = self.condition.social
        leader = int(self.structure.leader[self.index]) if social else -1
        self.leader_id = leader + 1 if leader >= 0 else 0
        self.static_mask = act.static_action_mask(self.kind.capacity, self.kind.can_sweep,
                                                  self.structure.leader[self.index] >= 0, social)
        learning = scenario.learning
        preference = (self.structure.role_preference[self.index] if self.condition.role_preference
                      else np.ones(act.N_ROLES))
        self.table = table if table is not None else QTable(q_floor(scenario))
        self.role_learner = RoleLearner(self.table, preference, learning.alpha, learning.gamma)
        self.path_learner = PathLearner(self.table, learning.alpha, learning.gamma, learning.temporal_weight,
                                        optimistic=self.condition.optimistic_update,
                                        temporal=self.condition.temporal_tiebreak)
        self.intent = IntentEstimator(max_cross=self.kind.radius + scenario.entities.radius,
                                      shared=shared_poses if scenario.observation.full else None)
        self.reach = self.kind.radius + scenario.entities.radius + GRIP_MARGIN
        self._init_sensing(scenario, noise_rng)
        self.trial_index = -1
        self.trial_closed = False
        self.current: _Action | None = None
        self.pending: _Episode | None = None
        self.closed_episode: _Episode | None = None     # the last trial's final episode, for an outside learner
        self.episode_index = 0
        self.last_reward = 0.0
        self.tally = TrialTally()
        self.tallies: dict[int, TrialTally] = {}
        self._view_cache: tuple | None = None

    def _init_sensing(self, scenario: Scenario, noise_rng: np.random.Generator | None) -> None:
        """The sensor under partial observability (None under full), and the estimator of close robots' motion."""
        self.sensor = None
        if not scenario.observation.full:
            if noise_rng is None:
                raise ValueError(f"robot {self.robot_id}: the scenario has an observation block, and the agent "
                                 "was given no noise generator (robot_noise)")
            self.sensor = Sensor(scenario, self.robot_id, noise_rng, self.reach)
        # Whether a robot close by moves (its right of way): from the poses the robot sees, or under partial
        # observability from the true ones of the proximity sensing (noisy poses make a parked robot
        # look as if it moved, and a robot giving way to it waited for ever).
        self.motion = self.intent if self.sensor is None else IntentEstimator(max_cross=self.intent.max_cross)
        # Only a robot within this distance can be a neighbour within one estimator window (both driving
        # at full speed toward each other): the others' motion is not tracked (at 50 robots it was the tick's
        # largest part).
        kinds = scenario.robot_types.values()
        fastest = max(max(k.speed, k.carry_speed, k.sweep_speed or 0.0) for k in kinds)
        widest = max(k.radius for k in kinds)
        # Squared centre distance beyond which no robot can be within avoid range: a bound on the exact test
        # of _neighbours with room for rounding, so it only saves that test on the robots far away.
        self.near_squared = (self.gains.avoid_range + self.kind.radius + widest) ** 2 * (1.0 + 1e-6)
        # The same bound for the widest kind: every agent of a team passes this one to ``near_pairs``.
        self.near_bound = (self.gains.avoid_range + widest + widest) ** 2 * (1.0 + 1e-6)
        self.motion_zone = self.gains.avoid_range + self.kind.radius + widest + 2.0 * self.motion.window * fastest

    # -- observation helpers -----------------------------------------------------------------
    def _view(self, obs: Observation) -> EntityArrays:
        """The entities the robot knows of, as arrays: what its sensor sees (``obs.seen``), or under full
        observability the published list, rebuilt only when a new list arrives (the same tuple object is the
        same list: a robot node keeps the last one it received)."""
        if obs.seen is not None:
            return obs.seen
        if self._view_cache is not None and self._view_cache[0] is obs.entities:
            return self._view_cache[1]
        view = entity_arrays(obs.entities)
        self._view_cache = (obs.entities, view)
        return view

    def _driving_straight(self, obs: Observation, rid: int) -> tuple | None:
        """The intent estimator's heading of a robot seen driving straight (its displacement over the
        window agrees with its yaw), else None: a robot turning on the spot shows no intent yet. Agents that
        share their pose histories see the same poses, so the first to ask answers for all this tick."""
        shared = self.intent.shared
        if shared is not None and ("straight", rid) in shared.derived:
            return shared.derived["straight", rid]
        heading = self.intent.heading(rid, obs.now)
        if heading is not None and (not heading[4] or abs(wrap_angle(math.atan2(heading[3], heading[2])
                                                                     - obs.poses[rid][2])) > STRAIGHT_TOLERANCE):
            heading = None
        if shared is not None:
            shared.derived["straight", rid] = heading
        return heading

    def _approaching_superiors(self, obs: Observation, view: EntityArrays) -> list[tuple[int, tuple]]:
        """Higher-ranked active robots seen approaching something: (id, heading) of each one driving straight
        and carrying nothing. Its users ask whether any superior does, and which entities some superior heads
        for, so the order does not matter."""
        if self.intent.shared is None:       # only the rows: the table is for ``aligned_targets``
            return self._approaching_rows(obs, view, self.superior_ids)
        return self._approaching(obs, view)[0]

    def _approaching(self, obs: Observation, view: EntityArrays) -> tuple[list[tuple[int, tuple]], np.ndarray]:
        """``_approaching_superiors`` and their rows for ``aligned_targets``: x, y, hx, hy and the max_cross (the
        robot's radius and the entity's). Agents that share their pose histories see the same robots approaching: the first to ask
        this tick lists them all, in rank order, and each agent takes the ones ranked above it."""
        shared = self.intent.shared
        if shared is None:
            rows = self._approaching_rows(obs, view, self.superior_ids)
            return rows, self._heading_table(rows)
        known = shared.derived.get("approaching")
        if known is None or known[0] is not obs.poses or known[1] is not view or known[2] is not obs.active_ids:
            rows = self._approaching_rows(obs, view, self.robots_by_rank)
            table = self._heading_table(rows)
            ranks = [int(self.structure.rank[rid - 1]) for rid, _ in rows]
            known = (obs.poses, view, obs.active_ids, rows, table, ranks)
            shared.derived["approaching"] = known
        count = bisect.bisect_left(known[5], self.rank)
        return known[3][:count], known[4]

    def _approaching_rows(self, obs: Observation, view: EntityArrays,
                          candidates: tuple[int, ...]) -> list[tuple[int, tuple]]:
        """Of the robots ``candidates`` (in their order), those active and seen driving straight, carrying nothing:
        (id, heading) of each."""
        rows = []
        active = obs.active
        for rid in candidates:
            if rid not in active or rid not in obs.poses or rid in view.carriers:
                continue
            heading = self._driving_straight(obs, rid)
            if heading is not None:
                rows.append((rid, heading))
        return rows

    def _heading_table(self, rows: list[tuple[int, tuple]]) -> np.ndarray:
        """The rows of ``aligned_targets`` for the (id, heading) ``rows``: x, y, hx, hy and the max_cross (the
        robot's radius and the entity's)."""
        if not rows:
            return _NO_HEADINGS
        entity_radius = self.scenario.entities.radius
        return np.array([(h[0], h[1], h[2], h[3], self.radius_of[rid] + entity_radius) for rid, h in rows],
                        dtype=float).reshape(-1, 5)

    def _neighbours(self, obs: Observation) -> list[Neighbour]:
        """Other robots for the controller; a moving higher-ranked robot has right of way.

        Only robots the controller can react to are listed: go_to_goal ignores a robot whose gap is
        ``avoid_range`` or more (the same test, on the same numbers), and estimating every far robot's
        heading made this the m^2 part of a large team's tick. The test runs only on the robots that
        ``near_squared`` keeps (``_near_ids``). Under partial observability these are the
        true poses (``obs.proximity``: collision avoidance is short-range sensing, not the observation model).
        """
        result = []
        x, y, _ = obs.poses[self.robot_id]
        poses = obs.poses if obs.proximity is None else obs.proximity
        for rid in self._near_ids(poses, x, y):
            if rid == self.robot_id:
                continue
            ox, oy, _ = poses[rid]
            other_radius = self.radius_of[rid]
            if math.hypot(ox - x, oy - y) - self.kind.radius - other_radius >= self.gains.avoid_range:
                continue
            heading = self.motion.heading(rid, obs.now) if rid in self.superiors else None
            result.append(Neighbour(ox, oy, other_radius, heading is not None and heading[4]))
        return result

    def _near_ids(self, poses: dict[int, tuple[float, float, float]], x: float, y: float) -> list[int]:
        """The ids of ``poses``, in its order, whose squared centre distance from (x, y) is under ``near_squared``:
        by a loop over the poses in a team of up to SMALL_TEAM robots, else from the table the agents of a process
        share."""
        if len(poses) <= SMALL_TEAM:
            return near_by_loop(poses, x, y, self.near_squared)
        return near_by_table(poses, self.robot_id, x, y, self.near_squared, self.near_bound)

    def _aligned(self, obs: Observation, view: EntityArrays) -> tuple[list[tuple[int, tuple]], list[int],
                                                                      dict[int, list[int]]]:
        """My approaching superiors (``_approaching``), then for every row of its table the entity (row) whose
        ``aligned_target`` among those on the field it is (-1: none), and by entity the table's rows aligned with
        it, ascending: the first ``len(superiors)`` rows are my superiors'. Agents that share their pose histories
        share the table of every robot approaching, and its targets are worked out once per tick for all of them,
        in one kernel call (a call per superior and agent, in the filtering and the abort rule, each cost its
        dispatch)."""
        rows, table = self._approaching(obs, view)
        if not len(table):
            return rows, [], {}
        shared = self.intent.shared
        known = shared.derived.get("aligned") if shared is not None else None
        if known is None or known[0] is not table or known[1] is not view:
            out = self._aligned_out             # a robot approaching is one of the team: never more rows
            kernels.fast().aligned_targets(table, len(table), view.xy, view.on_field, out)
            targets = out[:len(table)].tolist()
            by_target: dict[int, list[int]] = {}
            for row, e in enumerate(targets):
                if e >= 0:
                    by_target.setdefault(e, []).append(row)
            known = (table, view, targets, by_target)
            if shared is not None:
                shared.derived["aligned"] = known
        return rows, known[2], known[3]

    def decision_inputs(self, obs: Observation, view: EntityArrays):
        """State index, masks and filtered target sets of the trainer's DECIDE step: (state index, action mask,
        role mask, single_raw, cluster_raw, single_ok, cluster_ok, any filtered, (g, c, n_p2, n_s_p1, mu))."""
        single_raw, cluster_raw = self._unfiltered_targets(view)
        filtered = np.zeros(len(view.ids), dtype=np.bool_)
        if self.condition.filtering:
            superiors, targets, _by_target = self._aligned(obs, view)
            for e in targets[:len(superiors)]:
                if e >= 0:
                    filtered[e] = True
                    if view.state[e] == CLUSTERED and view.partner_index[e] >= 0:
                        filtered[view.partner_index[e]] = True
        else:
            superiors = self._approaching_superiors(obs, view)
        mu = bool(superiors) and self.condition.mu_in_state
        # count_nonzero: the same counts as sum() on the masks, without its reduction machinery.
        singles = int(np.count_nonzero(single_raw))
        clusters = int(np.count_nonzero(view.state == CLUSTERED)) // 2
        p2 = self._active_p2_count(obs.active_ids)
        s_p1 = len(obs.active_ids) - p2
        state_index = build_abstract_state(self.encoding, singles, clusters, p2, s_p1, mu)
        single_ok = single_raw & ~filtered
        partner_filtered = (view.partner_index >= 0) & filtered[view.partner_index]
        cluster_ok = cluster_raw & ~filtered & ~partner_filtered
        mask, roles = available_actions(self.static_mask, int(np.count_nonzero(single_ok)),
                                           int(np.count_nonzero(cluster_ok)), p2 > 0)
        return (state_index, mask, roles, single_raw, cluster_raw, single_ok, cluster_ok,
                bool(filtered.any()), (singles, clusters, p2, s_p1, mu))

    @staticmethod
    def _unfiltered_targets(view: EntityArrays) -> tuple[np.ndarray, np.ndarray]:
        """The singles and the clusters (each by its anchor, the lower row of the pair) the robot could target
        before filtering."""
        return view.state == SINGLE, (view.state == CLUSTERED) & (np.arange(len(view.ids)) < view.partner_index)

    def _active_p2_count(self, active_ids: tuple[int, ...]) -> int:
        """How many of the active robots are of type P2 (worked out again only when a robot stops)."""
        if self._active_p2[0] != active_ids:
            robots = self.scenario.robots
            self._active_p2 = (active_ids, sum(1 for rid in active_ids if robots[rid - 1].type == "P2"))
        return self._active_p2[1]

    def _no_role_possible(self, obs: Observation, view: EntityArrays) -> bool:
        """Whether no role is available whatever the superiors head for: the masks of ``decision_inputs`` on the
        unfiltered targets are empty. Filtering only takes targets away, and an action needs at least so many
        of them, so then the filtered masks are empty too. Worked out once per entity list and active set: an
        idle robot asks every tick (at 50 robots four asks in five found nothing to do)."""
        known = self._roles_possible
        if known is None or known[0] is not view or known[1] != obs.active_ids:
            single_raw, cluster_raw = self._unfiltered_targets(view)
            roles = available_actions(self.static_mask, int(np.count_nonzero(single_raw)),
                                      int(np.count_nonzero(cluster_raw)), self._active_p2_count(obs.active_ids) > 0)[1]
            known = self._roles_possible = (view, obs.active_ids, bool(roles.any()))
        return not known[2]

    # -- the tick ----------------------------------------------------------------------------
    def sense(self, obs: Observation) -> Observation:
        """What this robot sees of the world's lists ``obs`` under the scenario's observation model (one
        ``core.observation.observe`` call); ``obs`` itself under full observability. Called once per tick,
        before ``begin_tick``: it draws the tick's pose noise."""
        if self.sensor is None:
            return obs
        sensed = self.sensor.sense(obs.now, obs.trial_index, obs.poses, obs.entities)
        return Observation(obs.now, obs.trial_index, obs.trial_running, obs.active_ids, sensed.poses, (),
                           sensed.entities, sensed.proximity)

    def step(self, obs: Observation) -> StepOutput:
        """One control tick on the world's lists: sense, learn from what ended, choose what to do next, and steer."""
        out = StepOutput()
        obs = self.sense(obs)
        view = self.begin_tick(obs, out)
        if view is not None:
            search = False
            if self.current is None:
                search = self._choose(obs, view, out)
            self.end_tick(obs, view, out, search)
        return out

    def begin_tick(self, obs: Observation, out: StepOutput) -> EntityArrays | None:
        """A tick's first part: trial bookkeeping, the others' poses into the intent estimate, the running
        action's progress. Returns the entity view when the robot acts this tick (then a decision, if
        ``current`` is None, and ``end_tick``), else None (not active, or the trial is over)."""
        if obs.trial_index != self.trial_index:
            if not self.trial_closed and self.trial_index >= 0:
                self._close_trial(obs, out)
            self.trial_index = obs.trial_index
            self.trial_closed = False
            self.tally = TrialTally()
            self.tallies[self.trial_index] = self.tally
            self.episode_index = 0
            self.last_reward = 0.0
            if self.intent.shared is None:     # a shared history starts afresh with the trial by itself
                for rid in range(1, self.scenario.n_robots + 1):
                    self.intent.forget(rid)
                    self.motion.forget(rid)
        if self.intent.shared is not None:
            self.intent.shared.record(obs.trial_index, obs.now, obs.poses)
        else:
            self.intent.observe_poses(obs.now, obs.poses, self.superiors)
        if self.motion is not self.intent and self.robot_id in obs.poses:
            self._track_motion(obs)
        if self.robot_id not in obs.poses:
            return None
        if not obs.trial_running:
            if not self.trial_closed:
                if self.current is not None:
                    self._progress(obs, self._view(obs), out)
                self._close_trial(obs, out)
            return None
        view = self._view(obs)
        if self.current is not None:
            self._progress(obs, view, out)
        return view

    def _track_motion(self, obs: Observation) -> None:
        """Under partial observability: the true poses of the robots within ``motion_zone`` into ``motion``."""
        mx, my, _ = obs.poses[self.robot_id]
        for rid, (x, y, yaw) in obs.proximity.items():
            if rid not in self.superiors:
                continue
            if math.hypot(x - mx, y - my) < self.motion_zone:
                self.motion.observe(rid, obs.now, x, y, yaw)
            else:
                self.motion.forget(rid)     # back in the zone, its motion is measured afresh

    def end_tick(self, obs: Observation, view: EntityArrays, out: StepOutput, search: bool = False) -> None:
        """A tick's last part: the command of the running action; when there is none, searching (``search``,
        see ``searches``) or parking."""
        if self.current is not None:
            self._steer(obs, view, out)
        elif search:
            self._search(obs, out)
        else:
            self._park(obs, out)

    def searches(self, inputs) -> bool:
        """Whether a robot with no action running and this tick's ``decision_inputs`` searches: its sensor
        has a finite entity range, it knows of nothing it could do, and it does not give way to a superior
        under eq. 9 (``docs/model.md``, "Partial observability")."""
        return self.sensor is not None and self.sensor.searches and not inputs[2].any() and not inputs[7]

    def _close_trial(self, obs: Observation, out: StepOutput) -> None:
        """The trial is over: an action still running ends with it; the last episode is terminal."""
        if self.current is not None:
            self._end(obs, out, ABORTED)
        self.closed_episode = self.pending
        if self.pending is not None and self.learn:
            episode = self.pending
            no_roles = np.zeros(act.N_ROLES, dtype=np.bool_)
            self.role_learner.update(episode.state_index, episode.role, episode.reward, 0, True, no_roles)
            self.path_learner.update(episode.state_index, episode.action, episode.reward, 0, True,
                                     self.trial_offset + self.trial_index,
                                     np.zeros(act.N_ACTIONS, dtype=np.bool_))
        self.pending = None
        self.trial_closed = True

    # -- choosing ----------------------------------------------------------------------------
    def _choose(self, obs: Observation, view: EntityArrays, out: StepOutput) -> bool:
        """Learn from the ended episode and start the next action; True when there is none and the robot searches."""
        if self.pending is None and self.sensor is None and self._no_role_possible(obs, view):
            return False      # what decision_inputs would find (no roles, and no sensor to search with)
        inputs = self.decision_inputs(obs, view)
        state_index, mask, roles = inputs[0], inputs[1], inputs[2]
        if self.pending is not None:
            if self.learn:
                episode = self.pending
                self.role_learner.update(episode.state_index, episode.role, episode.reward, state_index, False, roles)
                self.path_learner.update(episode.state_index, episode.action, episode.reward, state_index, False,
                                         self.trial_offset + self.trial_index, mask)
            self.pending = None
        if not roles.any():
            return self.searches(inputs)
        trial = self.trial_offset + self.trial_index
        tau = self.scenario.learning.temperature.at(trial)
        role = self.role_learner.choose(state_index, roles, self.rng, tau)
        probabilities = self.role_learner.probabilities(state_index, roles, tau)
        singles, clusters, p2, s_p1, mu = inputs[8]
        out.roles.append(RoleRecord(obs.now, ROLE_NAMES[role], tuple(float(q) for q in self.role_learner.values(state_index)),
                                    tuple(float(p) for p in probabilities), float(tau), singles, clusters, p2, s_p1,
                                    bool(mu), state_index))
        self.tally.roles.append(ROLE_NAMES[role])
        path_mask = mask & (act.ROLE_OF_ACTION == role)
        epsilon = self.scenario.learning.exploration.at(trial) if self.learn else 0.0
        action = self.path_learner.choose(state_index, path_mask, self.rng, epsilon)
        if self.learn:
            self.table.mark_chosen(state_index, action)
        self.start_action(obs, view, inputs, role, action, out)
        return False

    def start_action(self, obs: Observation, view: EntityArrays, inputs, role: int, action: int, out: StepOutput) -> None:
        """Start path ``action`` (of ``role``) chosen on ``inputs`` (``decision_inputs`` of this tick): its
        targets by the trainer's rule on the filtered sets, its leader-follower reward factor."""
        state_index, single_raw, cluster_raw, single_ok, cluster_ok, any_filtered = (
            inputs[0], inputs[3], inputs[4], inputs[5], inputs[6], inputs[7])
        me = obs.poses[self.robot_id]
        leader = self._leader_pose(obs, me)
        targets = self._select(action, view, single_ok, cluster_ok, me, leader)
        if targets[0] < 0:
            return
        filtered = False
        if any_filtered:
            raw = self._select(action, view, single_raw, cluster_raw, me, leader)
            filtered = bool(raw[0] != targets[0] or raw[1] != targets[1])
            self.tally.filtered_choices += int(filtered)
        gx, gy = view.xy[targets[0]]
        social = self.scenario.social
        factor = float(kernels.fast().leader_reward_factor(
            self.condition.leader_reward and self.condition.social, self.leader_id > 0, gx, gy, leader[0], leader[1],
            social.leader_radius, social.leader_reward_weight, self.structure.leader_kinship[self.index]))
        ids = tuple(int(view.ids[k]) for k in targets if k >= 0)
        phase = "to_sweep_start" if action >= act.SWEEP_HOME else "to_target"
        self.current = _Action(role, action, ids, state_index, obs.now, phase, factor, filtered=filtered)
        self.episode_index += 1
        out.actions.append(self._record(obs, STARTED, False))

    def _leader_pose(self, obs: Observation, me: tuple) -> tuple:
        """The group leader's position for the "closest to my leader" targets and the leader-follower reward:
        as seen, or under partial observability its last seen one (a robot not in the team: my own)."""
        if not self.leader_id:
            return me
        if self.sensor is None:
            return obs.poses.get(self.leader_id, me)
        return self.sensor.last_pose(self.leader_id) if self.leader_id in obs.active_ids else me

    def _select(self, action: int, view: EntityArrays, single_ok, cluster_ok, me, leader) -> tuple[int, int]:
        """Target indices of the trainer's rule (a cluster pick names anchor and partner)."""
        chosen = np.full(2, -1, dtype=np.int64)
        home = self.scenario.field
        kernels.fast().select_target(action, view.xy, single_ok, cluster_ok, home.home_x, home.home_y, me[0], me[1],
                                     leader[0], leader[1], chosen)
        if act.PICK_CLUSTER_HOME <= action < act.SWEEP_HOME and chosen[0] >= 0:
            chosen[1] = view.partner_index[chosen[0]]
        return int(chosen[0]), int(chosen[1])

    # -- executing ---------------------------------------------------------------------------
    def _progress(self, obs: Observation, view: EntityArrays, out: StepOutput) -> None:
        """Advance the running action's phase; complete or abort it when the world says so."""
        action = self.current
        index = view.row_of
        if any(eid not in index for eid in action.targets):
            # Only under partial observability: a target the robot no longer sees (taken out of sight).
            if action.phase == "pushing":
                out.gripper.append((PUSH_END, ()))
            self._end(obs, out, ABORTED)
            return
        ks = [index[eid] for eid in action.targets]
        states = [int(view.state[k]) for k in ks]
        sweep = action.action >= act.SWEEP_HOME
        if action.phase == "pushing":
            moved, partner = ks
            if view.state[moved] == CLUSTERED and view.partner_index[moved] == partner:
                self._end(obs, out, COMPLETED)
            elif states[1] != SINGLE or obs.now > action.deadline:
                out.gripper.append((PUSH_END, ()))
                self._end(obs, out, ABORTED)
            return
        if action.phase in ("to_target", "to_sweep_start"):
            wanted = SINGLE if sweep or action.action < act.PICK_CLUSTER_HOME else CLUSTERED
            if any(state != wanted for state in states):
                self._end(obs, out, ABORTED)         # the target changed on the way (taken or swept)
                return
            if self.condition.filtering and self._superior_heads_for(obs, view, ks):
                self._end(obs, out, ABORTED, by_rank=True)
            return
        carriers = [int(view.carrier[k]) for k in ks]
        if action.phase == "gripping":
            if all(c == self.robot_id for c in carriers):
                action.phase = "to_home"
            elif obs.now > action.deadline or any(c not in (0, self.robot_id) for c in carriers):
                self._end(obs, out, ABORTED)
        elif action.phase == "releasing":
            if all(state == DELIVERED for state in states):
                self._end(obs, out, COMPLETED)
            elif obs.now > action.deadline:
                action.phase = "to_home"             # the release was refused: try again

    def _push_distance(self, view: EntityArrays, ks: list[int]) -> float:
        (ax, ay), (bx, by) = view.xy[ks[0]], view.xy[ks[1]]
        return math.hypot(bx - ax, by - ay)

    def _superior_heads_for(self, obs: Observation, view: EntityArrays, ks: list[int]) -> bool:
        """Abort rule: a higher-ranked robot seen approaching one of my targets and nearer to it than me.

        The trainer applies the rule once, when the superior chooses (its heading is then exact); here
        it is checked every tick on an estimated heading, so a superior only counts when it is nearer
        ("a higher ranking robot in its proximity approaching the same object", Sec. III.C): a
        heading estimate that sweeps past my target from afar does not make me give up.
        """
        rows, _targets, by_target = self._aligned(obs, view)
        if not rows:
            return False
        x, y, _ = obs.poses[self.robot_id]
        for k in ks:
            tx, ty = view.xy[k]
            for row in by_target.get(k, ()):
                if row >= len(rows):
                    break                      # the rows of robots ranked below me
                heading = rows[row][1]
                if math.hypot(tx - heading[0], ty - heading[1]) < math.hypot(tx - x, ty - y):
                    return True
        return False

    def _steer(self, obs: Observation, view: EntityArrays, out: StepOutput) -> None:
        """Command for the running action's phase (and the gripper requests that start a phase). The other robots
        are worked out only for a drive: a robot gripping, releasing, pushing or arriving reads none of them."""
        action = self.current
        x, y, yaw = obs.poses[self.robot_id]
        index = view.row_of
        ks = [index[eid] for eid in action.targets]
        home = self.scenario.field
        if action.phase == "to_target":
            # A cluster is approached at its midpoint so that both entities end up within reach.
            tx, ty, half_span = _midpoint(view.xy, ks)
            stop = self.reach - half_span - 0.05
            if math.hypot(tx - x, ty - y) <= stop + 1e-6:
                if not self._at_hand(view, ks):
                    self._end(obs, out, ABORTED)      # not where the robot believed it: choose again
                    return
                out.gripper.append((GRIP, action.targets))
                action.phase = "gripping"
                action.deadline = obs.now + self.kind.grip_time + 3.0 * self.gains.control_period
                return
            out.linear, out.angular = go_to_goal(x, y, yaw, self.kind.radius, tx, ty, stop, self.kind.speed,
                                                 self._neighbours(obs), self.gains)
        elif action.phase == "to_home":
            # Release as soon as the robot stands inside the home disc (the trainer carries to its rim).
            stop = home.home_radius - 0.1
            if math.hypot(home.home_x - x, home.home_y - y) <= stop + 1e-6:
                out.gripper.append((RELEASE, ()))
                action.phase = "releasing"
                action.deadline = obs.now + self.kind.release_time + 3.0 * self.gains.control_period
                return
            out.linear, out.angular = go_to_goal(x, y, yaw, self.kind.radius, home.home_x, home.home_y, stop,
                                                 self.kind.carry_speed, self._neighbours(obs), self.gains)
        elif action.phase == "to_sweep_start":
            (ax, ay), (bx, by) = view.xy[ks[0]], view.xy[ks[1]]
            norm = math.hypot(bx - ax, by - ay) or 1.0
            ux, uy = (bx - ax) / norm, (by - ay) / norm
            behind = self.kind.radius + self.scenario.entities.radius
            sx, sy = ax - behind * ux, ay - behind * uy
            if math.hypot(sx - x, sy - y) <= 0.1:
                if not self._at_hand(view, ks[:1]):
                    self._end(obs, out, ABORTED)      # single A is not where the robot believed it
                    return
                out.angular, aligned = turn_to(yaw, math.atan2(uy, ux), self.gains)
                if aligned:
                    out.gripper.append((PUSH_START, (action.targets[0],)))
                    action.phase = "pushing"
                    action.deadline = (obs.now + self.kind.grip_time + self.kind.release_time + 5.0
                                       + 2.0 * self._push_distance(view, ks) / self.kind.sweep_speed)
                return
            out.linear, out.angular = go_to_goal(x, y, yaw, self.kind.radius, sx, sy, 0.05, self.kind.speed,
                                                 self._neighbours(obs), self.gains)
        elif action.phase == "pushing":
            bx, by = view.xy[ks[1]]
            out.linear, out.angular = go_to_goal(x, y, yaw, self.kind.radius, bx, by, 0.0, self.kind.sweep_speed,
                                                 [], self.gains)

    @staticmethod
    def _at_hand(view: EntityArrays, ks: list[int]) -> bool:
        """Whether the robot sees the entities ``ks`` exactly (always under full observability; else only
        within grip reach): where it arrived by its estimate, are they really there?"""
        return view.exact is None or bool(view.exact[ks].all())

    def _search(self, obs: Observation, out: StepOutput) -> None:
        """Nothing known to do (``searches``): drive to the centre of the search cell the robot saw least
        recently (``Sensor.search_target``), at its own speed, avoiding the others as on any drive."""
        x, y, yaw = obs.poses[self.robot_id]
        gx, gy = self.sensor.search_target(x, y)
        out.linear, out.angular = go_to_goal(x, y, yaw, self.kind.radius, gx, gy, 0.5 * SEARCH_MARGIN,
                                             self.kind.speed, self._neighbours(obs), self.gains)

    def _park(self, obs: Observation, out: StepOutput) -> None:
        """Nothing to do: wait in this robot's slot on a ring outside home (``park_radius``), out of the way
        of deliveries."""
        x, y, yaw = obs.poses[self.robot_id]
        f = self.scenario.field
        angle = 2.0 * math.pi * self.index / self.scenario.n_robots
        ring = self.park_radius
        slot_x, slot_y = f.home_x + ring * math.cos(angle), f.home_y + ring * math.sin(angle)
        if arrived(x, y, slot_x, slot_y, PARK_STOP):     # parked (most idle robots, every tick): go_to_goal's
            out.linear, out.angular = 0.0, 0.0           # (0, 0), without working out the neighbours it would not read
            return
        out.linear, out.angular = go_to_goal(x, y, yaw, self.kind.radius, slot_x, slot_y, PARK_STOP, self.kind.speed,
                                             self._neighbours(obs), self.gains)

    # -- ending an episode -------------------------------------------------------------------
    def _end(self, obs: Observation, out: StepOutput, status: int, by_rank: bool = False) -> None:
        """End the running action; its reward (-duration, times the leader factor when completed,
        Sec. IV and the trainer) waits for the update at the next decision."""
        action = self.current
        duration = obs.now - action.started
        reward = -duration * action.reward_factor if status == COMPLETED else -duration
        self.last_reward = reward
        self.pending = _Episode(action.state_index, action.role, action.action, reward)
        if status == COMPLETED:
            self.tally.completed += 1
        else:
            self.tally.aborted += 1
            self.tally.aborted_by_higher_rank += int(by_rank)
        out.actions.append(self._record(obs, status, by_rank))
        self.current = None

    def _record(self, obs: Observation, status: int, by_rank: bool) -> ActionRecord:
        action = self.current
        return ActionRecord(obs.now, ROLE_NAMES[action.role], act.ACTION_NAMES[action.action], action.targets,
                            self.episode_index, max(self.trial_index, 0), status, self.last_reward, action.filtered,
                            by_rank)
