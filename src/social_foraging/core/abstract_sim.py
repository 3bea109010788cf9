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
from social_foraging.core.actions import fill_masks, leader_reward_factor, select_target
from social_foraging.core.intent_estimate import (aligned_target_among, alignment, approach_candidates, better_aligned,
                                                  update_candidate)
from social_foraging.core.observation import in_view, mark_seen, observe, search_leg
from social_foraging.core.decision import (C_ROBOT_STATE_ACTIONS, C_ROBOT_STATES, C_STATE_ACTIONS, C_STATES,
                                           N_COUNTERS, count_choice, learn_episode)
from social_foraging.core.path_learner import path_choice, path_update
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q, ROLE_Q, row_for_choice, row_or_fresh
from social_foraging.core.role_learner import boltzmann_choice, masked_max, q_update_standard

KERNELS = ("segment_point", "robot_xy", "abort_action", "wake_yielding", "set_status", "count_active",
           "count_active_seen", "true_poses", "look", "known_view", "filter_seen_superiors", "reset_views",
           "start_search", "filter_superiors", "refresh_candidates", "start_trial", "place_robots", "save_tally", "run_events", "run_events_external",
           "finish_trial", "simulate_trial", "run_trials")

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
# Phases (SEARCH: a leg of the search behaviour, partial observability only).
WAIT, DECIDE, APPROACH, HOLD, SEARCH = range(5)
# Entity status.
SINGLE, CLUSTERED, HELD, DELIVERED = range(4)
# Condition flags (int array).
FLAG_ROLE_PREFERENCE, FLAG_FILTERING, FLAG_LEADER_REWARD, FLAG_OPTIMISTIC, FLAG_TEMPORAL, FLAG_MU = range(6)
N_FLAGS = 6
# Learning parameters (float array).
L_ALPHA, L_GAMMA, L_W, L_LEADER_WEIGHT, L_LEADER_RADIUS = range(5)
N_LEARN = 5
# The observation model (``core.observation``; scenario ``observation:``): float and int parameters.
O_ENTITY_RANGE, O_ROBOT_RANGE, O_NOISE, O_WIDTH, O_HEIGHT = range(5)
N_OF = 5
OI_PARTIAL, OI_MEMORY, OI_COLUMNS, OI_ROWS = range(4)
N_OI = 4
# Per-trial outputs (float array columns).
(R_COMPLETION, R_STATES, R_STATE_ACTIONS, R_MIN_VALUE, R_CONFLICTS_AVOIDED, R_ABORTS, R_DECISIONS, R_ROBOT_STATES,
 R_ROBOT_STATE_ACTIONS) = range(9)
N_RESULTS = 9
# The trial state of ``start_trial``: entity rows (int, bool), mask rows, role-mask rows, target pairs, points.
E_STATUS, E_PARTNER, E_FILTERED_LIST = range(3)
N_EI = 3
B_ON_FIELD, B_SINGLE_RAW, B_CLUSTER_RAW, B_FILTERED, B_SINGLE_OK, B_CLUSTER_OK = range(6)
N_EB = 6
M_ACTION, M_PATH, M_RAW = range(3)
N_M = 3
RM_ROLE, RM_RAW = range(2)
N_RM = 2
TG_CHOSEN, TG_RAW = range(2)
N_TG = 2
PT_POS, PT_OTHER, PT_LEADER = range(3)
N_PT = 3
# The event loop's running counts (int) and times (float), and a decision handed to the caller.
(T_DELIVERED, T_CONFLICTS_AVOIDED, T_ABORTS, T_DECISIONS, T_N_FILTERED_LIST, T_CHOOSER, T_STATE, T_N_FILTERED,
 T_CHOICE) = range(9)
N_T = 9
TF_LAST_DELIVERY, TF_NOW = range(2)
N_TF = 2
# Inlined into simulate_trial (see run_events); filter_superiors into run_events, since numba updates each
# array argument's reference count atomically per call, which the paper's small teams notice.
INLINE = ("start_trial", "run_events", "filter_superiors")
WAIT_ACTION = 8          # the choice of a robot with nothing available: wait until something changes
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


