"""The physical world's per-substep robot arithmetic, on plain arrays: the velocities that the robots'
commands give, and after pymunk's step the overlaps undone, the walls held and the distance added.

``world.physics_world`` reads every body of its pymunk space in one batch call (``pymunk.batch``: one
row per body, in the space's own order) and calls these kernels with ``rows[i]``, the batch row of the
i-th active robot in id order. The rules are those of the world's model (its module docstring); this
module only does their arithmetic, so that a substep makes a few calls instead of several per robot.

Squares are taken as ``d ** two`` with ``two`` = 2.0 passed in: libm's ``pow(d, 2.0)``, which is what a
Python ``d ** 2`` computes, differs from ``d * d`` in the last bit for about 1 value in 1,000 (glibc
2.36). A literal exponent would let LLVM turn the compiled twin's power into a product; an argument
keeps the call, so both twins move the robots to the same bits as the world always has.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("robot_velocities", "settle_robots", "take_positions", "separate_pairs")

STATE_WIDTH = 6          # a body's row in the state batch: x, y, angle, vx, vy, angular velocity
POSITION_WIDTH = 2       # in the position batch: x, y
VELOCITY_WIDTH = 3       # in the velocity batch: vx, vy, angular velocity
SQUARE = 2.0             # the exponent passed as ``two``


def robot_velocities(state: np.ndarray, rows: np.ndarray, linear: np.ndarray, angular: np.ndarray,
                     busy: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` (VELOCITY_WIDTH per body) from ``state`` (STATE_WIDTH per body): every body keeps its
    velocity, except that an active robot drives at ``linear[i]`` (m/s, already within its limit) along
    its heading and turns at ``angular[i]`` (rad/s), or stands still while ``busy[i]`` (gripping or
    releasing)."""
    for b in range(len(state) // STATE_WIDTH):
        for k in range(VELOCITY_WIDTH):
            out[VELOCITY_WIDTH * b + k] = state[STATE_WIDTH * b + 3 + k]
    for i in range(len(rows)):
        r = rows[i]
        if busy[i]:
            out[VELOCITY_WIDTH * r] = 0.0
            out[VELOCITY_WIDTH * r + 1] = 0.0
            out[VELOCITY_WIDTH * r + 2] = 0.0
        else:
            heading = state[STATE_WIDTH * r + 2]
            out[VELOCITY_WIDTH * r] = linear[i] * math.cos(heading)
            out[VELOCITY_WIDTH * r + 1] = linear[i] * math.sin(heading)
            out[VELOCITY_WIDTH * r + 2] = angular[i]


def take_positions(after: np.ndarray, rows: np.ndarray, xs: np.ndarray, ys: np.ndarray, moved: np.ndarray) -> None:
    """Each robot's position in the batch ``after`` (POSITION_WIDTH per body, robot i at row ``rows[i]``) into
    ``xs``, ``ys``, none of them ``moved``."""
    for i in range(len(rows)):
        xs[i] = after[POSITION_WIDTH * rows[i]]
        ys[i] = after[POSITION_WIDTH * rows[i] + 1]
        moved[i] = False


def separate_pairs(xs: np.ndarray, ys: np.ndarray, radii: np.ndarray, moved: np.ndarray, first: np.ndarray,
                   second: np.ndarray, take: np.ndarray, shift_limit: float, two: float) -> bool:
    """Move each overlapping pair (first[k], second[k]) with ``take[k]`` apart by half the overlap, in
    order, in place (each pair sees the moves of the pairs before it); False, and stop, as soon as a
    robot has been moved ``shift_limit`` or more in all."""
    shift = np.zeros(len(xs))
    for k in range(len(first)):
        if not take[k]:
            continue
        i, j = first[k], second[k]
        dx = xs[j] - xs[i]
        dy = ys[j] - ys[i]
        gap = math.sqrt(dx ** two + dy ** two)
        overlap = radii[i] + radii[j] - gap
        if overlap <= 0.0:
            continue
        if gap > 1e-9:
            ux, uy = dx / gap, dy / gap
        else:
            ux, uy = 1.0, 0.0
        half = overlap / 2.0
        xs[i], ys[i] = xs[i] - ux * half, ys[i] - uy * half
        xs[j], ys[j] = xs[j] + ux * half, ys[j] + uy * half
        moved[i] = True
        moved[j] = True
        shift[i] += half
        shift[j] += half
        if shift[i] >= shift_limit or shift[j] >= shift_limit:
            return False
    return True


def settle_robots(after: np.ndarray, before: np.ndarray, rows: np.ndarray, radii: np.ndarray, half_w: np.ndarray,
                  half_h: np.ndarray, first: np.ndarray, second: np.ndarray, reach_squared: np.ndarray,
                  margin: float, distance: np.ndarray, xs: np.ndarray, ys: np.ndarray, moved: np.ndarray,
                  two: float) -> int:
    """After pymunk's step: each robot's final position into ``xs``, ``ys``, ``moved[i]`` where it differs
    from the body's (the body must be set there), and the distance it went this substep added to
    ``distance[i]``; returns how many robots were moved (most substeps move none, and the caller then
    has no body to set).

    ``after`` holds the bodies' positions (POSITION_WIDTH per body), ``before`` the state batch taken before
    the step. Velocity control leaves overlaps, so each pair moves apart by half its overlap, pairs in
    order (``separate_pairs``). With ``margin`` > 0 only the pairs within ``margin`` of touching are taken
    (``reach_squared`` is each pair's (r_i + r_j + margin)^2): a pair farther apart cannot overlap unless
    its robots are moved by the margin together, so once a robot has been moved a quarter of it every
    pair is taken again, from the start: the outcome is that of the pass over every pair. Velocity
    control also pushes a body into a wall faster than contacts resolve, so a centre is then held inside
    ``half_w``, ``half_h``. The distance is the body's actual displacement, so pushes by others count.
    """
    n = len(rows)
    take_positions(after, rows, xs, ys, moved)
    every = np.ones(len(first), dtype=np.bool_)
    if margin > 0.0:
        near = np.empty(len(first), dtype=np.bool_)
        for k in range(len(first)):
            dx = xs[second[k]] - xs[first[k]]
            dy = ys[second[k]] - ys[first[k]]
            near[k] = dx * dx + dy * dy < reach_squared[k]
        if not separate_pairs(xs, ys, radii, moved, first, second, near, margin / 4.0, two):
            take_positions(after, rows, xs, ys, moved)
            separate_pairs(xs, ys, radii, moved, first, second, every, math.inf, two)
    else:
        separate_pairs(xs, ys, radii, moved, first, second, every, math.inf, two)
    for i in range(n):
        x, y = xs[i], ys[i]
        if abs(x) > half_w[i] or abs(y) > half_h[i]:
            x, y = min(max(x, -half_w[i]), half_w[i]), min(max(y, -half_h[i]), half_h[i])
            xs[i], ys[i] = x, y
            moved[i] = True
        r = rows[i]
        distance[i] += math.sqrt((x - before[STATE_WIDTH * r]) ** two + (y - before[STATE_WIDTH * r + 1]) ** two)
    return int(np.count_nonzero(moved))
