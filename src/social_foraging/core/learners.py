"""The learners as the shell holds them: each a thin call into the compiled kernels (``kernels.fast()``).

A robot's table (``QTable``), its role and path learners (Table I), its estimate of the others'
targets and its available actions, and the team's tables as the trainer, the environments and the
policy files hold them. The rules themselves are kernels in their modules (``q_table``,
``role_learner``, ``path_learner``, ``actions``, ``intent_estimate``); this module sits above the
kernel registry that compiles them, so no kernel module imports the registry back.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numba.typed import List

from social_foraging.core import kernels
from social_foraging.core.actions import N_ACTIONS, N_ROLES
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q, ROLE_Q, ROW_WIDTH, fresh_row


def new_table():
    """An empty table."""
    return kernels.fast().empty_table()


def visited_set():
    """An empty set of visited states (``empty_visited``)."""
    return kernels.fast().empty_visited()


def new_team_tables(m: int):
    """One empty table per robot, in a typed list."""
    return kernels.fast().empty_team(int(m))


def table_arrays(table) -> tuple[np.ndarray, np.ndarray]:
    """(states (k,), rows (k, ROW_WIDTH)) of a table, states ascending (a canonical order for files)."""
    k = kernels.fast()
    n = k.table_size(table)
    states = np.empty(n, dtype=np.int64)
    rows = np.empty((n, ROW_WIDTH))
    if n:
        k.export_rows(table, states, rows)
    order = np.argsort(states, kind="stable")
    return states[order], rows[order]


def table_from_arrays(states: np.ndarray, rows: np.ndarray):
    """A table from ``states`` (k,) and their ``rows`` (k, ROW_WIDTH)."""
    return kernels.fast().table_from_rows(np.ascontiguousarray(states, dtype=np.int64),
                                          np.ascontiguousarray(rows, dtype=float))


def clone_team_tables(tables):
    """Deep copies of tables (a typed list, or any iterable of tables), in a typed list for the simulator."""
    k = kernels.fast()
    if isinstance(tables, List):
        return k.clone_team(tables)
    out = k.empty_team(0)
    for table in tables:
        k.team_append(out, table)
    return out


def tables_equal(a, b) -> bool:
    """Whether two sequences of tables hold the same states with the same rows, robot by robot."""
    a, b = list(a), list(b)
    if len(a) != len(b):
        return False
    for table_a, table_b in zip(a, b):
        (states_a, rows_a), (states_b, rows_b) = table_arrays(table_a), table_arrays(table_b)
        if not (np.array_equal(states_a, states_b) and np.array_equal(rows_a, rows_b)):
            return False
    return True


class QTable:
    """One robot's sparse table with its fresh row: what the robot agent's learners share.

    ``role_q`` / ``path_q`` / ``eta`` return views into the state's row (or into the fresh row, which
    must then only be read, unless ``insert``).
    """

    def __init__(self, q_floor: float, table=None) -> None:
        self.fresh = fresh_row(q_floor)
        self.table = new_table() if table is None else table

    def __len__(self) -> int:
        return int(kernels.fast().table_size(self.table))

    def row(self, s: int, insert: bool = False) -> np.ndarray:
        """The row of state ``s``; the fresh row (read only) when absent, unless ``insert``."""
        k = kernels.fast()
        return (k.row_for_choice if insert else k.row_or_fresh)(self.table, int(s), self.fresh)

    def role_q(self, s: int, insert: bool = False) -> np.ndarray:
        """Q^(r)(s, .)."""
        return self.row(s, insert)[ROLE_Q:PATH_Q]

    def path_q(self, s: int, insert: bool = False) -> np.ndarray:
        """Q^(p)(s, .)."""
        return self.row(s, insert)[PATH_Q:ETA]

    def eta(self, s: int, insert: bool = False) -> np.ndarray:
        """eta(s, .) (float64; -1 = never)."""
        return self.row(s, insert)[ETA:CHOSEN]

    def mark_chosen(self, s: int, a: int) -> None:
        """Record that the robot chose path action ``a`` in ``s`` (its visited state-action pairs)."""
        row = self.row(s, insert=True)
        row[CHOSEN] = int(row[CHOSEN]) | (1 << int(a))

    def latest_trial(self) -> int:
        """The latest trial index in this table's eta (-1 when none)."""
        return int(kernels.fast().latest_eta(self.table))

