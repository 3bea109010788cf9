"""Event-driven abstract simulator of foraging trials (Sec. IV), written once as plain kernels.

A trial: robots start on the home disc's rim; every entity starts as a single. Each robot
repeatedly observes its eq. 6 state, chooses a role (Boltzmann) and a path action (eq. 8 or
argmax), and executes the temporally abstract action: pick = drive to the target, grip, carry to the
nearest point of the home disc, release; sweep = drive to single A, grip, push A next to single B,
release (A and B become a cluster). Durations follow from distances and the type's speeds and
handling times. The trial ends when every entity is home; the team completion time is the last
release. Rewards are the negated durations of the episodes (non-positive).

Conflicts: the first robot to arrive takes an entity; every other robot driving to it ends its
action at that moment (it sees the entity gone) with its wasted time as reward. In the social
condition a robot also filters out the entity each higher-ranked approaching robot is estimated to
head to (eq. 9, via ``intent_estimate.aligned_target`` on that robot's position and heading), and
a lower-ranked robot driving to the entity a higher-ranked robot just turned towards ends its
action and chooses again (abort rule).
"""

from __future__ import annotations

import math

import numpy as np

from social_foraging.core.abstract_state import encode_state
from social_foraging.core.actions import available_count, fill_masks, leader_reward_factor, select_target
from social_foraging.core.intent_estimate import (aligned_target_among, alignment, approach_candidates, better_aligned,
                                                  update_candidate)
from social_foraging.core.path_learner import path_choice, path_update
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q, ROLE_Q, ROW_WIDTH, row_for_choice, row_or_fresh
from social_foraging.core.role_learner import boltzmann_choice, masked_max, q_update_standard

KERNELS = ("segment_point", "robot_xy", "abort_action", "wake_yielding", "set_status", "count_active",
           "filter_superiors", "refresh_candidates", "count_choice", "simulate_trial", "run_trials")

# Robot parameter columns (float).
P_SPEED, P_CARRY, P_SWEEP, P_GRIP, P_RELEASE, P_RADIUS, P_START_X, P_START_Y, P_LEADER_KIN = range(9)
N_PF = 9
# Robot parameter columns (int).
IP_CAPACITY, IP_RANK, IP_LEADER = range(3)
N_PI = 3
# Robot state columns (float): motion segment (x0, y0, t0) -> (x1, y1, t1), next event, episode data.
F_X0, F_Y0, F_T0, F_X1, F_Y1, F_T1, F_NEXT, F_START, F_REWARD, F_FACTOR, F_AUX_X, F_AUX_Y = range(12)
N_RF = 12
# Robot state columns (int).
I_PHASE, I_ACTION, I_ROLE, I_T1, I_T2, I_STATE, I_PENDING, I_S0, I_YIELDING = range(9)
N_RI = 9
# Phases.
WAIT, DECIDE, APPROACH, HOLD = range(4)
# Entity status.
SINGLE, CLUSTERED, HELD, DELIVERED = range(4)
# Condition flags (int array).
FLAG_ROLE_PREFERENCE, FLAG_FILTERING, FLAG_LEADER_REWARD, FLAG_OPTIMISTIC, FLAG_TEMPORAL, FLAG_MU = range(6)
N_FLAGS = 6
# Learning parameters (float array).
L_ALPHA, L_GAMMA, L_W, L_LEADER_WEIGHT, L_LEADER_RADIUS = range(5)
N_LEARN = 5
# Per-trial outputs (float array columns).
(R_COMPLETION, R_STATES, R_STATE_ACTIONS, R_MIN_VALUE, R_CONFLICTS_AVOIDED, R_ABORTS, R_DECISIONS, R_ROBOT_STATES,
 R_ROBOT_STATE_ACTIONS) = range(9)
N_RESULTS = 9
# Counters accumulated over an experiment's trials.
C_STATES, C_STATE_ACTIONS, C_ROBOT_STATES, C_ROBOT_STATE_ACTIONS = range(4)
N_COUNTERS = 4
FIRST_SWEEP_ACTION = 6
FIRST_CLUSTER_ACTION = 3
MAX_DECISIONS_PER_ENTITY = 1000


