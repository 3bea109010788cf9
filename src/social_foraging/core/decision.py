"""One robot's decision at both levels of the hierarchy (Table I), on its sparse table.

``learn_episode`` applies an ended episode's updates (eq. 4 at the role level, eq. 7 or eq. 4 at
the path level, with eta); ``choose_action`` draws a role (Boltzmann) and a path action (eq. 8 or
argmax, epsilon-greedy) and counts the choice. The paper's learners driven through the ``foraging_v0``
environment call them; the batch trainer's event loop (``abstract_sim.run_events``) runs the same
kernel calls written out in its loop (a call per decision, even inlined by numba, made the trainer
15-30 % slower) and calls ``learn_episode`` for each trial's terminal episodes. A test checks that
both give the same trials and tables, draw for draw.
"""

from __future__ import annotations

from social_foraging.core.path_learner import path_choice, path_update
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q, ROLE_Q, row_for_choice, row_or_fresh
from social_foraging.core.role_learner import boltzmann_choice, q_update_standard

KERNELS = ("count_choice", "learn_episode", "choose_action")

# Counters accumulated over an experiment's trials.
C_STATES, C_STATE_ACTIONS, C_ROBOT_STATES, C_ROBOT_STATE_ACTIONS = range(4)
N_COUNTERS = 4
FIRST_SWEEP_ACTION = 6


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


def learn_episode(table, fresh, prev_state, role, action, reward, next_state, terminal, role_mask, action_mask,
                  alpha, gamma, optimistic, trial_index):
    """Update the row of ``prev_state`` for an episode (role, path action) that earned ``reward`` and
    ended in ``next_state`` (read, never inserted; ignored when ``terminal``), whose available roles and
    path actions are ``role_mask`` / ``action_mask``."""
    prev = table[prev_state]
    nxt = row_or_fresh(table, next_state, fresh)
    q_update_standard(prev[ROLE_Q:PATH_Q], role, reward, nxt[ROLE_Q:PATH_Q], terminal, role_mask, alpha, gamma)
    path_update(prev[PATH_Q:ETA], prev[ETA:CHOSEN], action, reward, nxt[PATH_Q:ETA], terminal, action_mask, alpha,
                gamma, optimistic, trial_index)


def choose_action(table, fresh, s, role_mask, action_mask, path_mask, preference, tau, epsilon, w, temporal, rng,
                  visited, counters):
    """The path action chosen in state ``s`` (its role is implied: sweeps are the sweeper's).

    The role is drawn by Boltzmann over ``role_mask`` with ``preference`` (no draw when only one role
    is available), then the path action among that role's available actions (``path_mask`` is
    overwritten). The state gets its row on first choice; ``counters`` / ``visited`` count it.
    Needs at least one available role.
    """
    rows_before = len(table)
    row = row_for_choice(table, s, fresh)
    counters[C_ROBOT_STATES] += len(table) - rows_before
    if role_mask[0] and role_mask[1]:
        role = boltzmann_choice(row[ROLE_Q:PATH_Q], preference, role_mask, tau, rng)
    else:
        role = 0 if role_mask[0] else 1
    for a in range(action_mask.shape[0]):
        path_mask[a] = action_mask[a] and ((a < FIRST_SWEEP_ACTION) == (role == 0))
    a = path_choice(row[PATH_Q:ETA], row[ETA:CHOSEN], path_mask, w, temporal, epsilon, rng)
    count_choice(visited, counters, row, s, a)
    return a
