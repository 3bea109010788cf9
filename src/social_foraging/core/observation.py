"""What one robot knows of the field under partial observability (the paper's Dec-POMDP future work, Sec. V).

The one implementation of the observation model of a scenario's ``observation:`` block
(``scenario.ObservationSpec``) and of the search behaviour of a robot that knows of nothing to do.
Every backend calls these kernels: the abstract simulator at each of its events, the physical team and
the ROS robot node every control tick. They are plain kernels (numba twins via ``kernels``), on plain
numpy arrays and numbers; they write into the arrays they are given and keep no state of their own.

**Entity and robot states.** ``entity_state`` uses the codes shared by the abstract simulator and
``Entity.msg``: 0 single, 1 clustered (both lying on the field), anything above (2 held, 3 delivered)
not lying on the field. Positions are metres in the map frame; yaw in radians.

**A robot's memory** is six arrays, allocated by ``new_memory`` and carried from one call to the next:

- ``known`` (n,) bool: the entities the robot knows of (seen now, or remembered);
- ``known_xy`` (n, 2) float: where it believes each known entity is (its last, noisy, sighting);
- ``known_state`` (n,) int: the state it last saw (0 single, 1 clustered);
- ``known_partner`` (n,) int: the partner it last saw for a clustered entity (-1 otherwise);
- ``robot_seen`` (m,) bool: the robots it sees now (itself always);
- ``robot_xy`` (m, 3) float: the last seen pose (x, y, yaw) of every robot; a robot starts knowing every
  teammate's start pose (the start layout is static knowledge).

**Draws.** ``observe`` draws from the observer's own generator only when ``pose_noise > 0``, and in this
order: for each entity in index order that lies on the field within view but beyond grip reach, two
normals (x then y, sd ``pose_noise``); then for each other robot in index order within ``robot_range``,
two normals (x then y). Nothing else draws, so two callers that observe the same truth in the same
order with equally seeded generators know exactly the same.
"""

from __future__ import annotations

import math

import numpy as np

KERNELS = ("observe", "in_view", "cell_centre", "search_cell", "mark_seen", "search_leg")

LYING_SINGLE = 0
LYING_CLUSTERED = 1


OBSERVATION_STREAM = 0x0B5E       # keeps the robots' noise streams apart from every other stream of a seed


def robot_generators(seed: int, m: int) -> list[np.random.Generator]:
    """The m robots' own noise generators for an experiment's ``seed``: robot i draws from
    ``default_rng([seed, OBSERVATION_STREAM, i])`` in every backend, so they draw alike."""
    return [np.random.default_rng([int(seed), OBSERVATION_STREAM, i]) for i in range(m)]


def new_memory(n_entities: int, start_poses: np.ndarray):
    """A robot's memory at the start of a trial: no entity known, every robot at its start pose.

    ``start_poses`` (m, 3): x, y, yaw of every robot at the trial's start. Returns the tuple
    (known, known_xy, known_state, known_partner, robot_seen, robot_xy) that ``observe`` updates.
    """
    start_poses = np.asarray(start_poses, dtype=float)
    return (np.zeros(n_entities, dtype=np.bool_), np.zeros((n_entities, 2)),
            np.zeros(n_entities, dtype=np.int64), np.full(n_entities, -1, dtype=np.int64),
            np.zeros(start_poses.shape[0], dtype=np.bool_), start_poses.copy())


def in_view(ox, oy, x, y, view_range, grip_reach):
    """Whether a point at (x, y) lies within ``view_range`` or within ``grip_reach`` of an observer at (ox, oy)."""
    dx = x - ox
    dy = y - oy
    d2 = dx * dx + dy * dy
    return d2 <= view_range * view_range or d2 <= grip_reach * grip_reach