def segment_point(x0, y0, t0, x1, y1, t1, t):
    """(x, y) at time t on the motion segment (x0, y0, t0) -> (x1, y1, t1), held at its ends."""
    if t >= t1 or t1 <= t0:
        return x1, y1
    if t <= t0:
        return x0, y0
    frac = (t - t0) / (t1 - t0)
    return x0 + frac * (x1 - x0), y0 + frac * (y1 - y0)


def robot_xy(rs_f, i, t, out):
    """Position of robot i at time t along its current motion segment, into out[0], out[1]."""
    out[0], out[1] = segment_point(rs_f[i, F_X0], rs_f[i, F_Y0], rs_f[i, F_T0], rs_f[i, F_X1], rs_f[i, F_Y1],
                                   rs_f[i, F_T1], t)


def abort_action(rs_f, rs_i, k, t, pos):
    """End robot k's approach at time t where it stands; its wasted time becomes its reward."""
    robot_xy(rs_f, k, t, pos)
    rs_f[k, F_X0] = pos[0]
    rs_f[k, F_Y0] = pos[1]
    rs_f[k, F_X1] = pos[0]
    rs_f[k, F_Y1] = pos[1]
    rs_f[k, F_T0] = t
    rs_f[k, F_T1] = t
    rs_f[k, F_REWARD] = -(t - rs_f[k, F_START])
    rs_i[k, I_PENDING] = 1
    rs_i[k, I_PHASE] = DECIDE
    rs_f[k, F_NEXT] = t


def wake_yielding(rs_f, rs_i, t):
    """Robots waiting only because of eq. 9 filtering choose again at t: an approach just ended, so
    the entity it covered may be free. Without this, a team whose covering robots all abort waits forever."""
    for k in range(rs_i.shape[0]):
        if rs_i[k, I_PHASE] == WAIT and rs_i[k, I_YIELDING] != 0:
            rs_i[k, I_PHASE] = DECIDE
            rs_f[k, F_NEXT] = t


def set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, e, value):
    """Set entity e's status and keep the views the decisions read in step: on the field, single,
    cluster anchor (the lower index of a pair; ``partner`` is set before a pair's status), and the
    counts of singles and clustered entities (``field_counts``)."""
    old = status[e]
    if old == SINGLE:
        field_counts[0] -= 1
    elif old == CLUSTERED:
        field_counts[1] -= 1
    if value == SINGLE:
        field_counts[0] += 1
    elif value == CLUSTERED:
        field_counts[1] += 1
    status[e] = value
    on_field[e] = value == SINGLE or value == CLUSTERED
    single_raw[e] = value == SINGLE
    cluster_raw[e] = value == CLUSTERED and e < partner[e]


def count_active(rs_i, rp_i, capacity):
    """Robots of a capacity (2: P2, 1: S_P1) still active: acting, choosing, or waiting only because
    superiors cover the work left (eq. 6's n(P2), n(S_P1))."""
    count = 0
    for k in range(rs_i.shape[0]):
        if rp_i[k, IP_CAPACITY] == capacity and (rs_i[k, I_PHASE] != WAIT or rs_i[k, I_YIELDING] != 0):
            count += 1
    return count


def filter_superiors(rs_f, rs_i, rp_f, rp_i, rank_order, j, t, ent, on_field, status, partner, entity_radius,
                     cand, n_cand, filtering, filtered, filtered_list, n_listed):
    """Eq. 9 for robot j deciding at t: the entity each approaching higher-ranked robot is estimated to
    head to (``aligned_target_among``'s rule over its ``approach_candidates``) is marked in ``filtered``,
    with a cluster's partner, and listed in ``filtered_list`` (the ``n_listed`` marks of the last call
    cleared first).

    Returns (a superior approaches, superiors with an estimated target, entities listed). The whole
    scan is one call with scalar helpers inside: numba updates reference counts atomically for each
    array argument of each call, and per superior that was a third of the simulator's time.
    """
    for k in range(n_listed):
        filtered[filtered_list[k]] = False
    n_listed = 0
    approaching = False
    n_filtered = 0
    for r in range(rp_i[j, IP_RANK] - 1):     # the higher-ranked robots (ranks are 1..m)
        k = rank_order[r]
        if rs_i[k, I_PHASE] != APPROACH:
            continue
        approaching = True
        if not filtering:
            break
        x, y = segment_point(rs_f[k, F_X0], rs_f[k, F_Y0], rs_f[k, F_T0], rs_f[k, F_X1], rs_f[k, F_Y1],
                             rs_f[k, F_T1], t)
        hx = rs_f[k, F_X1] - rs_f[k, F_X0]
        hy = rs_f[k, F_Y1] - rs_f[k, F_Y0]
        norm = math.sqrt(hx * hx + hy * hy)
        if norm <= 0.0:
            continue
        hx = hx / norm
        hy = hy / norm
        max_cross = rp_f[k, P_RADIUS] + entity_radius
        best = -1
        best_cross = math.inf
        best_along = math.inf
        for c in range(n_cand[k]):
            e = cand[k, c]
            if on_field[e]:
                cross, along = alignment(x, y, hx, hy, ent[e, 0], ent[e, 1], max_cross)
                if better_aligned(cross, along, best_cross, best_along):
                    best, best_cross, best_along = e, cross, along
        if best < 0:
            continue
        n_filtered += 1
        for e in (best, partner[best] if status[best] == CLUSTERED else -1):
            if e >= 0 and not filtered[e]:
                filtered[e] = True
                filtered_list[n_listed] = e
                n_listed += 1
    return approaching, n_filtered, n_listed