def start_trial(entity_start, n_robots, n_actions, deliveries, obs_i):
    """The state of a new trial on ``entity_start``: every entity a single, every robot about to decide.

    Returns the arrays ``run_events`` and ``finish_trial`` work on (the ``E_*``, ``B_*``, ``M_*``,
    ``RM_*``, ``TG_*``, ``PT_*``, ``T_*`` and ``TF_*`` rows and columns name their parts), then the
    robots' views under partial observability (``obs_i[OI_PARTIAL]``; one-element placeholders
    otherwise): per robot its ``observation`` memory (known, believed positions, [state, partner] rows,
    robots seen, robots' last seen poses), its search grid's last-seen times, the true poses at a
    decision, and two rows of scratch (known singles, known cluster anchors). Robots are placed by
    ``place_robots`` (and their views reset by ``reset_views``). ``deliveries`` is cleared.
    """
    n = entity_start.shape[0]
    ent = entity_start.copy()
    ent_i = np.zeros((N_EI, n), dtype=np.int64)
    ent_i[E_PARTNER, :] = -1
    ent_b = np.zeros((N_EB, n), dtype=np.bool_)
    ent_b[B_ON_FIELD, :] = True
    ent_b[B_SINGLE_RAW, :] = True
    field_counts = np.array([n, 0], dtype=np.int64)     # singles, clustered entities
    # Per approaching robot, the entities its heading can point at (eq. 9 filtering scans only these).
    cand = np.zeros((n_robots, n), dtype=np.int64)
    n_cand = np.zeros(n_robots, dtype=np.int64)
    rs_f = np.zeros((n_robots, N_RF))
    rs_i = np.zeros((n_robots, N_RI), dtype=np.int64)
    masks = np.zeros((N_M, n_actions), dtype=np.bool_)
    roles = np.zeros((N_RM, 2), dtype=np.bool_)
    pair = np.full((N_TG, 2), -1, dtype=np.int64)
    points = np.zeros((N_PT, 2))
    tally_i = np.zeros(N_T, dtype=np.int64)
    tally_i[T_CHOOSER] = -1
    tally_f = np.zeros(N_TF)
    for e in range(n):
        deliveries[e, 0] = 0.0
        deliveries[e, 1] = -1.0
        deliveries[e, 2] = -1.0
    partial = obs_i[OI_PARTIAL] != 0
    m_v = n_robots if partial else 1
    n_v = n if partial else 1
    cells = obs_i[OI_COLUMNS] * obs_i[OI_ROWS] if partial else 1
    view_b = np.zeros((m_v, n_v), dtype=np.bool_)
    view_xy = np.zeros((m_v, n_v, 2))
    view_i = np.full((2, m_v, n_v), -1, dtype=np.int64)
    seen = np.zeros((m_v, m_v), dtype=np.bool_)
    robot_mem = np.zeros((m_v, m_v, 3))
    last_seen = np.full((m_v, cells), -math.inf)
    poses = np.zeros((m_v, 3))
    view_ok = np.zeros((2, n_v), dtype=np.bool_)
    return (ent, ent_i, ent_b, field_counts, cand, n_cand, rs_f, rs_i, masks, roles, pair, points, tally_i, tally_f,
            view_b, view_xy, view_i, seen, robot_mem, last_seen, poses, view_ok)


def reset_views(rp_f, obs_i, view_b, robot_mem, last_seen):
    """Every robot's view at a trial's start: no entity known, every teammate at its start pose (static
    knowledge), no search cell seen. A no-op with the model off."""
    if obs_i[OI_PARTIAL] == 0:
        return
    m = rp_f.shape[0]
    for j in range(m):
        for e in range(view_b.shape[1]):
            view_b[j, e] = False
        for k in range(m):
            robot_mem[j, k, 0] = rp_f[k, P_START_X]
            robot_mem[j, k, 1] = rp_f[k, P_START_Y]
            robot_mem[j, k, 2] = 0.0
        for c in range(last_seen.shape[1]):
            last_seen[j, c] = -math.inf


def true_poses(rs_f, t, poses):
    """Every robot's true (x, y, yaw) at time t into ``poses`` (yaw along its current segment, 0 at rest)."""
    for k in range(rs_f.shape[0]):
        x, y = segment_point(rs_f[k, F_X0], rs_f[k, F_Y0], rs_f[k, F_T0], rs_f[k, F_X1], rs_f[k, F_Y1],
                             rs_f[k, F_T1], t)
        poses[k, 0] = x
        poses[k, 1] = y
        hx = rs_f[k, F_X1] - rs_f[k, F_X0]
        hy = rs_f[k, F_Y1] - rs_f[k, F_Y0]
        poses[k, 2] = math.atan2(hy, hx) if hx != 0.0 or hy != 0.0 else 0.0


