"""Path level of the hierarchy: distributed optimistic Q-learning (eq. 7) with the eq. 8 choice.

Social variant: the update applies only non-negative TD errors (eq. 7) and the greedy choice is
argmax_a Q(s, a) + w * eta(s, a) (eq. 8), with eta(s, a) the index of the latest trial in which
action a taken in s did at least as well as its value (TD error >= 0: "the most recent behaviors
yielding maximum Q value"). Non-social variant: standard Q-learning and argmax with a uniformly
random tie-break. Both explore epsilon-greedily with the same schedule. Tables start at a floor
below any achievable return (``q_floor``), which makes eq. 7 well defined with non-positive rewards
(with a 0 start and rewards < 0 every TD error would be negative and nothing would be learned).
"""

from __future__ import annotations

import math

from social_foraging.core.role_learner import q_update_standard, td_error

KERNELS = ("greedy_action", "path_choice", "q_update_optimistic", "path_update")


def greedy_action(q_row, eta_row, mask, w, temporal, rng):
    """argmax over masked actions of Q + w * eta (eq. 8) when ``temporal``, else of Q.

    Remaining exact ties are broken uniformly at random (one ``rng.random()`` draw, only when
    there is a tie). Returns -1 when no action is available.
    """
    best = -math.inf
    n_best = 0
    for a in range(q_row.shape[0]):
        if not mask[a]:
            continue
        value = q_row[a] + w * eta_row[a] if temporal else q_row[a]
        if value > best:
            best = value
            n_best = 1
        elif value == best:
            n_best += 1
    if n_best == 0:
        return -1
    pick = 0
    if n_best > 1:
        pick = int(rng.random() * n_best)
        if pick >= n_best:
            pick = n_best - 1
    seen = 0
    for a in range(q_row.shape[0]):
        if not mask[a]:
            continue
        value = q_row[a] + w * eta_row[a] if temporal else q_row[a]
        if value == best:
            if seen == pick:
                return a
            seen += 1
    return -1


def path_choice(q_row, eta_row, mask, w, temporal, epsilon, rng):
    """Epsilon-greedy path choice: one draw decides exploring (uniform over masked actions) or greedy."""
    count = 0
    for a in range(mask.shape[0]):
        if mask[a]:
            count += 1
    if count == 0:
        return -1
    if rng.random() < epsilon:
        pick = int(rng.random() * count)
        if pick >= count:
            pick = count - 1
        for a in range(mask.shape[0]):
            if mask[a]:
                if pick == 0:
                    return a
                pick -= 1
    return greedy_action(q_row, eta_row, mask, w, temporal, rng)


def q_update_optimistic(q_row, a, r, next_row, terminal, next_mask, alpha, gamma):
    """Distributed Q-learning, eq. 7, on the row of s: Q += alpha * Delta only when Delta >= 0; returns Delta."""
    delta = td_error(q_row, a, r, next_row, terminal, next_mask, gamma)
    if delta >= 0.0:
        q_row[a] = q_row[a] + alpha * delta
    return delta


def path_update(q_row, eta_row, a, r, next_row, terminal, next_mask, alpha, gamma, optimistic, trial_index):
    """One path episode on the rows of s and s': eq. 7 (``optimistic``) or eq. 4, then
    eta(s, a) = trial when Delta >= 0."""
    if optimistic:
        delta = q_update_optimistic(q_row, a, r, next_row, terminal, next_mask, alpha, gamma)
    else:
        delta = q_update_standard(q_row, a, r, next_row, terminal, next_mask, alpha, gamma)
    if delta >= 0.0:
        eta_row[a] = trial_index
    return delta
