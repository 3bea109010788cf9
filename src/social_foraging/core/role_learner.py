"""Role level of the hierarchy (Table I): Boltzmann role choice and standard Q-learning (eq. 4).

Kernels (plain functions over numpy arrays, compiled by ``core.kernels``):
``boltzmann_probabilities``, ``boltzmann_choice``, ``q_update_standard``; they work on one state's
row of values. ``learners.RoleLearner`` applies them to the role part of one robot's table for the
robot agent; the batch trainer calls the same kernels on the same rows.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("boltzmann_probabilities", "boltzmann_choice", "masked_max", "td_error", "q_update_standard")


def boltzmann_probabilities(q_row, preference, mask, tau, out):
    """Fill ``out`` with Pr{a} proportional to preference[a] * exp(Q(s, a) / tau) over masked actions.

    Table I's Boltzmann rule; ``preference`` is the social standing of each role (all ones when
    role preference is off, which gives the plain Boltzmann distribution). Returns the number of
    available actions; ``out`` is all zeros when none is available.
    """
    best = -math.inf
    count = 0
    for a in range(q_row.shape[0]):
        out[a] = 0.0
        if mask[a]:
            count += 1
            if q_row[a] > best:
                best = q_row[a]
    if count == 0:
        return 0
    total = 0.0
    for a in range(q_row.shape[0]):
        if mask[a]:
            # Shift by the max so exp never overflows at small temperatures.
            out[a] = preference[a] * math.exp((q_row[a] - best) / tau)
            total += out[a]
    for a in range(q_row.shape[0]):
        out[a] = out[a] / total
    return count


def boltzmann_choice(q_row, preference, mask, tau, rng):
    """Draw an action from the Boltzmann distribution (one ``rng.random()`` draw); -1 if none available."""
    probabilities = np.empty(q_row.shape[0])
    count = boltzmann_probabilities(q_row, preference, mask, tau, probabilities)
    if count == 0:
        return -1
    u = rng.random()
    cumulative = 0.0
    last = -1
    for a in range(q_row.shape[0]):
        if mask[a]:
            cumulative += probabilities[a]
            last = a
            if u < cumulative:
                return a
    return last


def masked_max(q_row, mask):
    """max_a Q(s, a) over the masked actions (-inf when none)."""
    best = -math.inf
    for a in range(q_row.shape[0]):
        if mask[a] and q_row[a] > best:
            best = q_row[a]
    return best


def td_error(q_row, a, r, next_row, terminal, next_mask, gamma):
    """Delta = r + gamma max_a' Q(s',a') - Q(s,a), from the row of s (``q_row``) and the row of s'
    (``next_row``), the max over the actions available in s' (``next_mask``); no bootstrap when
    ``terminal`` (or nothing is available in s')."""
    target = r
    if not terminal:
        best = masked_max(next_row, next_mask)
        if best > -math.inf:
            target = r + gamma * best
    return target - q_row[a]


def q_update_standard(q_row, a, r, next_row, terminal, next_mask, alpha, gamma):
    """Standard Q-learning (eq. 4 / Table I role update) on the row of s; returns the TD error.

    Q(s,a) <- (1-alpha) Q(s,a) + alpha [r + gamma max_a' Q(s',a')] = Q(s,a) + alpha Delta.
    """
    delta = td_error(q_row, a, r, next_row, terminal, next_mask, gamma)
    q_row[a] = q_row[a] + alpha * delta
    return delta
