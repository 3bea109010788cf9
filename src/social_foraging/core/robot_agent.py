"""One robot's decision maker for the ROS robot node: the trainer's rules, one decision at a time.

``RobotAgent`` holds the robot's ``RoleLearner`` and ``PathLearner`` and calls the same kernels as
the abstract simulator (``fill_masks``, ``select_target``, ``leader_reward_factor``,
``boltzmann_choice``, ``path_choice``, ``q_update_standard``, ``path_update``). The node supplies
what the robot observes: entity positions and states (Entity.msg codes), its own and its leader's
positions, the activity of the team, and the entities filtered out because higher-ranked robots
head to them (``filtered_by_superiors`` with an ``IntentEstimator``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from social_foraging.core.abstract_state import state_encoding
from social_foraging.core.actions import N_ACTIONS, N_ROLES, static_action_mask
from social_foraging.core.intent_estimate import IntentEstimator
from social_foraging.core.path_learner import PathLearner
from social_foraging.core.role_learner import RoleLearner
from social_foraging.core.scenario import Scenario
from social_foraging.core.social_structure import SocialStructure, build_social_structure
from social_foraging.core.trainer import Condition, q_floor

# Entity states, the codes of social_foraging_interfaces/Entity.msg.
ENTITY_SINGLE = 0
ENTITY_CLUSTERED = 1
ENTITY_CARRIED = 2
ENTITY_DELIVERED = 3


@dataclass(frozen=True)
class Decision:
    """A role-level and path-level choice (``role`` = -1: nothing available, wait).

    ``targets``: entity indices (into the arrays given to ``decide``) the action works on, -1 for
    none: (target, -1) for a single pick, (anchor, partner) for a cluster pick, (A, B) for a sweep
    of A next to B. ``role_probabilities``: the Boltzmann probabilities used (zeros if waiting).
    """

    state_index: int
    abstract_state: tuple[int, int, int, int, bool]
    role: int
    action: int
    targets: tuple[int, int]
    role_probabilities: np.ndarray
    temperature: float
    epsilon: float
    filtered_by_higher_rank: bool


class RobotAgent:
    """The learning robot ``robot_id`` of ``scenario`` under ``condition``."""

    def __init__(self, scenario: Scenario, robot_id: int, condition: Condition,
                 structure: SocialStructure | None = None) -> None:
        ids = [r.id for r in scenario.robots]
        if robot_id not in ids:
            raise ValueError(f"robot {robot_id} not in scenario {scenario.name} (robots: {ids})")
        self.scenario = scenario
        self.condition = condition
        self.structure = structure or build_social_structure(scenario)
        self.index = ids.index(robot_id)
        self.robot_id = robot_id
        self.robot_type = scenario.robot_type(self.index)
        self.encoding = state_encoding(scenario)
        learning = scenario.learning
        leader = int(self.structure.leader[self.index]) if condition.social else -1
        self.leader_index = leader
        self.leader_id = scenario.robots[leader].id if leader >= 0 else None
        self.rank = int(self.structure.rank[self.index])
        preference = self.structure.role_preference[self.index] if condition.role_preference else np.ones(N_ROLES)
        self.role_learner = RoleLearner(self.encoding.size, preference, learning.alpha, learning.gamma)
        self.path_learner = PathLearner(self.encoding.size, N_ACTIONS, learning.alpha, learning.gamma,
                                        learning.temporal_weight, q_floor(scenario),
                                        optimistic=condition.optimistic_update,
                                        temporal=condition.temporal_tiebreak)
        self.static_mask = static_action_mask(self.robot_type.capacity, self.robot_type.can_sweep, leader >= 0,
                                              condition.social)
        self.sweeping_useful = scenario.count_of_type("P2") > 0
        self._pending: tuple[int, int, int, float, float] | None = None  # s, role, action, start, factor
        self._reward: float | None = None

    def higher_ranked_ids(self) -> list[int]:
        """Ids of the robots ranked above this one (whose targets it filters out and yields to)."""
        return [self.scenario.robots[i].id for i in self.structure.higher_ranked(self.index)]

    def filtered_by_superiors(self, estimator: IntentEstimator, entity_xy: np.ndarray, entity_state: np.ndarray,
                              partner: np.ndarray, now: float) -> np.ndarray:
        """Eq. 9 filter: entities (and cluster partners) higher-ranked robots are estimated to head to.

        Empty (all False) unless filtering is on.
        """
        entity_state = np.asarray(entity_state)
        filtered = np.zeros(len(entity_state), dtype=np.bool_)
        if not self.condition.filtering:
            return filtered
        on_field = (entity_state == ENTITY_SINGLE) | (entity_state == ENTITY_CLUSTERED)
        for robot_id in self.higher_ranked_ids():
            likely = estimator.likely_targets(robot_id, entity_xy, now, on_field)
            if likely:
                filtered[likely[0]] = True
                if entity_state[likely[0]] == ENTITY_CLUSTERED and partner[likely[0]] >= 0:
                    filtered[partner[likely[0]]] = True
        return filtered

    def must_give_way(self, estimator: IntentEstimator, targets: tuple[int, int], entity_xy: np.ndarray,
                      entity_state: np.ndarray, now: float) -> bool:
        """Abort rule: a higher-ranked robot is heading to one of this robot's current targets."""
        if not self.condition.filtering:
            return False
        entity_state = np.asarray(entity_state)
        on_field = (entity_state == ENTITY_SINGLE) | (entity_state == ENTITY_CLUSTERED)
        for robot_id in self.higher_ranked_ids():
            likely = estimator.likely_targets(robot_id, entity_xy, now, on_field)
            if likely and likely[0] in targets:
                return True
        return False

    def decide(self, *, entity_xy: np.ndarray, entity_state: np.ndarray, partner: np.ndarray,
               my_xy: tuple[float, float], leader_xy: tuple[float, float] | None, filtered: np.ndarray,
               active_p2: int, active_s_p1: int, higher_rank_competing: bool, trial_index: int,
               rng: np.random.Generator, now: float) -> Decision:
        """Observe, apply the pending episode's update, and choose a role and a path action.

        ``entity_state``: Entity.msg codes; ``partner``: cluster partner index or -1; ``filtered``:
        from ``filtered_by_superiors``; ``active_*``: robots of each type still active, this one
        included; ``higher_rank_competing``: mu (ignored unless mu is in the state).
        """
        from social_foraging.core import kernels
        if self._pending is not None and self._reward is None:
            raise RuntimeError("decide while an action is running: call end_action first")
        k = kernels.fast()
        entity_xy = np.ascontiguousarray(entity_xy, dtype=float).reshape(-1, 2)
        entity_state = np.asarray(entity_state, dtype=np.int64)
        partner = np.asarray(partner, dtype=np.int64)
        filtered = np.asarray(filtered, dtype=np.bool_)
        singles = int(np.sum(entity_state == ENTITY_SINGLE))
        clusters = int(np.sum(entity_state == ENTITY_CLUSTERED)) // 2
        mu = bool(higher_rank_competing) and self.condition.mu_in_state
        s = self.encoding.index(singles, clusters, active_p2, active_s_p1, mu)
        single_ok = (entity_state == ENTITY_SINGLE) & ~filtered
        cluster_ok = (entity_state == ENTITY_CLUSTERED) & (np.arange(len(entity_state)) < partner) & ~filtered
        cluster_ok &= ~filtered[np.where(partner >= 0, partner, 0)]
        action_mask = np.zeros(N_ACTIONS, dtype=np.bool_)
        role_mask = np.zeros(N_ROLES, dtype=np.bool_)
        k.fill_masks(self.static_mask, int(single_ok.sum()), int(cluster_ok.sum()), self.sweeping_useful,
                     action_mask, role_mask)
        self._apply_pending(s, False, role_mask, action_mask, trial_index)
        learning = self.scenario.learning
        tau = learning.temperature.at(trial_index)
        epsilon = learning.exploration.at(trial_index)
        state = (singles, clusters, active_p2, active_s_p1, mu)
        if not role_mask.any():
            return Decision(s, state, -1, -1, (-1, -1), np.zeros(N_ROLES), tau, epsilon, bool(filtered.any()))
        probabilities = self.role_learner.probabilities(s, role_mask, tau)
        role = self.role_learner.choose(s, role_mask, rng, tau)
        path_mask = action_mask & ((np.arange(N_ACTIONS) >= 6) == (role == 1))
        action = self.path_learner.choose(s, path_mask, rng, epsilon)
        leader = leader_xy if leader_xy is not None else my_xy
        targets = np.full(2, -1, dtype=np.int64)
        k.select_target(action, entity_xy, single_ok, cluster_ok, self.scenario.field.home_x,
                        self.scenario.field.home_y, float(my_xy[0]), float(my_xy[1]), float(leader[0]),
                        float(leader[1]), targets)
        if 3 <= action < 6:
            targets[1] = partner[targets[0]]
        goal = entity_xy[targets[0]]
        factor = k.leader_reward_factor(self.condition.leader_reward and self.condition.social,
                                        self.leader_index >= 0 and leader_xy is not None, float(goal[0]),
                                        float(goal[1]), float(leader[0]), float(leader[1]),
                                        self.scenario.social.leader_radius, self.scenario.social.leader_reward_weight,
                                        float(self.structure.leader_kinship[self.index]))
        self._pending = (s, role, action, float(now), float(factor))
        self._reward = None
        return Decision(s, state, role, action, (int(targets[0]), int(targets[1])), probabilities, tau, epsilon,
                        bool(filtered.any()))

    def end_action(self, now: float, completed: bool) -> float:
        """The running action ended at ``now`` (completed, or aborted); returns its reward.

        Completed: -duration times the leader factor; aborted: -(wasted time).
        """
        if self._pending is None:
            raise RuntimeError("end_action without a running action")
        _, _, _, start, factor = self._pending
        duration = float(now) - start
        self._reward = -duration * factor if completed else -duration
        return self._reward

    def end_trial(self, trial_index: int) -> None:
        """Terminal update of the last episode of the trial (no bootstrap)."""
        self._apply_pending(0, True, np.ones(N_ROLES, dtype=np.bool_), np.ones(N_ACTIONS, dtype=np.bool_),
                            trial_index)

    def _apply_pending(self, s_next: int, terminal: bool, role_mask: np.ndarray, action_mask: np.ndarray,
                       trial_index: int) -> None:
        if self._pending is None or self._reward is None:
            return
        s, role, action, _, _ = self._pending
        self.role_learner.update(s, role, self._reward, s_next, terminal, role_mask)
        self.path_learner.update(s, action, self._reward, s_next, terminal, trial_index, action_mask)
        self._pending = None
        self._reward = None