def refresh_candidates(rs_f, rs_i, rp_f, ent, entity_radius, cand, n_cand, e):
    """Entity e moved (a sweep): update every approaching robot's ``approach_candidates`` for e alone,
    keeping each list ascending."""
    for k in range(rs_i.shape[0]):
        if rs_i[k, I_PHASE] != APPROACH:
            continue
        hx = rs_f[k, F_X1] - rs_f[k, F_X0]
        hy = rs_f[k, F_Y1] - rs_f[k, F_Y0]
        norm = math.sqrt(hx * hx + hy * hy)
        if norm > 0.0:
            n_cand[k] = update_candidate(rs_f[k, F_X0], rs_f[k, F_Y0], hx / norm, hy / norm, ent,
                                         rp_f[k, P_RADIUS] + entity_radius, cand, k, n_cand[k], e)


def count_choice(visited, counters, row, s, a):
    """Count a choice of action a in state s: in the team's union (``visited``: state -> bit mask of
    actions chosen) and in the chooser's own row (its ``CHOSEN`` bit mask)."""
    bit = 1 << a
    if s in visited:
        seen = visited[s]
    else:
        seen = 0
        counters[C_STATES] += 1
    if seen & bit == 0:
        visited[s] = seen | bit
        counters[C_STATE_ACTIONS] += 1
    own = int(row[CHOSEN])
    if own & bit == 0:
        row[CHOSEN] = own | bit
        counters[C_ROBOT_STATE_ACTIONS] += 1


