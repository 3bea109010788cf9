"""Estimate which entity another robot is heading to, from what can be observed of it.

A robot never reads another robot's choice; it sees poses (t, x, y, yaw). The estimate: among the
entities in front of the robot's heading, whose distance is closing, the one best aligned with the
heading (smallest cross-track distance, ties to the nearer) within a tolerance of the two radii.
The abstract simulator uses the same kernel (``aligned_target``) for the eq. 9 filtering and the
abort rule; the ROS robot node uses ``IntentEstimator`` over its pose subscriptions.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

KERNELS = ("alignment", "better_aligned", "aligned_target", "aligned_target_among", "approach_candidates", "may_align", "update_candidate")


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


class IntentEstimator:
    """Pose histories of other robots and their likely targets.

    ``window``: seconds of history used for the heading; ``min_motion``: displacement (m) below
    which the robot is treated as still and its yaw gives the heading; ``max_cross``: cross-track
    tolerance (m), normally robot radius + entity radius.
    """

    def __init__(self, window: float = 1.0, min_motion: float = 0.05, max_cross: float = 0.35) -> None:
        if window <= 0.0 or min_motion <= 0.0 or max_cross <= 0.0:
            raise ValueError("window, min_motion and max_cross must be > 0")
        self.window = float(window)
        self.min_motion = float(min_motion)
        self.max_cross = float(max_cross)
        self._history: dict[int, deque] = {}

    def observe(self, robot_id: int, now: float, x: float, y: float, yaw: float) -> None:
        """Record a pose of ``robot_id`` seen at time ``now``; older poses than the window are dropped."""
        history = self._history.setdefault(int(robot_id), deque())
        if history and now < history[-1][0]:
            history.clear()  # time went backwards (a new trial or a reset): start over
        history.append((float(now), float(x), float(y), float(yaw)))
        while len(history) > 2 and history[1][0] <= now - self.window:
            history.popleft()

    def forget(self, robot_id: int) -> None:
        """Drop the history of a robot (e.g. at a trial start)."""
        self._history.pop(int(robot_id), None)

    def heading(self, robot_id: int, now: float) -> tuple[float, float, float, float, bool] | None:
        """(x, y, hx, hy, moving) from the history, or None without a recent pose."""
        history = self._history.get(int(robot_id))
        if not history or history[-1][0] < now - self.window:
            return None
        t0, x0, y0, _ = history[0]
        _, x1, y1, yaw = history[-1]
        dx, dy = x1 - x0, y1 - y0
        moved = math.hypot(dx, dy)
        if moved >= self.min_motion:
            return x1, y1, dx / moved, dy / moved, True
        return x1, y1, math.cos(yaw), math.sin(yaw), False

    def likely_targets(self, robot_id: int, entity_positions: np.ndarray, now: float,
                       eligible: np.ndarray | None = None) -> list[int]:
        """Entity indices the robot is likely heading to, most likely first (empty if unknown).

        Candidates lie ahead within ``max_cross`` of the heading line and, when the robot moves,
        their distance to it has shrunk over the window (closing). The first element is the one
        ``aligned_target`` picks.
        """
        pose = self.heading(robot_id, now)
        if pose is None:
            return []
        x, y, hx, hy, moving = pose
        positions = np.asarray(entity_positions, dtype=float).reshape(-1, 2)
        mask = np.ones(len(positions), dtype=np.bool_) if eligible is None else np.asarray(eligible, dtype=np.bool_)
        if moving:
            _, x0, y0, _ = self._history[int(robot_id)][0]
            before = np.hypot(positions[:, 0] - x0, positions[:, 1] - y0)
            after = np.hypot(positions[:, 0] - x, positions[:, 1] - y)
            mask = mask & (after < before)
        from social_foraging.core import kernels
        ordered: list[int] = []
        remaining = mask.copy()
        while True:
            best = int(kernels.fast().aligned_target(x, y, hx, hy, positions, remaining, self.max_cross))
            if best < 0:
                return ordered
            ordered.append(best)
            remaining[best] = False