class RoleLearner:
    """One robot's role-level learner on its ``QTable``: Boltzmann choice, eq. 4 update.

    ``preference`` is the robot's role standing (``SocialStructure.role_preference[i]``) when role
    preference is on, else ones. Role values start at 0 (Table I).
    """

    def __init__(self, table: QTable, preference: np.ndarray, alpha: float, gamma: float) -> None:
        self.table = table
        self.preference = np.ascontiguousarray(preference, dtype=float)
        self.alpha = float(alpha)
        self.gamma = float(gamma)

    def values(self, state_index: int) -> np.ndarray:
        """Q^(r)(s, .) at a state (a copy)."""
        return self.table.role_q(state_index).copy()

    def probabilities(self, state_index: int, mask: np.ndarray, tau: float) -> np.ndarray:
        """Boltzmann probabilities of the roles at a state (zeros for masked roles)."""
        out = np.empty(N_ROLES)
        kernels.fast().boltzmann_probabilities(self.table.role_q(state_index), self.preference,
                                               np.asarray(mask, dtype=np.bool_), float(tau), out)
        return out

    def choose(self, state_index: int, mask: np.ndarray, rng: np.random.Generator, tau: float) -> int:
        """Draw a role (0 picker, 1 sweeper) at ``state_index``; -1 when no role is available.

        A single available role is taken without a draw (as the trainer does).
        """
        mask = np.asarray(mask, dtype=np.bool_)
        if mask.sum() == 1:
            return int(np.flatnonzero(mask)[0])
        return int(kernels.fast().boltzmann_choice(self.table.role_q(state_index), self.preference, mask,
                                                   float(tau), rng))

    def update(self, s: int, a: int, r: float, s_next: int, terminal: bool,
               next_mask: np.ndarray | None = None) -> float:
        """Apply the eq. 4 update for one role episode (s must have a row: the robot chose in it)."""
        if next_mask is None:
            next_mask = np.ones(N_ROLES, dtype=np.bool_)
        return float(kernels.fast().q_update_standard(self.table.role_q(s, insert=True), int(a), float(r),
                                                      self.table.role_q(s_next), bool(terminal),
                                                      np.asarray(next_mask, dtype=np.bool_),
                                                      self.alpha, self.gamma))

class PathLearner:
    """One robot's path-level learner on its ``QTable``.

    ``optimistic`` selects eq. 7 over eq. 4; ``temporal`` selects the eq. 8 tie-break over a
    random one; ``w`` is eq. 8's weight. Path values start at the table's floor.
    """

    def __init__(self, table: QTable, alpha: float, gamma: float, w: float, optimistic: bool = True,
                 temporal: bool = True) -> None:
        self.table = table
        self.alpha = float(alpha)
        self.gamma = float(gamma)
        self.w = float(w)
        self.optimistic = bool(optimistic)
        self.temporal = bool(temporal)

    def values(self, state_index: int) -> np.ndarray:
        """Q^(p)(s, .) at a state (a copy)."""
        return self.table.path_q(state_index).copy()

    def choose(self, state_index: int, mask: np.ndarray, rng: np.random.Generator, epsilon: float = 0.0) -> int:
        """Path action at ``state_index`` among masked actions (epsilon-greedy on eq. 8); -1 if none."""
        row = self.table.row(state_index)
        return int(kernels.fast().path_choice(row[PATH_Q:ETA], row[ETA:CHOSEN], np.asarray(mask, dtype=np.bool_), self.w,
                                              self.temporal, float(epsilon), rng))

    def greedy(self, state_index: int, mask: np.ndarray, rng: np.random.Generator) -> int:
        """The recorded best path policy pi* of Table I at a state (no exploration)."""
        row = self.table.row(state_index)
        return int(kernels.fast().greedy_action(row[PATH_Q:ETA], row[ETA:CHOSEN], np.asarray(mask, dtype=np.bool_),
                                                self.w, self.temporal, rng))

    def update(self, s: int, a: int, r: float, s_next: int, terminal: bool, trial_index: int,
               next_mask: np.ndarray | None = None) -> float:
        """Apply the path update for one episode ending in ``s_next``; returns the TD error."""
        if next_mask is None:
            next_mask = np.ones(N_ACTIONS, dtype=np.bool_)
        row = self.table.row(s, insert=True)
        return float(kernels.fast().path_update(row[PATH_Q:ETA], row[ETA:CHOSEN], int(a), float(r),
                                                self.table.path_q(s_next), bool(terminal),
                                                np.asarray(next_mask, dtype=np.bool_), self.alpha, self.gamma,
                                                self.optimistic, int(trial_index)))