def observe(robot_pose, entity_xy, entity_state, entity_partner, observer, entity_range, robot_range, pose_noise,
            grip_reach, memory, rng, known, known_xy, known_state, known_partner, robot_seen, robot_xy):
    """Update robot ``observer``'s memory (the six arrays of ``new_memory``) with what it sees now.

    Inputs, all true values: ``robot_pose`` (m, 3) x, y, yaw of every robot; ``entity_xy`` (n, 2);
    ``entity_state`` (n,) int (0 single, 1 clustered, >= 2 not on the field); ``entity_partner`` (n,) int,
    the other entity of a cluster (-1 otherwise). ``observer``: the robot's 0-based index. Ranges and
    ``grip_reach`` in m (``math.inf`` for no limit); ``pose_noise`` the sd in m; ``memory`` bool;
    ``rng`` the observer's own ``numpy.random.Generator`` (drawn from only when ``pose_noise > 0``,
    in the order of the module docstring).

    The rule, entity by entity: one lying on the field within ``entity_range`` (or within ``grip_reach``)
    of the observer is known, with its state and partner, at its true position plus noise (exactly within
    grip reach). One not seen is forgotten when ``memory`` is false, or when it is known but its believed
    position is in view (the robot looks where it should be and finds nothing: it was taken, moved, or
    the estimate was off), or when it is in view but no longer lying (held or delivered); otherwise a
    known entity keeps its last seen state. Robots: the observer sees itself exactly; every other robot
    within ``robot_range`` is seen at its position plus noise, with its exact yaw; one out of range keeps
    its last seen pose in ``robot_xy``. Returns the number of entities known.
    """
    ox = robot_pose[observer, 0]
    oy = robot_pose[observer, 1]
    noisy = pose_noise > 0.0
    count = 0
    for e in range(entity_xy.shape[0]):
        ex = entity_xy[e, 0]
        ey = entity_xy[e, 1]
        lying = entity_state[e] == LYING_SINGLE or entity_state[e] == LYING_CLUSTERED
        seen_here = in_view(ox, oy, ex, ey, entity_range, grip_reach)
        if lying and seen_here:
            known[e] = True
            if noisy and not in_view(ox, oy, ex, ey, 0.0, grip_reach):
                ex = ex + rng.normal(0.0, pose_noise)
                ey = ey + rng.normal(0.0, pose_noise)
            known_xy[e, 0] = ex
            known_xy[e, 1] = ey
            known_state[e] = entity_state[e]
            known_partner[e] = entity_partner[e] if entity_state[e] == LYING_CLUSTERED else -1
        elif not memory or seen_here or (
                known[e] and in_view(ox, oy, known_xy[e, 0], known_xy[e, 1], entity_range, grip_reach)):
            known[e] = False
        if known[e]:
            count += 1
    for k in range(robot_pose.shape[0]):
        x = robot_pose[k, 0]
        y = robot_pose[k, 1]
        seen = k == observer or in_view(ox, oy, x, y, robot_range, 0.0)
        robot_seen[k] = seen
        if not seen:
            continue
        if noisy and k != observer:
            x = x + rng.normal(0.0, pose_noise)
            y = y + rng.normal(0.0, pose_noise)
        robot_xy[k, 0] = x
        robot_xy[k, 1] = y
        robot_xy[k, 2] = robot_pose[k, 2]
    return count


# -- search: what a robot does when it knows of nothing it could do ------------------------------------------

def search_grid_shape(width: float, height: float, entity_range: float) -> tuple[int, int]:
    """(columns, rows) of a robot's search grid over a ``width`` x ``height`` field: square cells of side
    sqrt(2) x ``entity_range`` at most, so a robot at a cell's centre sees all of the cell."""
    if entity_range == math.inf:
        return 1, 1
    side = math.sqrt(2.0) * entity_range
    return max(1, math.ceil(width / side)), max(1, math.ceil(height / side))


def cell_centre(cell, columns, rows, width, height):
    """Map-frame centre of cell ``cell`` (row-major from the field's (-width/2, -height/2) corner)."""
    col = cell % columns
    row = cell // columns
    return (-0.5 * width + (col + 0.5) * width / columns, -0.5 * height + (row + 0.5) * height / rows)


def mark_seen(last_seen, columns, rows, width, height, x, y, entity_range, now):
    """Stamp ``now`` into ``last_seen`` (columns * rows,) for every cell an observer at (x, y) sees all of
    (every point of it within ``entity_range``: its centre's distance plus its half-diagonal)."""
    half_diagonal = 0.5 * math.sqrt((width / columns) ** 2 + (height / rows) ** 2)
    for cell in range(columns * rows):
        cx, cy = cell_centre(cell, columns, rows, width, height)
        if math.sqrt((cx - x) ** 2 + (cy - y) ** 2) + half_diagonal <= entity_range * (1.0 + 1e-12):
            last_seen[cell] = now


def search_cell(last_seen, columns, rows, width, height, x, y):
    """The cell a searching robot at (x, y) heads for: the one it saw least recently, then the nearest
    to it, then the lowest index (deterministic, no draw)."""
    best = 0
    best_seen = math.inf
    best_d2 = math.inf
    for cell in range(columns * rows):
        cx, cy = cell_centre(cell, columns, rows, width, height)
        d2 = (cx - x) ** 2 + (cy - y) ** 2
        if last_seen[cell] < best_seen or (last_seen[cell] == best_seen and d2 < best_d2):
            best = cell
            best_seen = last_seen[cell]
            best_d2 = d2
    return best


def search_leg(last_seen, columns, rows, width, height, x, y, max_leg, out):
    """The next point of a searching robot at (x, y), into out[0], out[1]: toward the centre of
    ``search_cell``, at most ``max_leg`` m away (the abstract simulator observes at each leg's end, so a leg
    no longer than the entity range leaves no gap in what the robot has looked at). Returns the cell."""
    cell = search_cell(last_seen, columns, rows, width, height, x, y)
    cx, cy = cell_centre(cell, columns, rows, width, height)
    dx = cx - x
    dy = cy - y
    dist = math.sqrt(dx * dx + dy * dy)
    if dist > max_leg:
        cx = x + dx / dist * max_leg
        cy = y + dy / dist * max_leg
    out[0] = cx
    out[1] = cy
    return cell
