"""The three-level social structure of Fig. 2, computed from a validated scenario.

- Physical level: per-feature capability ranks (1 = most capable), taken from the scenario.
- Association level: each robot's score for each role, the weighted sum of ``m + 1 - rank`` over the
  features (Sec. III.A: "ranked higher for a specific role based on a weighted sum"), and the
  affiliation / kinship matrices.
- Task-force level: the team drafted for foraging. Every robot is drafted; its task-force score is
  its best score over the roles its type can take; the overall rank 1..m orders robots by that score
  (ties: the robot with more kinship to its coalition, then the lower id). Each robot's group leader
  is the higher-ranked robot of its own coalition (affiliation 1) with the highest kinship to it
  (ties: the better rank); the top robot of a coalition has no leader.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from social_foraging.core.scenario import ROLE_NAMES, Scenario

PICKER = 0
SWEEPER = 1


@dataclass(frozen=True)
class SocialStructure:
    """Derived social knowledge; all arrays are indexed by robot position in ``Scenario.robots``.

    ``role_scores``: (m, 2) association-level score per role (picker, sweeper), 0 for a role the
    robot's type cannot take. ``rank``: (m,) overall task-force rank, 1 = highest.
    ``leader``: (m,) index of the group leader, -1 when the robot leads its group.
    ``leader_kinship``: (m,) kinship to that leader (0 without a leader).
    ``role_preference``: (m, 2) the robot's standing in each role, scores normalised over the
    roles it can take (the social prior on role choice, Table I "role vector").
    """

    role_scores: np.ndarray
    rank: np.ndarray
    leader: np.ndarray
    leader_kinship: np.ndarray
    role_preference: np.ndarray

    def higher_ranked(self, robot_index: int) -> np.ndarray:
        """Indices of robots ranked above ``robot_index`` (its superiors, h_t[i] of eq. 9 counts them)."""
        return np.flatnonzero(self.rank < self.rank[robot_index])


def role_capabilities(scenario: Scenario) -> np.ndarray:
    """(m, 2) booleans: robot i can take role picker / sweeper (only sweep-capable types sweep)."""
    caps = np.zeros((scenario.n_robots, len(ROLE_NAMES)), dtype=bool)
    for i in range(scenario.n_robots):
        caps[i, PICKER] = True
        caps[i, SWEEPER] = scenario.robot_type(i).can_sweep
    return caps


def build_social_structure(scenario: Scenario) -> SocialStructure:
    """Compute role scores, overall ranks and group leaders from the scenario (Fig. 2)."""
    m = scenario.n_robots
    social = scenario.social
    caps = role_capabilities(scenario)
    scores = np.zeros((m, len(ROLE_NAMES)))
    for i, robot in enumerate(scenario.robots):
        for r, role in enumerate(ROLE_NAMES):
            if caps[i, r]:
                scores[i, r] = sum(social.role_weights[role][f] * (m + 1 - robot.physical_rank[f])
                                   for f in social.features)
    affiliation = np.asarray(social.affiliation, dtype=float)
    kinship = np.asarray(social.kinship, dtype=float)
    task_score = scores.max(axis=1)
    bond = (affiliation * kinship).sum(axis=1) - np.diag(kinship)
    # Sort by descending task score, then descending bond, then id: lexsort keys go last-first.
    order = np.lexsort((np.arange(m), -bond, -task_score))
    rank = np.empty(m, dtype=np.int64)
    rank[order] = np.arange(1, m + 1)
    leader = np.full(m, -1, dtype=np.int64)
    leader_kinship = np.zeros(m)
    for i in range(m):
        best = -1
        for j in range(m):
            if j == i or affiliation[i, j] != 1.0 or rank[j] >= rank[i]:
                continue
            if best < 0 or kinship[i, j] > kinship[i, best] or (
                    kinship[i, j] == kinship[i, best] and rank[j] < rank[best]):
                best = j
        leader[i] = best
        leader_kinship[i] = kinship[i, best] if best >= 0 else 0.0
    totals = scores.sum(axis=1, keepdims=True)
    preference = scores / totals
    return SocialStructure(scores, rank, leader, leader_kinship, preference)