def look(rs_f, rp_f, obs_f, obs_i, rngs, j, t, ent, status, partner, entity_radius, view_b, view_xy, view_i,
         seen, robot_mem, last_seen, poses):
    """Robot j observes at time t (``observation.observe`` on its own generator ``rngs[j]``) and stamps the
    search cells it sees."""
    true_poses(rs_f, t, poses)
    observe(poses, ent, status, partner, j, obs_f[O_ENTITY_RANGE], obs_f[O_ROBOT_RANGE], obs_f[O_NOISE],
            rp_f[j, P_RADIUS] + entity_radius, obs_i[OI_MEMORY] != 0, rngs[j], view_b[j], view_xy[j], view_i[0, j],
            view_i[1, j], seen[j], robot_mem[j])
    mark_seen(last_seen[j], obs_i[OI_COLUMNS], obs_i[OI_ROWS], obs_f[O_WIDTH], obs_f[O_HEIGHT], poses[j, 0],
              poses[j, 1], obs_f[O_ENTITY_RANGE], t)


def known_view(view_b, view_i, j, view_ok):
    """Robot j's known singles (``view_ok[0]``) and cluster anchors (``view_ok[1]``, the lower index of a pair
    both of whose entities it knows as clustered); returns (singles, clustered entities) as it counts them."""
    singles = 0
    clusters = 0
    for e in range(view_b.shape[1]):
        single = view_b[j, e] and view_i[0, j, e] == SINGLE
        q = view_i[1, j, e]
        anchor = (view_b[j, e] and view_i[0, j, e] == CLUSTERED and q > e and view_b[j, q]
                  and view_i[0, j, q] == CLUSTERED)
        view_ok[0, e] = single
        view_ok[1, e] = anchor
        if single:
            singles += 1
        if anchor:
            clusters += 1
    return singles, 2 * clusters


def count_active_seen(rs_i, rp_i, capacity, seen_row):
    """``count_active`` as a robot sees it: a teammate out of its robot range counts as active."""
    count = 0
    for k in range(rs_i.shape[0]):
        if rp_i[k, IP_CAPACITY] == capacity and (
                not seen_row[k] or rs_i[k, I_PHASE] != WAIT or rs_i[k, I_YIELDING] != 0):
            count += 1
    return count


def filter_seen_superiors(rs_i, rp_f, rp_i, rank_order, j, view_b, view_xy, view_i, seen, robot_mem, entity_radius,
                          filtering, filtered, filtered_list, n_listed):
    """Eq. 9 under partial observability: ``filter_superiors``'s rule over the superiors robot j sees
    approaching, from their seen poses (noisy position, exact heading) and among the entities j knows, at
    their believed positions. Returns what ``filter_superiors`` returns."""
    for k in range(n_listed):
        filtered[filtered_list[k]] = False
    n_listed = 0
    approaching = False
    n_filtered = 0
    for r in range(rp_i[j, IP_RANK] - 1):
        k = rank_order[r]
        if rs_i[k, I_PHASE] != APPROACH or not seen[j, k]:
            continue
        approaching = True
        if not filtering:
            break
        x = robot_mem[j, k, 0]
        y = robot_mem[j, k, 1]
        hx = math.cos(robot_mem[j, k, 2])
        hy = math.sin(robot_mem[j, k, 2])
        max_cross = rp_f[k, P_RADIUS] + entity_radius
        best = -1
        best_cross = math.inf
        best_along = math.inf
        for e in range(view_b.shape[1]):
            if view_b[j, e]:
                cross, along = alignment(x, y, hx, hy, view_xy[j, e, 0], view_xy[j, e, 1], max_cross)
                if better_aligned(cross, along, best_cross, best_along):
                    best, best_cross, best_along = e, cross, along
        if best < 0:
            continue
        n_filtered += 1
        for e in (best, view_i[1, j, best] if view_i[0, j, best] == CLUSTERED else -1):
            if e >= 0 and not filtered[e]:
                filtered[e] = True
                filtered_list[n_listed] = e
                n_listed += 1
    return approaching, n_filtered, n_listed


