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

import numpy as np

from social_foraging.core.actions import N_ACTIONS
from social_foraging.core.q_table import CHOSEN, ETA, PATH_Q, QTable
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
        from social_foraging.core import kernels
        row = self.table.row(state_index)
        return int(kernels.fast().path_choice(row[PATH_Q:ETA], row[ETA:CHOSEN], np.asarray(mask, dtype=np.bool_), self.w,
                                              self.temporal, float(epsilon), rng))

    def greedy(self, state_index: int, mask: np.ndarray, rng: np.random.Generator) -> int:
        """The recorded best path policy pi* of Table I at a state (no exploration)."""
        from social_foraging.core import kernels
        row = self.table.row(state_index)
        return int(kernels.fast().greedy_action(row[PATH_Q:ETA], row[ETA:CHOSEN], np.asarray(mask, dtype=np.bool_),
                                                self.w, self.temporal, rng))

    def update(self, s: int, a: int, r: float, s_next: int, terminal: bool, trial_index: int,
               next_mask: np.ndarray | None = None) -> float:
        """Apply the path update for one episode ending in ``s_next``; returns the TD error."""
        from social_foraging.core import kernels
        if next_mask is None:
            next_mask = np.ones(N_ACTIONS, dtype=np.bool_)
        row = self.table.row(s, insert=True)
        return float(kernels.fast().path_update(row[PATH_Q:ETA], row[ETA:CHOSEN], int(a), float(r),
                                                self.table.path_q(s_next), bool(terminal),
                                                np.asarray(next_mask, dtype=np.bool_), self.alpha, self.gamma,
                                                self.optimistic, int(trial_index)))
