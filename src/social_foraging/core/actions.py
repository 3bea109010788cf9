"""Roles and temporally abstract path actions (Fig. 3, Sec. IV), masks and target selection.

Roles: picker (0) and sweeper (1, sweep-capable types only). Path actions, constrained by role:
picker: pick a single / a cluster (capacity 2 only) closest to home / me / my group leader;
sweeper: sweep the two singles closest to home / me. Leader actions exist only in the social
condition and for robots that have a group leader. Targets are chosen deterministically from
entity positions (ties to the lower entity index).
"""

from __future__ import annotations

import math

import numpy as np

from social_foraging.core.social_structure import PICKER, SWEEPER

KERNELS = ("action_available", "fill_masks", "leader_reward_factor", "closest_entity", "two_closest", "select_target")

PICK_SINGLE_HOME = 0
PICK_SINGLE_ME = 1
PICK_SINGLE_LEADER = 2
PICK_CLUSTER_HOME = 3
PICK_CLUSTER_ME = 4
PICK_CLUSTER_LEADER = 5
SWEEP_HOME = 6
SWEEP_ME = 7
N_ACTIONS = 8
N_ROLES = 2

ACTION_NAMES = (
    "pick_single_closest_to_home", "pick_single_closest_to_me", "pick_single_closest_to_leader",
    "pick_cluster_closest_to_home", "pick_cluster_closest_to_me", "pick_cluster_closest_to_leader",
    "sweep_closest_to_home", "sweep_closest_to_me",
)
ROLE_OF_ACTION = np.array([PICKER] * 6 + [SWEEPER] * 2, dtype=np.int64)


def static_action_mask(capacity: int, can_sweep: bool, has_leader: bool, leader_actions: bool) -> np.ndarray:
    """Actions a robot can ever take: clusters need capacity 2, sweeps a sweeper, leader actions a leader."""
    mask = np.zeros(N_ACTIONS, dtype=np.bool_)
    mask[[PICK_SINGLE_HOME, PICK_SINGLE_ME]] = True
    with_leader = has_leader and leader_actions
    mask[PICK_SINGLE_LEADER] = with_leader
    if capacity >= 2:
        mask[[PICK_CLUSTER_HOME, PICK_CLUSTER_ME]] = True
        mask[PICK_CLUSTER_LEADER] = with_leader
    if can_sweep:
        mask[[SWEEP_HOME, SWEEP_ME]] = True
    return mask


def action_available(a, static_ok, n_singles, n_clusters, sweeping_useful):
    """Whether action a is available now, ``static_ok`` saying whether the robot can ever take it.

    Picks of a single need one single, picks of a cluster one cluster, sweeps two singles and a
    teammate able to carry the cluster (``sweeping_useful``). Counts are of the targets left after filtering.
    """
    if not static_ok:
        return False
    if a < 3:
        return n_singles >= 1
    if a < 6:
        return n_clusters >= 1
    return n_singles >= 2 and sweeping_useful


def fill_masks(static_row, n_singles, n_clusters, sweeping_useful, action_mask, role_mask):
    """Fill the masks of actions and roles available now (``action_available``); returns their number.

    ``static_row`` is what the robot can ever do (``static_action_mask``).
    """
    role_mask[0] = False
    role_mask[1] = False
    count = 0
    for a in range(static_row.shape[0]):
        ok = action_available(a, static_row[a], n_singles, n_clusters, sweeping_useful)
        action_mask[a] = ok
        if ok:
            count += 1
            role_mask[0 if a < 6 else 1] = True
    return count


def leader_reward_factor(enabled, has_leader, goal_x, goal_y, leader_x, leader_y, radius, weight, kinship):
    """Multiplier of a completed action's -duration reward for the leader-follower effect.

    1 - weight * kinship when the target lay within ``radius`` of the group leader at choice
    time (a follower working near its leader), else 1; always in (0, 1] so rewards stay
    non-positive.
    """
    if not enabled or not has_leader:
        return 1.0
    dx = goal_x - leader_x
    dy = goal_y - leader_y
    if dx * dx + dy * dy <= radius * radius:
        return 1.0 - weight * kinship
    return 1.0


def closest_entity(entity_xy, eligible, x, y):
    """Index of the eligible entity nearest to (x, y), ties to the lower index; -1 if none."""
    best = -1
    best_d2 = math.inf
    for e in range(entity_xy.shape[0]):
        if eligible[e]:
            dx = entity_xy[e, 0] - x
            dy = entity_xy[e, 1] - y
            d2 = dx * dx + dy * dy
            if d2 < best_d2:
                best_d2 = d2
                best = e
    return best


def two_closest(entity_xy, eligible, x, y, out):
    """Write the nearest and second-nearest eligible entities to (x, y) into out[0], out[1] (-1 if missing)."""
    first = -1
    second = -1
    d_first = math.inf
    d_second = math.inf
    for e in range(entity_xy.shape[0]):
        if eligible[e]:
            dx = entity_xy[e, 0] - x
            dy = entity_xy[e, 1] - y
            d2 = dx * dx + dy * dy
            if d2 < d_first:
                second = first
                d_second = d_first
                first = e
                d_first = d2
            elif d2 < d_second:
                second = e
                d_second = d2
    out[0] = first
    out[1] = second


def select_target(action, entity_xy, single_ok, cluster_anchor_ok, home_x, home_y, me_x, me_y,
                  leader_x, leader_y, out):
    """Targets of ``action``: out[0] = entity to go to, out[1] = the second entity (or -1).

    Picks of a cluster name its anchor (the lower index of the pair; the caller adds the partner).
    Sweep closest to home moves the farther of the two singles nearest home next to the nearer one;
    sweep closest to me moves the nearer of the two singles nearest me next to the other.
    """
    out[0] = -1
    out[1] = -1
    if action == 0:
        out[0] = closest_entity(entity_xy, single_ok, home_x, home_y)
    elif action == 1:
        out[0] = closest_entity(entity_xy, single_ok, me_x, me_y)
    elif action == 2:
        out[0] = closest_entity(entity_xy, single_ok, leader_x, leader_y)
    elif action == 3:
        out[0] = closest_entity(entity_xy, cluster_anchor_ok, home_x, home_y)
    elif action == 4:
        out[0] = closest_entity(entity_xy, cluster_anchor_ok, me_x, me_y)
    elif action == 5:
        out[0] = closest_entity(entity_xy, cluster_anchor_ok, leader_x, leader_y)
    elif action == 6:
        two_closest(entity_xy, single_ok, home_x, home_y, out)
        first = out[0]
        out[0] = out[1]
        out[1] = first
    elif action == 7:
        two_closest(entity_xy, single_ok, me_x, me_y, out)