def start_search(rs_f, rs_i, rp_f, obs_f, obs_i, last_seen, j, t, pos, goal):
    """Robot j, knowing of nothing to do, starts a search leg (``observation.search_leg``) from ``pos``;
    False when there is nowhere to go (a one-cell grid whose centre it stands on: it then waits)."""
    search_leg(last_seen[j], obs_i[OI_COLUMNS], obs_i[OI_ROWS], obs_f[O_WIDTH], obs_f[O_HEIGHT], pos[0], pos[1],
               obs_f[O_ENTITY_RANGE], goal)
    dx = goal[0] - pos[0]
    dy = goal[1] - pos[1]
    dist = math.sqrt(dx * dx + dy * dy)
    if dist <= 0.0:
        return False
    rs_f[j, F_X0] = pos[0]
    rs_f[j, F_Y0] = pos[1]
    rs_f[j, F_T0] = t
    rs_f[j, F_X1] = goal[0]
    rs_f[j, F_Y1] = goal[1]
    rs_f[j, F_T1] = t + dist / rp_f[j, P_SPEED]
    rs_f[j, F_NEXT] = rs_f[j, F_T1]
    rs_i[j, I_PHASE] = SEARCH
    rs_i[j, I_YIELDING] = 0
    return True


def place_robots(rp_f, rs_f, rs_i):
    """Every robot at its start position, about to decide."""
    for i in range(rp_f.shape[0]):
        rs_f[i, F_X0] = rp_f[i, P_START_X]
        rs_f[i, F_Y0] = rp_f[i, P_START_Y]
        rs_f[i, F_X1] = rp_f[i, P_START_X]
        rs_f[i, F_Y1] = rp_f[i, P_START_Y]
        rs_i[i, I_PHASE] = DECIDE
        rs_i[i, I_S0] = -1
        rs_i[i, I_T1] = -1
        rs_i[i, I_T2] = -1


def save_tally(tally_i, tally_f, delivered, conflicts_avoided, aborts, decisions, n_filtered_list, last_delivery, now):
    """Keep the event loop's running counts in the trial state, so a later call resumes them."""
    tally_i[T_DELIVERED] = delivered
    tally_i[T_CONFLICTS_AVOIDED] = conflicts_avoided
    tally_i[T_ABORTS] = aborts
    tally_i[T_DECISIONS] = decisions
    tally_i[T_N_FILTERED_LIST] = n_filtered_list
    tally_f[TF_LAST_DELIVERY] = last_delivery
    tally_f[TF_NOW] = now