def available_actions(static_mask: np.ndarray, n_singles: int, n_clusters: int,
                      sweeping_useful: bool) -> tuple[np.ndarray, np.ndarray]:
    """(action mask, role mask) available now; the same kernel the simulator uses."""
    action_mask = np.zeros(N_ACTIONS, dtype=np.bool_)
    roles = np.zeros(N_ROLES, dtype=np.bool_)
    kernels.fast().fill_masks(np.asarray(static_mask, dtype=np.bool_), int(n_singles), int(n_clusters),
                              bool(sweeping_useful), action_mask, roles)
    return action_mask, roles


class SharedPoses:
    """The pose histories of the agents that see the same poses at the same ticks (a team's agents in one
    process under full observability), recorded once per tick for all of them, with each robot's heading
    worked out once per tick.

    Each agent's own history of a robot would hold the same entries: every agent records every tick it
    acts on and forgets every robot when a trial starts. ``record`` does both for all, once per
    (trial, time); ``IntentEstimator(shared=...)`` reads from here. At 50 robots to a process, the
    agents' own histories were the largest part of the in-process team's tick (``docs/benchmarks.md``).
    """

    def __init__(self, window: float = 1.0, min_motion: float = 0.05) -> None:
        self.estimator = IntentEstimator(window, min_motion)
        self._recorded: tuple[int, float] | None = None      # (trial index, time) of the last record
        self._headings: dict[int, tuple | None] = {}         # this tick's headings, by robot id
        # What the sharing agents derive alike from this tick's poses and headings, by key (an agent's rule
        # on another robot's heading); emptied at each record.
        self.derived: dict = {}

    def record(self, trial_index: int, now: float, poses: dict) -> None:
        """Every pose of ``poses`` seen at ``now`` in trial ``trial_index``; a repeat of a (trial, time)
        already recorded does nothing, and a new trial starts every history afresh."""
        key = (int(trial_index), float(now))
        if key == self._recorded:
            return
        if self._recorded is None or key[0] != self._recorded[0]:
            self.estimator.forget_all()
        self._recorded = key
        self._headings.clear()
        self.derived.clear()
        self.estimator.observe_poses(now, poses)

    def heading(self, robot_id: int, now: float) -> tuple[float, float, float, float, bool] | None:
        """``IntentEstimator.heading``, worked out once per robot per tick."""
        if self._recorded is None or now != self._recorded[1]:
            return self.estimator.heading(robot_id, now)
        if robot_id not in self._headings:
            self._headings[robot_id] = self.estimator.heading(robot_id, now)
        return self._headings[robot_id]