def simulate_trial(entity_start, rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius,
                   cluster_gap, flags, learn, dims, sweeping_useful, tables, fresh, visited, counters, tau, epsilon,
                   trial_index, rng, role_counts, action_counts, result, deliveries):
    """Run one trial, learning online; write its outputs into ``result`` (see R_* columns).

    ``deliveries`` (n, 3) is overwritten with, per entity, the number of times it was delivered,
    the delivery time and the delivering robot's index (a record of the trial for checks).

    ``tables`` (one ``q_table`` dict per robot) learn in place; a state gets its row when the robot
    first decides in it, ``fresh`` being what it reads before. ``visited`` (state -> bit mask of the
    path actions any robot chose there) and ``counters`` (``C_*``) accumulate over trials;
    ``role_counts`` (m, 2) and ``action_counts`` (m, 8) receive this trial's role and path choices.
    """
    n = entity_start.shape[0]
    m = rp_f.shape[0]
    n_actions = static_masks.shape[1]
    ent = entity_start.copy()
    status = np.zeros(n, dtype=np.int64)
    partner = np.full(n, -1, dtype=np.int64)
    rs_f = np.zeros((m, N_RF))
    rs_i = np.zeros((m, N_RI), dtype=np.int64)
    for i in range(m):
        rs_f[i, F_X0] = rp_f[i, P_START_X]
        rs_f[i, F_Y0] = rp_f[i, P_START_Y]
        rs_f[i, F_X1] = rp_f[i, P_START_X]
        rs_f[i, F_Y1] = rp_f[i, P_START_Y]
        rs_i[i, I_PHASE] = DECIDE
        rs_i[i, I_S0] = -1
        rs_i[i, I_T1] = -1
        rs_i[i, I_T2] = -1
    # The field as the decisions read it, kept in step by set_status.
    on_field = np.ones(n, dtype=np.bool_)
    single_raw = np.ones(n, dtype=np.bool_)
    cluster_raw = np.zeros(n, dtype=np.bool_)
    field_counts = np.array([n, 0], dtype=np.int64)     # singles, clustered entities
    filtered_list = np.zeros(n, dtype=np.int64)
    n_filtered_list = 0
    # Per approaching robot, the entities its heading can point at (eq. 9 filtering scans only these).
    cand = np.zeros((m, n), dtype=np.int64)
    n_cand = np.zeros(m, dtype=np.int64)
    filtered = np.zeros(n, dtype=np.bool_)
    single_ok = np.zeros(n, dtype=np.bool_)
    cluster_ok = np.zeros(n, dtype=np.bool_)
    action_mask = np.zeros(n_actions, dtype=np.bool_)
    path_mask = np.zeros(n_actions, dtype=np.bool_)
    role_mask = np.zeros(2, dtype=np.bool_)
    static_bits = np.zeros(m, dtype=np.int64)     # static_masks as bits, for available_count
    for i in range(m):
        for a in range(n_actions):
            if static_masks[i, a]:
                static_bits[i] |= 1 << a
    ones2 = np.ones(2)
    targets = np.full(2, -1, dtype=np.int64)
    raw_targets = np.full(2, -1, dtype=np.int64)
    pos = np.zeros(2)
    other = np.zeros(2)
    leader_pos = np.zeros(2)
    alpha = learn[L_ALPHA]
    gamma = learn[L_GAMMA]
    w = learn[L_W]
    optimistic = flags[FLAG_OPTIMISTIC] != 0
    temporal = flags[FLAG_TEMPORAL] != 0
    filtering = flags[FLAG_FILTERING] != 0
    delivered = 0
    last_delivery = 0.0
    conflicts_avoided = 0
    aborts = 0
    decisions = 0
    for e in range(n):
        deliveries[e, 0] = 0.0
        deliveries[e, 1] = -1.0
        deliveries[e, 2] = -1.0
    while delivered < n:
        j = -1
        t = math.inf
        for r in range(m):
            i = rank_order[r]
            if rs_i[i, I_PHASE] != WAIT and rs_f[i, F_NEXT] < t:
                t = rs_f[i, F_NEXT]
                j = i
        if j < 0:
            raise RuntimeError("abstract simulator deadlock: entities left but no robot can act")
        phase = rs_i[j, I_PHASE]
        wake = False
        if phase == APPROACH:
            a = rs_i[j, I_ACTION]
            first = rs_i[j, I_T1]
            second = rs_i[j, I_T2]
            if a < FIRST_CLUSTER_ACTION or a >= FIRST_SWEEP_ACTION:
                valid = status[first] == SINGLE
            else:
                valid = status[first] == CLUSTERED and partner[first] == second
            if not valid:
                # The target changed on the way (a sweep turned the single into a cluster part).
                abort_action(rs_f, rs_i, j, t, other)
                aborts += 1
                wake_yielding(rs_f, rs_i, t)
                continue
            px = ent[first, 0]
            py = ent[first, 1]
            set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, first, HELD)
            if FIRST_CLUSTER_ACTION <= a < FIRST_SWEEP_ACTION:
                set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, second, HELD)
            for k in range(m):
                if k == j or rs_i[k, I_PHASE] != APPROACH:
                    continue
                if (rs_i[k, I_T1] == first or rs_i[k, I_T2] == first
                        or (FIRST_CLUSTER_ACTION <= a < FIRST_SWEEP_ACTION
                            and (rs_i[k, I_T1] == second or rs_i[k, I_T2] == second))):
                    abort_action(rs_f, rs_i, k, t, other)
                    aborts += 1
            grip_end = t + rp_f[j, P_GRIP]
            if a < FIRST_SWEEP_ACTION:
                dx = px - home[0]
                dy = py - home[1]
                dist = math.sqrt(dx * dx + dy * dy)
                carry = dist - home[2]
                if carry < 0.0:
                    carry = 0.0
                hx = home[0]
                hy = home[1]
                if dist > 0.0:
                    hx = home[0] + dx / dist * home[2]
                    hy = home[1] + dy / dist * home[2]
                move_end = grip_end + carry / rp_f[j, P_CARRY]
                rs_f[j, F_X1] = hx
                rs_f[j, F_Y1] = hy
            else:
                bx = ent[second, 0]
                by = ent[second, 1]
                dx = px - bx
                dy = py - by
                dist = math.sqrt(dx * dx + dy * dy)
                ux = 1.0
                uy = 0.0
                if dist > 0.0:
                    ux = dx / dist
                    uy = dy / dist
                fx = bx + ux * cluster_gap
                fy = by + uy * cluster_gap
                push = math.sqrt((fx - px) ** 2 + (fy - py) ** 2)
                move_end = grip_end + push / rp_f[j, P_SWEEP]
                rs_f[j, F_AUX_X] = fx
                rs_f[j, F_AUX_Y] = fy
                rs_f[j, F_X1] = fx
                rs_f[j, F_Y1] = fy
            rs_f[j, F_X0] = px
            rs_f[j, F_Y0] = py
            rs_f[j, F_T0] = grip_end
            rs_f[j, F_T1] = move_end
            rs_f[j, F_NEXT] = move_end + rp_f[j, P_RELEASE]
            rs_i[j, I_PHASE] = HOLD
            wake = True
        elif phase == HOLD:
            a = rs_i[j, I_ACTION]
            first = rs_i[j, I_T1]
            second = rs_i[j, I_T2]
            duration = t - rs_f[j, F_START]
            reward = -duration * rs_f[j, F_FACTOR]
            if a < FIRST_SWEEP_ACTION:
                set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, first, DELIVERED)
                delivered += 1
                deliveries[first, 0] += 1.0
                deliveries[first, 1] = t
                deliveries[first, 2] = j
                if a >= FIRST_CLUSTER_ACTION:
                    set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, second, DELIVERED)
                    delivered += 1
                    deliveries[second, 0] += 1.0
                    deliveries[second, 1] = t
                    deliveries[second, 2] = j
                last_delivery = t
            else:
                ent[first, 0] = rs_f[j, F_AUX_X]
                ent[first, 1] = rs_f[j, F_AUX_Y]
                if filtering:
                    refresh_candidates(rs_f, rs_i, rp_f, ent, entity_radius, cand, n_cand, first)
                if status[second] == SINGLE:
                    partner[first] = second
                    partner[second] = first
                    set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, first, CLUSTERED)
                    set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, second, CLUSTERED)
                else:
                    # B was taken during the push: A is left where it was pushed, as a single.
                    set_status(status, partner, on_field, single_raw, cluster_raw, field_counts, first, SINGLE)
                    reward = -duration
                    aborts += 1
            rs_f[j, F_X0] = rs_f[j, F_X1]
            rs_f[j, F_Y0] = rs_f[j, F_Y1]
            rs_f[j, F_T0] = t
            rs_f[j, F_T1] = t
            rs_f[j, F_REWARD] = reward
            rs_i[j, I_PENDING] = 1
            rs_i[j, I_PHASE] = DECIDE
            rs_f[j, F_NEXT] = t
            wake = True
        else:
            decisions += 1
            if decisions > MAX_DECISIONS_PER_ENTITY * n:
                raise RuntimeError("abstract simulator: too many decisions in one trial")
            singles = field_counts[0]
            clustered = field_counts[1]
            if rs_i[j, I_PENDING] == 0 and available_count(static_bits[j], singles, clustered // 2,
                                                           sweeping_useful) == 0:
                # Woken with no episode to learn from and nothing it could do even unfiltered: the full
                # decision below would end the same way (waiting, not yielding), at a fraction of the cost.
                rs_i[j, I_YIELDING] = 0
                rs_i[j, I_PHASE] = WAIT
                rs_f[j, F_NEXT] = math.inf
                continue
            approaching, n_filtered, n_filtered_list = filter_superiors(
                rs_f, rs_i, rp_f, rp_i, rank_order, j, t, ent, on_field, status, partner, entity_radius, cand, n_cand,
                filtering, filtered, filtered_list, n_filtered_list)
            mu = 1 if approaching and flags[FLAG_MU] != 0 else 0
            # Targets left after filtering: a filtered cluster has both members marked, its anchor counts it.
            n_single_ok = singles
            n_cluster_ok = clustered // 2
            for k in range(n_filtered_list):
                e = filtered_list[k]
                if single_raw[e]:
                    n_single_ok -= 1
                elif cluster_raw[e]:
                    n_cluster_ok -= 1
            fill_masks(static_masks[j], n_single_ok, n_cluster_ok, sweeping_useful, action_mask, role_mask)
            s = -1
            if rs_i[j, I_PENDING] != 0 or role_mask[0] or role_mask[1]:
                # The observed state, needed to learn or to choose (a robot waiting on does neither).
                s = encode_state(singles, clustered // 2, count_active(rs_i, rp_i, 2), count_active(rs_i, rp_i, 1),
                                 mu, dims[0], dims[1], dims[2])
            if rs_i[j, I_PENDING] != 0:
                table = tables[j]
                reward = rs_f[j, F_REWARD]
                prev = table[rs_i[j, I_STATE]]
                nxt = row_or_fresh(table, s, fresh)
                q_update_standard(prev[ROLE_Q:PATH_Q], rs_i[j, I_ROLE], reward, nxt[ROLE_Q:PATH_Q], False,
                                  role_mask, alpha, gamma)
                path_update(prev[PATH_Q:ETA], prev[ETA:CHOSEN], rs_i[j, I_ACTION], reward, nxt[PATH_Q:ETA], False,
                            action_mask, alpha, gamma, optimistic, trial_index)
                rs_i[j, I_PENDING] = 0
            if not role_mask[0] and not role_mask[1]:
                # Yielding when something would be available without the filter (eq. 9).
                yielding = 0
                if n_filtered > 0 and available_count(static_bits[j], singles, clustered // 2, sweeping_useful) > 0:
                    yielding = 1
                rs_i[j, I_YIELDING] = yielding
                rs_i[j, I_PHASE] = WAIT
                rs_f[j, F_NEXT] = math.inf
                continue
            rs_i[j, I_YIELDING] = 0
            robot_xy(rs_f, j, t, pos)
            for e in range(n):
                single_ok[e] = single_raw[e] and not filtered[e]
                cluster_ok[e] = cluster_raw[e] and not filtered[e] and not filtered[partner[e]]
            if rs_i[j, I_S0] < 0:
                rs_i[j, I_S0] = s
            table = tables[j]
            rows_before = len(table)
            row = row_for_choice(table, s, fresh)
            counters[C_ROBOT_STATES] += len(table) - rows_before
            if role_mask[0] and role_mask[1]:
                if flags[FLAG_ROLE_PREFERENCE] != 0:
                    role = boltzmann_choice(row[ROLE_Q:PATH_Q], role_pref[j], role_mask, tau, rng)
                else:
                    role = boltzmann_choice(row[ROLE_Q:PATH_Q], ones2, role_mask, tau, rng)
            else:
                role = 0 if role_mask[0] else 1
            for a in range(n_actions):
                path_mask[a] = action_mask[a] and ((a < FIRST_SWEEP_ACTION) == (role == 0))
            a = path_choice(row[PATH_Q:ETA], row[ETA:CHOSEN], path_mask, w, temporal, epsilon, rng)
            leader = rp_i[j, IP_LEADER]
            if leader >= 0:
                robot_xy(rs_f, leader, t, leader_pos)
            else:
                leader_pos[0] = pos[0]
                leader_pos[1] = pos[1]
            select_target(a, ent, single_ok, cluster_ok, home[0], home[1], pos[0], pos[1],
                          leader_pos[0], leader_pos[1], targets)
            if FIRST_CLUSTER_ACTION <= a < FIRST_SWEEP_ACTION:
                targets[1] = partner[targets[0]]
            if n_filtered > 0:
                select_target(a, ent, single_raw, cluster_raw, home[0], home[1], pos[0], pos[1],
                              leader_pos[0], leader_pos[1], raw_targets)
                if raw_targets[0] != targets[0] or raw_targets[1] != targets[1]:
                    conflicts_avoided += 1
            count_choice(visited, counters, row, s, a)
            role_counts[j, role] += 1
            action_counts[j, a] += 1
            goal_x = ent[targets[0], 0]
            goal_y = ent[targets[0], 1]
            factor = leader_reward_factor(flags[FLAG_LEADER_REWARD] != 0, leader >= 0, goal_x, goal_y,
                                          leader_pos[0], leader_pos[1], learn[L_LEADER_RADIUS],
                                          learn[L_LEADER_WEIGHT], rp_f[j, P_LEADER_KIN])
            rs_f[j, F_FACTOR] = factor
            rs_i[j, I_ACTION] = a
            rs_i[j, I_ROLE] = role
            rs_i[j, I_T1] = targets[0]
            rs_i[j, I_T2] = targets[1]
            rs_i[j, I_STATE] = s
            rs_f[j, F_START] = t
            dx = goal_x - pos[0]
            dy = goal_y - pos[1]
            dist = math.sqrt(dx * dx + dy * dy)
            rs_f[j, F_X0] = pos[0]
            rs_f[j, F_Y0] = pos[1]
            rs_f[j, F_T0] = t
            rs_f[j, F_X1] = goal_x
            rs_f[j, F_Y1] = goal_y
            rs_f[j, F_T1] = t + dist / rp_f[j, P_SPEED]
            rs_f[j, F_NEXT] = rs_f[j, F_T1]
            rs_i[j, I_PHASE] = APPROACH
            if filtering and dist > 0.0:
                n_cand[j] = approach_candidates(pos[0], pos[1], dx / dist, dy / dist, ent,
                                                rp_f[j, P_RADIUS] + entity_radius, cand, j)
                # Abort rule: lower-ranked robots driving to what this robot now heads for give way.
                e = aligned_target_among(pos[0], pos[1], dx / dist, dy / dist, ent, on_field,
                                         rp_f[j, P_RADIUS] + entity_radius, cand, j, n_cand[j])
                if e >= 0:
                    e_partner = partner[e] if status[e] == CLUSTERED else -1
                    for k in range(m):
                        if rs_i[k, I_PHASE] != APPROACH or rp_i[k, IP_RANK] <= rp_i[j, IP_RANK]:
                            continue
                        k1 = rs_i[k, I_T1]
                        k2 = rs_i[k, I_T2]
                        if k1 == e or k2 == e or (e_partner >= 0 and (k1 == e_partner or k2 == e_partner)):
                            abort_action(rs_f, rs_i, k, t, other)
                            aborts += 1
                            wake_yielding(rs_f, rs_i, t)
        if wake:
            for k in range(m):
                if rs_i[k, I_PHASE] == WAIT:
                    rs_i[k, I_PHASE] = DECIDE
                    rs_f[k, F_NEXT] = t
    min_value = math.inf
    for i in range(m):
        if rs_i[i, I_PENDING] != 0:
            reward = rs_f[i, F_REWARD]
            prev = tables[i][rs_i[i, I_STATE]]
            q_update_standard(prev[ROLE_Q:PATH_Q], rs_i[i, I_ROLE], reward, prev[ROLE_Q:PATH_Q], True, role_mask,
                              alpha, gamma)
            path_update(prev[PATH_Q:ETA], prev[ETA:CHOSEN], rs_i[i, I_ACTION], reward, prev[PATH_Q:ETA], True,
                        action_mask, alpha, gamma, optimistic, trial_index)
            rs_i[i, I_PENDING] = 0
        if rs_i[i, I_S0] >= 0:
            value = masked_max(tables[i][rs_i[i, I_S0]][PATH_Q:ETA], static_masks[i])
            if value < min_value:
                min_value = value
    result[R_COMPLETION] = last_delivery
    result[R_STATES] = counters[C_STATES]
    result[R_STATE_ACTIONS] = counters[C_STATE_ACTIONS]
    result[R_ROBOT_STATES] = counters[C_ROBOT_STATES]
    result[R_ROBOT_STATE_ACTIONS] = counters[C_ROBOT_STATE_ACTIONS]
    result[R_MIN_VALUE] = min_value
    result[R_CONFLICTS_AVOIDED] = conflicts_avoided
    result[R_ABORTS] = aborts
    result[R_DECISIONS] = decisions


def run_trials(entity_start, rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius,
               cluster_gap, flags, learn, dims, sweeping_useful, tables, fresh, visited, counters, taus, epsilons,
               first_trial, rng, role_counts, action_counts, results, deliveries):
    """Run ``len(taus)`` consecutive trials (indices first_trial, first_trial + 1, ...) of one experiment.

    ``deliveries`` ends up holding the record of the last trial.
    """
    for k in range(taus.shape[0]):
        simulate_trial(entity_start, rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius,
                       cluster_gap, flags, learn, dims, sweeping_useful, tables, fresh, visited, counters, taus[k],
                       epsilons[k], first_trial + k, rng, role_counts[k], action_counts[k], results[k], deliveries)