def run_events(team, tables, fresh, visited, counters, tau, epsilon, trial_index, rng, role_counts, action_counts,
               deliveries, state, t_end):
    """Process a trial's events in time order (rank order breaks ties), from ``state`` (``start_trial``'s tuple);
    ``team`` is (rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius, cluster_gap, flags,
    learn, dims, sweeping_useful, obs_f, obs_i, rngs), the last three the observation model (``O_*``, ``OI_*``)
    and the robots' own noise generators. Few arguments, so numba can inline it into ``simulate_trial``
    (``INLINE``), where the trial's arrays are allocated: inlined, the trainer's loop is as fast as it was
    written in one function; called, it was 5-15 % slower.

    It stays one function, past a screen, because splitting it cost the trainer more than it gave. Split into named
    steps inlined the same way (next event, arrive, release, and the decision's state, learning, waiting or
    searching, choice, start and abort rule), it gave bit-identical trials (plain and compiled, every shipped
    scenario, with and without an observation model) but took more CPU time: 2.0x with steps that take ``team`` and
    ``state`` and pick their arrays (``scripts/bench/bench_trainer_ab.py``, 2 rounds x 5 repeats, 1.87-2.37x per
    item), and 1.2-1.3x with steps that take the arrays themselves, some twenty each (scenario 2, 2,000 trials, best
    of 5, alternating, under either refcount style). Micro-benchmarks of inlined steps over tuples of arrays or
    their rows show no such cost, so where the time goes is not known.

    Returns -1 when every entity is home and -2 when the next event lies beyond ``t_end`` (the state
    then stays at that event). With a generator ``rng`` each decision learns and chooses here
    (the kernel calls of ``decision.learn_episode`` / ``choose_action``). With ``rng`` None (external
    mode, ``run_events_external``; ``tables`` and ``visited`` None too, and numba compiles that variant
    without the learning branches) a decision that has an episode to learn from or
    something to choose returns the robot's index instead, its state in
    ``tally_i[T_STATE]``, its masks in ``masks[M_ACTION]`` / ``roles[RM_ROLE]``, its reward in
    ``rs_f[j, F_REWARD]`` (when ``rs_i[j, I_PENDING]``), and the next call, with the chosen path
    action in ``tally_i[T_CHOICE]`` (``WAIT_ACTION`` when nothing is available), carries it out.
    """
    (rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius, cluster_gap, flags, learn, dims,
     sweeping_useful, obs_f, obs_i, rngs) = team
    (ent, ent_i, ent_b, field_counts, cand, n_cand, rs_f, rs_i, masks, roles, pair, points, tally_i, tally_f,
     view_b, view_xy, view_i, seen, robot_mem, last_seen, poses, view_ok) = state
    partial = obs_i[OI_PARTIAL] != 0
    # A robot that knows of nothing to do searches only when there may be entities it does not see.
    searching = partial and obs_f[O_ENTITY_RANGE] != math.inf
    n = ent.shape[0]
    m = rp_f.shape[0]
    n_actions = static_masks.shape[1]
    # Search legs end in decisions too: a searcher may take one per cell of its grid before it finds anything.
    decision_cap = MAX_DECISIONS_PER_ENTITY * n * (last_seen.shape[1] if searching else 1)
    status = ent_i[E_STATUS]
    partner = ent_i[E_PARTNER]
    filtered_list = ent_i[E_FILTERED_LIST]
    on_field = ent_b[B_ON_FIELD]
    single_raw = ent_b[B_SINGLE_RAW]
    cluster_raw = ent_b[B_CLUSTER_RAW]
    filtered = ent_b[B_FILTERED]
    single_ok = ent_b[B_SINGLE_OK]
    cluster_ok = ent_b[B_CLUSTER_OK]
    action_mask = masks[M_ACTION]
    path_mask = masks[M_PATH]
    raw_mask = masks[M_RAW]
    role_mask = roles[RM_ROLE]
    raw_roles = roles[RM_RAW]
    targets = pair[TG_CHOSEN]
    raw_targets = pair[TG_RAW]
    pos = points[PT_POS]
    other = points[PT_OTHER]
    leader_pos = points[PT_LEADER]
    ones2 = np.ones(2)
    alpha = learn[L_ALPHA]
    gamma = learn[L_GAMMA]
    w = learn[L_W]
    optimistic = flags[FLAG_OPTIMISTIC] != 0
    temporal = flags[FLAG_TEMPORAL] != 0
    filtering = flags[FLAG_FILTERING] != 0
    delivered = tally_i[T_DELIVERED]
    conflicts_avoided = tally_i[T_CONFLICTS_AVOIDED]
    aborts = tally_i[T_ABORTS]
    decisions = tally_i[T_DECISIONS]
    n_filtered_list = tally_i[T_N_FILTERED_LIST]
    last_delivery = tally_f[TF_LAST_DELIVERY]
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
        if t > t_end:
            save_tally(tally_i, tally_f, delivered, conflicts_avoided, aborts, decisions, n_filtered_list,
                       last_delivery, t_end)
            return -2
        phase = rs_i[j, I_PHASE]
        wake = False
        if phase == SEARCH:
            # The leg's end: look around and choose again.
            rs_i[j, I_PHASE] = DECIDE
            continue
        if phase == APPROACH:
            a = rs_i[j, I_ACTION]
            first = rs_i[j, I_T1]
            second = rs_i[j, I_T2]
            if a < FIRST_CLUSTER_ACTION or a >= FIRST_SWEEP_ACTION:
                valid = status[first] == SINGLE
            else:
                valid = status[first] == CLUSTERED and partner[first] == second
            if partial:
                # It arrives at its estimate and looks: the target must be there, within grip reach.
                look(rs_f, rp_f, obs_f, obs_i, rngs, j, t, ent, status, partner, entity_radius, view_b, view_xy,
                     view_i, seen, robot_mem, last_seen, poses)
                valid = valid and in_view(rs_f[j, F_X1], rs_f[j, F_Y1], ent[first, 0], ent[first, 1], 0.0,
                                          rp_f[j, P_RADIUS] + entity_radius)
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
                if partial:
                    # Only a robot that has the entity in view sees it taken; the others find it gone on arrival.
                    robot_xy(rs_f, k, t, other)
                    if not in_view(other[0], other[1], px, py, obs_f[O_ENTITY_RANGE], rp_f[k, P_RADIUS] + entity_radius):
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
            choice = WAIT_ACTION
            if tally_i[T_CHOOSER] == j:
                # The decision handed to the caller, resumed with its choice on the same observation.
                choice = tally_i[T_CHOICE]
                s = tally_i[T_STATE]
                n_filtered = tally_i[T_N_FILTERED]
                tally_i[T_CHOOSER] = -1
                rs_i[j, I_PENDING] = 0
                singles = field_counts[0]
                clustered = field_counts[1]
                if partial:
                    singles, clustered = known_view(view_b, view_i, j, view_ok)
            else:
                decisions += 1
                if decisions > decision_cap:
                    raise RuntimeError("abstract simulator: too many decisions in one trial")
                singles = field_counts[0]
                clustered = field_counts[1]
                if partial:
                    look(rs_f, rp_f, obs_f, obs_i, rngs, j, t, ent, status, partner, entity_radius, view_b, view_xy,
                         view_i, seen, robot_mem, last_seen, poses)
                    singles, clustered = known_view(view_b, view_i, j, view_ok)
                if not searching and rs_i[j, I_PENDING] == 0 and fill_masks(static_masks[j], singles, clustered // 2,
                                                                            sweeping_useful, raw_mask, raw_roles) == 0:
                    # Woken with no episode to learn from and nothing it could do even unfiltered: the full
                    # decision below would end the same way (waiting, not yielding), at a fraction of the cost.
                    rs_i[j, I_YIELDING] = 0
                    rs_i[j, I_PHASE] = WAIT
                    rs_f[j, F_NEXT] = math.inf
                    continue
                robot_xy(rs_f, j, t, pos)
                if partial:
                    approaching, n_filtered, n_filtered_list = filter_seen_superiors(
                        rs_i, rp_f, rp_i, rank_order, j, view_b, view_xy, view_i, seen, robot_mem, entity_radius,
                        filtering, filtered, filtered_list, n_filtered_list)
                else:
                    approaching, n_filtered, n_filtered_list = filter_superiors(
                        rs_f, rs_i, rp_f, rp_i, rank_order, j, t, ent, on_field, status, partner, entity_radius, cand,
                        n_cand, filtering, filtered, filtered_list, n_filtered_list)
                mu = 1 if approaching and flags[FLAG_MU] != 0 else 0
                # Targets left after filtering: a filtered cluster has both members marked, its anchor counts it.
                n_single_ok = singles
                n_cluster_ok = clustered // 2
                for k in range(n_filtered_list):
                    e = filtered_list[k]
                    if (view_ok[0, e] if partial else single_raw[e]):
                        n_single_ok -= 1
                    elif (view_ok[1, e] if partial else cluster_raw[e]):
                        n_cluster_ok -= 1
                fill_masks(static_masks[j], n_single_ok, n_cluster_ok, sweeping_useful, action_mask, role_mask)
                s = -1
                if rs_i[j, I_PENDING] != 0 or role_mask[0] or role_mask[1]:
                    # The observed state, needed to learn or to choose (a robot waiting on does neither).
                    if partial:
                        active_p2 = count_active_seen(rs_i, rp_i, 2, seen[j])
                        active_s_p1 = count_active_seen(rs_i, rp_i, 1, seen[j])
                    else:
                        active_p2 = count_active(rs_i, rp_i, 2)
                        active_s_p1 = count_active(rs_i, rp_i, 1)
                    s = encode_state(singles, clustered // 2, active_p2, active_s_p1, mu, dims[0], dims[1], dims[2])
                if rng is None:
                    if rs_i[j, I_PENDING] != 0 or role_mask[0] or role_mask[1]:
                        tally_i[T_CHOOSER] = j
                        tally_i[T_STATE] = s
                        tally_i[T_N_FILTERED] = n_filtered
                        save_tally(tally_i, tally_f, delivered, conflicts_avoided, aborts, decisions, n_filtered_list,
                                   last_delivery, t)
                        return j
                elif rs_i[j, I_PENDING] != 0:
                    # decision.learn_episode, written out: a call per decision costs the trainer 15-30 %.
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
                if n_filtered > 0 and fill_masks(static_masks[j], singles, clustered // 2, sweeping_useful,
                                                 raw_mask, raw_roles) > 0:
                    yielding = 1
                if searching and yielding == 0:
                    robot_xy(rs_f, j, t, pos)
                    if start_search(rs_f, rs_i, rp_f, obs_f, obs_i, last_seen, j, t, pos, other):
                        continue
                rs_i[j, I_YIELDING] = yielding
                rs_i[j, I_PHASE] = WAIT
                rs_f[j, F_NEXT] = math.inf
                continue
            rs_i[j, I_YIELDING] = 0
            # What the robot acts on: the field itself, or under partial observability what it knows of it.
            if partial:
                e_xy = view_xy[j]
                e_partner = view_i[1, j]
                for e in range(n):
                    single_ok[e] = view_ok[0, e] and not filtered[e]
                    cluster_ok[e] = view_ok[1, e] and not filtered[e] and not filtered[e_partner[e]]
            else:
                e_xy = ent
                e_partner = partner
                for e in range(n):
                    single_ok[e] = single_raw[e] and not filtered[e]
                    cluster_ok[e] = cluster_raw[e] and not filtered[e] and not filtered[partner[e]]
            if rs_i[j, I_S0] < 0:
                rs_i[j, I_S0] = s
            if rng is None:
                a = choice
            else:
                # decision.choose_action, written out for the same reason.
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
                count_choice(visited, counters, row, s, a)
            role = 1 if a >= FIRST_SWEEP_ACTION else 0
            leader = rp_i[j, IP_LEADER]
            if leader >= 0 and partial:
                leader_pos[0] = robot_mem[j, leader, 0]
                leader_pos[1] = robot_mem[j, leader, 1]
            elif leader >= 0:
                robot_xy(rs_f, leader, t, leader_pos)
            else:
                leader_pos[0] = pos[0]
                leader_pos[1] = pos[1]
            select_target(a, e_xy, single_ok, cluster_ok, home[0], home[1], pos[0], pos[1],
                          leader_pos[0], leader_pos[1], targets)
            if FIRST_CLUSTER_ACTION <= a < FIRST_SWEEP_ACTION:
                targets[1] = e_partner[targets[0]]
            if n_filtered > 0:
                if partial:
                    select_target(a, e_xy, view_ok[0], view_ok[1], home[0], home[1], pos[0], pos[1],
                                  leader_pos[0], leader_pos[1], raw_targets)
                else:
                    select_target(a, ent, single_raw, cluster_raw, home[0], home[1], pos[0], pos[1],
                                  leader_pos[0], leader_pos[1], raw_targets)
                if raw_targets[0] != targets[0] or raw_targets[1] != targets[1]:
                    conflicts_avoided += 1
            role_counts[j, role] += 1
            action_counts[j, a] += 1
            goal_x = e_xy[targets[0], 0]
            goal_y = e_xy[targets[0], 1]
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
                    e_mate = partner[e] if status[e] == CLUSTERED else -1
                    for k in range(m):
                        if rs_i[k, I_PHASE] != APPROACH or rp_i[k, IP_RANK] <= rp_i[j, IP_RANK]:
                            continue
                        if partial:
                            # Only a robot within robot range sees this robot turn towards its target.
                            robot_xy(rs_f, k, t, other)
                            if not in_view(other[0], other[1], pos[0], pos[1], obs_f[O_ROBOT_RANGE], 0.0):
                                continue
                        k1 = rs_i[k, I_T1]
                        k2 = rs_i[k, I_T2]
                        if k1 == e or k2 == e or (e_mate >= 0 and (k1 == e_mate or k2 == e_mate)):
                            abort_action(rs_f, rs_i, k, t, other)
                            aborts += 1
                            wake_yielding(rs_f, rs_i, t)
        if wake:
            for k in range(m):
                if rs_i[k, I_PHASE] == WAIT:
                    rs_i[k, I_PHASE] = DECIDE
                    rs_f[k, F_NEXT] = t
    save_tally(tally_i, tally_f, delivered, conflicts_avoided, aborts, decisions, n_filtered_list, last_delivery,
               last_delivery)
    return -1


def run_events_external(rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius, cluster_gap, flags,
                        learn, dims, sweeping_useful, obs_f, obs_i, rngs, fresh, counters, role_counts, action_counts,
                        deliveries, ent, ent_i, ent_b, field_counts, cand, n_cand, rs_f, rs_i, masks, roles, pair, points,
                        tally_i, tally_f, view_b, view_xy, view_i, seen, robot_mem, last_seen, poses, view_ok, t_end):
    """``run_events`` in external mode, on flat arguments: arrays and numbers cross from Python cheaply, a tuple
    does not."""
    team = (rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius, cluster_gap, flags, learn, dims,
            sweeping_useful, obs_f, obs_i, rngs)
    state = (ent, ent_i, ent_b, field_counts, cand, n_cand, rs_f, rs_i, masks, roles, pair, points, tally_i, tally_f,
             view_b, view_xy, view_i, seen, robot_mem, last_seen, poses, view_ok)
    return run_events(team, None, fresh, None, counters, 0.0, 0.0, 0, None, role_counts, action_counts, deliveries,
                      state, t_end)


def finish_trial(static_masks, flags, learn, tables, fresh, counters, trial_index, rs_f, rs_i, masks, roles, tally_i,
                 tally_f, result):
    """Close a finished trial: every robot's last episode learns as terminal; the trial's outputs into
    ``result`` (``R_*`` columns)."""
    min_value = math.inf
    for i in range(rs_i.shape[0]):
        if rs_i[i, I_PENDING] != 0:
            learn_episode(tables[i], fresh, rs_i[i, I_STATE], rs_i[i, I_ROLE], rs_i[i, I_ACTION], rs_f[i, F_REWARD],
                          rs_i[i, I_STATE], True, roles[RM_ROLE], masks[M_ACTION], learn[L_ALPHA], learn[L_GAMMA],
                          flags[FLAG_OPTIMISTIC] != 0, trial_index)
            rs_i[i, I_PENDING] = 0
        if rs_i[i, I_S0] >= 0:
            value = masked_max(tables[i][rs_i[i, I_S0]][PATH_Q:ETA], static_masks[i])
            if value < min_value:
                min_value = value
    result[R_COMPLETION] = tally_f[TF_LAST_DELIVERY]
    result[R_STATES] = counters[C_STATES]
    result[R_STATE_ACTIONS] = counters[C_STATE_ACTIONS]
    result[R_ROBOT_STATES] = counters[C_ROBOT_STATES]
    result[R_ROBOT_STATE_ACTIONS] = counters[C_ROBOT_STATE_ACTIONS]
    result[R_MIN_VALUE] = min_value
    result[R_CONFLICTS_AVOIDED] = tally_i[T_CONFLICTS_AVOIDED]
    result[R_ABORTS] = tally_i[T_ABORTS]
    result[R_DECISIONS] = tally_i[T_DECISIONS]


def simulate_trial(entity_start, rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius,
                   cluster_gap, flags, learn, dims, sweeping_useful, obs_f, obs_i, rngs, tables, fresh, visited, counters,
                   tau, epsilon, trial_index, rng, role_counts, action_counts, result, deliveries):
    """Run one trial, learning online; write its outputs into ``result`` (see R_* columns).

    ``deliveries`` (n, 3) is overwritten with, per entity, the number of times it was delivered,
    the delivery time and the delivering robot's index (a record of the trial for checks).

    ``tables`` (one ``q_table`` dict per robot) learn in place; a state gets its row when the robot
    first decides in it, ``fresh`` being what it reads before. ``visited`` (state -> bit mask of the
    path actions any robot chose there) and ``counters`` (``C_*``) accumulate over trials;
    ``role_counts`` (m, 2) and ``action_counts`` (m, 8) receive this trial's role and path choices.
    """
    state = start_trial(entity_start, rp_f.shape[0], static_masks.shape[1], deliveries, obs_i)
    place_robots(rp_f, state[6], state[7])
    reset_views(rp_f, obs_i, state[14], state[18], state[19])
    team = (rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius, cluster_gap, flags, learn, dims,
            sweeping_useful, obs_f, obs_i, rngs)
    run_events(team, tables, fresh, visited, counters, tau, epsilon, trial_index, rng, role_counts, action_counts,
               deliveries, state, math.inf)
    finish_trial(static_masks, flags, learn, tables, fresh, counters, trial_index, state[6], state[7], state[8],
                 state[9], state[12], state[13], result)



def run_trials(entity_start, rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius,
               cluster_gap, flags, learn, dims, sweeping_useful, obs_f, obs_i, rngs, tables, fresh, visited, counters,
               taus, epsilons, first_trial, rng, role_counts, action_counts, results, deliveries):
    """Run ``len(taus)`` consecutive trials (indices first_trial, first_trial + 1, ...) of one experiment.

    ``deliveries`` ends up holding the record of the last trial.
    """
    for k in range(taus.shape[0]):
        simulate_trial(entity_start, rp_f, rp_i, static_masks, role_pref, rank_order, home, entity_radius,
                       cluster_gap, flags, learn, dims, sweeping_useful, obs_f, obs_i, rngs, tables, fresh, visited,
                       counters, taus[k], epsilons[k], first_trial + k, rng, role_counts[k], action_counts[k], results[k],
                       deliveries)