class IntentEstimator:
    """Pose histories of other robots and their likely targets.

    ``window``: seconds of history used for the heading; ``min_motion``: displacement (m) below
    which the robot is treated as still and its yaw gives the heading; ``max_cross``: cross-track
    tolerance (m), normally robot radius + entity radius. ``shared``: the histories of a ``SharedPoses``,
    which records them (then this estimator's ``observe`` and ``forget`` are not to be called).
    """

    def __init__(self, window: float = 1.0, min_motion: float = 0.05, max_cross: float = 0.35,
                 shared: SharedPoses | None = None) -> None:
        if window <= 0.0 or min_motion <= 0.0 or max_cross <= 0.0:
            raise ValueError("window, min_motion and max_cross must be > 0")
        if shared is not None and (shared.estimator.window, shared.estimator.min_motion) != (window, min_motion):
            raise ValueError("a shared history must have this estimator's window and min_motion")
        self.window = float(window)
        self.min_motion = float(min_motion)
        self.max_cross = float(max_cross)
        self.shared = shared
        self._history: dict[int, deque] = {} if shared is None else shared.estimator._history

    def observe(self, robot_id: int, now: float, x: float, y: float, yaw: float) -> None:
        """Record a pose of ``robot_id`` seen at time ``now``; older poses than the window are dropped."""
        self.observe_poses(now, {int(robot_id): (x, y, yaw)})

    def observe_poses(self, now: float, poses: dict, among: frozenset | None = None) -> None:
        """``observe`` every pose of ``poses`` (robot id -> (x, y, yaw)) seen at ``now``, or only those of the
        robots ``among``: one call per tick for a team's poses."""
        now = float(now)
        horizon = now - self.window
        histories = self._history
        for robot_id, (x, y, yaw) in poses.items():
            if among is not None and robot_id not in among:
                continue
            history = histories.get(robot_id)
            if history is None:
                history = histories[int(robot_id)] = deque()
            elif history and now < history[-1][0]:
                history.clear()  # time went backwards (a new trial or a reset): start over
            history.append((now, float(x), float(y), float(yaw)))
            while len(history) > 2 and history[1][0] <= horizon:
                history.popleft()

    def forget(self, robot_id: int) -> None:
        """Drop the history of a robot (e.g. at a trial start)."""
        self._history.pop(int(robot_id), None)

    def forget_all(self) -> None:
        """Drop every history (in place: a shared estimator reads the same dict)."""
        self._history.clear()

    def heading(self, robot_id: int, now: float) -> tuple[float, float, float, float, bool] | None:
        """(x, y, hx, hy, moving) from the history, or None without a recent pose."""
        if self.shared is not None:
            return self.shared.heading(robot_id, now)
        return self._heading(robot_id, now)

    def _heading(self, robot_id: int, now: float) -> tuple[float, float, float, float, bool] | None:
        history = self._history.get(int(robot_id))
        if not history or history[-1][0] < now - self.window:
            return None
        t0, x0, y0, _ = history[0]
        _, x1, y1, yaw = history[-1]
        dx, dy = x1 - x0, y1 - y0
        moved = math.hypot(dx, dy)
        if moved >= self.min_motion:
            return x1, y1, dx / moved, dy / moved, True
        return x1, y1, math.cos(yaw), math.sin(yaw), False

    def likely_targets(self, robot_id: int, entity_positions: np.ndarray, now: float,
                       eligible: np.ndarray | None = None) -> list[int]:
        """Entity indices the robot is likely heading to, most likely first (empty if unknown).

        Candidates lie ahead within ``max_cross`` of the heading line and, when the robot moves,
        their distance to it has shrunk over the window (closing). The first element is the one
        ``aligned_target`` picks.
        """
        pose = self.heading(robot_id, now)
        if pose is None:
            return []
        x, y, hx, hy, moving = pose
        positions = np.asarray(entity_positions, dtype=float).reshape(-1, 2)
        mask = np.ones(len(positions), dtype=np.bool_) if eligible is None else np.asarray(eligible, dtype=np.bool_)
        if moving:
            _, x0, y0, _ = self._history[int(robot_id)][0]
            before = np.hypot(positions[:, 0] - x0, positions[:, 1] - y0)
            after = np.hypot(positions[:, 0] - x, positions[:, 1] - y)
            mask = mask & (after < before)
        ordered: list[int] = []
        remaining = mask.copy()
        while True:
            best = int(kernels.fast().aligned_target(x, y, hx, hy, positions, remaining, self.max_cross))
            if best < 0:
                return ordered
            ordered.append(best)
            remaining[best] = False
