"""Estimate which entity another robot is heading to, from what can be observed of it.

A robot never reads another robot's choice; it sees poses (t, x, y, yaw). The estimate: among the
entities in front of the robot's heading, whose distance is closing, the one best aligned with the
heading (smallest cross-track distance, ties to the nearer) within a tolerance of the two radii.
The abstract simulator uses the same kernel (``aligned_target``) for the eq. 9 filtering and the
abort rule; the ROS robot node uses ``learners.IntentEstimator`` over its pose subscriptions.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("alignment", "better_aligned", "aligned_target", "aligned_target_among", "approach_candidates", "may_align",
           "update_candidate", "aligned_targets")


CANDIDATE_SLACK = 1e-6   # m; re-evaluating along one segment moves a cross-track distance by ~1e-15 m


def aligned_target(px, py, hx, hy, entity_xy, eligible, max_cross):
    """Index of the eligible entity best aligned with unit heading (hx, hy) from (px, py); -1 if none.

    An entity qualifies when it lies ahead (positive along-track distance) and its cross-track
    distance is at most ``max_cross``; the smallest cross-track wins, then the nearest.
    """
    n = entity_xy.shape[0]
    return aligned_target_among(px, py, hx, hy, entity_xy, eligible, max_cross, np.arange(n).reshape(1, n), 0, n)


def aligned_target_among(px, py, hx, hy, entity_xy, eligible, max_cross, candidates, row, count):
    """``aligned_target`` over ``candidates[row, :count]`` only (ascending entity indices), the same rule.

    The 2-D table and a row index, not a row view: in numba a view costs atomic reference counting.
    """
    best = -1
    best_cross = math.inf
    best_along = math.inf
    for k in range(count):
        e = candidates[row, k]
        if not eligible[e]:
            continue
        cross, along = alignment(px, py, hx, hy, entity_xy[e, 0], entity_xy[e, 1], max_cross)
        if better_aligned(cross, along, best_cross, best_along):
            best = e
            best_cross = cross
            best_along = along
    return best


def aligned_targets(headings, count, entity_xy, eligible, out):
    """``aligned_target`` among the ``eligible`` entities of each robot in rows ``headings[:count]`` (x, y, unit hx,
    hy, max_cross each) into ``out[:count]``: one call for every robot seen approaching in a tick."""
    for r in range(count):
        out[r] = aligned_target(headings[r, 0], headings[r, 1], headings[r, 2], headings[r, 3], entity_xy, eligible,
                                headings[r, 4])


def alignment(px, py, hx, hy, ex, ey, max_cross):
    """(cross-track, along-track) distance of an entity at (ex, ey) for a robot at (px, py) with unit
    heading (hx, hy); the cross-track distance is inf when the entity cannot be the target (not ahead,
    or farther than ``max_cross`` from the line)."""
    dx = ex - px
    dy = ey - py
    along = dx * hx + dy * hy
    if along <= 0.0:
        return math.inf, along
    cross = abs(dx * hy - dy * hx)
    if cross > max_cross:
        return math.inf, along
    return cross, along


def better_aligned(cross, along, best_cross, best_along):
    """Whether an entity at (cross, along) (``alignment``) beats the best so far: it qualifies, and it is
    closer to the line, or as close and nearer."""
    return cross != math.inf and (cross < best_cross or (cross == best_cross and along < best_along))


def approach_candidates(px, py, hx, hy, entity_xy, max_cross, out, row):
    """Write into ``out[row]`` the entities ``aligned_target`` can pick for a robot anywhere ahead on the straight
    segment from (px, py) along (hx, hy), ascending; returns their number.

    Along such a segment the cross-track distance of an entity does not change and its along-track
    distance only shrinks, so only entities ahead of the start and near the line ever qualify: the
    simulator scans these few instead of the whole field at every decision of a lower-ranked robot.
    """
    count = 0
    for e in range(entity_xy.shape[0]):
        if may_align(px, py, hx, hy, entity_xy, max_cross, e):
            out[row, count] = e
            count += 1
    return count


def may_align(px, py, hx, hy, entity_xy, max_cross, e):
    """Whether entity e can be ``aligned_target`` for a robot ahead on the segment (``approach_candidates``)."""
    dx = entity_xy[e, 0] - px
    dy = entity_xy[e, 1] - py
    return dx * hx + dy * hy > -CANDIDATE_SLACK and abs(dx * hy - dy * hx) <= max_cross + CANDIDATE_SLACK


def update_candidate(px, py, hx, hy, entity_xy, max_cross, candidates, row, count, e):
    """Entity e moved: drop it from the ascending ``candidates[row, :count]`` and put it back in order if it
    still ``may_align``; returns the new count."""
    kept = 0
    for k in range(count):
        if candidates[row, k] != e:
            candidates[row, kept] = candidates[row, k]
            kept += 1
    if may_align(px, py, hx, hy, entity_xy, max_cross, e):
        k = kept
        while k > 0 and candidates[row, k - 1] > e:
            candidates[row, k] = candidates[row, k - 1]
            k -= 1
        candidates[row, k] = e
        kept += 1
    return kept
