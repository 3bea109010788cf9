"""PhysicsWorld without ROS: limits, handling times, delivery, clusters, faults, determinism."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from social_foraging.core import kernels, robot_motion
from social_foraging.core.scenario import validate_scenario
from social_foraging.world import physics_world
from social_foraging.world.physics_world import (CARRIED, CLUSTERED, DELIVERED, SINGLE, start_poses,
                                                 world_from_scenario)

SCENARIO_2 = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "scenario_2.yaml"
P2, S_P1 = 1, 4   # robot ids of a P2 and an S_P1 in scenario 2


@pytest.fixture()
def scenario():
    return validate_scenario(yaml.safe_load(SCENARIO_2.read_text()), str(SCENARIO_2))


def make_world(scenario, entities, poses=None):
    world = world_from_scenario(scenario, 0.05)
    if poses is None:
        poses = np.array([[-8.0 + 2.0 * k, -8.0, 0.0] for k in range(scenario.n_robots)])
    world.reset(np.asarray(entities, dtype=float), np.asarray(poses, dtype=float))
    return world


def drive(world, robot_id, linear, angular, seconds):
    world.set_command(robot_id, linear, angular)
    world.step(seconds)
    world.set_command(robot_id, 0.0, 0.0)


def entity(world, entity_id):
    return next(e for e in world.entity_views() if e.entity_id == entity_id)


def test_speed_is_clamped_to_type_limits(scenario):
    world = make_world(scenario, [[5.0, 5.0]])
    drive(world, P2, 10.0, 0.0, 2.0)
    x, _, _ = world.robot_pose(P2)
    assert x - (-8.0) == pytest.approx(2.0 * 0.5, abs=1e-6)     # P2 unloaded speed 0.5 m/s
    drive(world, S_P1, -10.0, 0.0, 1.0)
    assert world.robot_pose(S_P1)[0] - (-2.0) == pytest.approx(-0.6, abs=1e-6)
    world.set_command(P2, 0.0, 100.0)
    assert world.robots[P2].angular == pytest.approx(math.pi)


def test_non_finite_command_stops_the_robot(scenario):
    world = make_world(scenario, [[5.0, 5.0]])
    world.set_command(P2, float("nan"), float("inf"))
    world.step(1.0)
    assert world.robot_pose(P2) == pytest.approx((-8.0, -8.0, 0.0))


def test_grip_needs_reach_holds_still_for_grip_time_then_carries_at_carry_speed(scenario):
    world = make_world(scenario, [[-7.0, -8.0]])
    assert world.request_grip(P2, [1]).detail == "entity 1 out of reach"
    drive(world, P2, 0.5, 0.0, 1.2)                       # to x = -7.4, 0.6 m from the entity
    assert world.request_grip(P2, [1]) is None
    world.set_command(P2, 0.5, 0.0)
    events = world.step(1.95)
    assert entity(world, 1).state == SINGLE and not events
    assert world.robot_pose(P2)[0] == pytest.approx(-7.4, abs=1e-6)   # held still while gripping
    events = world.step(0.05)
    assert [e.kind for e in events] == ["gripped"]
    assert entity(world, 1).state == CARRIED and entity(world, 1).carrier_id == P2
    drive(world, P2, 10.0, 0.0, 1.0)
    assert world.robot_pose(P2)[0] == pytest.approx(-7.4 + 0.4, abs=1e-6)   # carry speed 0.4
    assert (entity(world, 1).x, entity(world, 1).y) == world.robot_pose(P2)[:2]     # where its carrier is


def test_release_at_home_delivers_and_outside_leaves_a_single(scenario):
    world = make_world(scenario, [[0.5, 0.0], [2.9, 0.0]], poses=[[0.0, 0.0, 0.0]] + [[-8.0 + 2 * k, -8.0, 0.0]
                                                                                   for k in range(1, 5)])
    assert world.request_grip(P2, [1]) is None
    world.step(2.0)
    assert world.request_release(P2) is None
    events = world.step(1.0)
    assert [e.kind for e in events] == ["released", "delivered"]
    assert entity(world, 1).state == DELIVERED and not world.all_delivered()
    world.set_command(P2, 0.5, 0.0)
    world.step(5.0)                                         # to x = 2.5, within reach of entity 2
    world.set_command(P2, 0.0, 0.0)
    assert world.request_grip(P2, [2]) is None
    world.step(2.0)
    assert world.request_release(P2) is None
    world.step(1.0)
    assert entity(world, 2).state == SINGLE and entity(world, 2).x == pytest.approx(2.5, abs=1e-6)
    assert world.last_delivery == pytest.approx(3.0)


def test_sweeper_push_makes_a_cluster_that_a_p2_takes_whole(scenario):
    poses = [[-8.0 + 2 * k, -8.0, 0.0] for k in range(5)]
    poses[S_P1 - 1] = [0.0, 5.0, 0.0]
    world = make_world(scenario, [[0.45, 5.0], [2.0, 5.0]], poses)
    assert world.request_push_start(P2, 1).detail == "robot type cannot sweep"
    assert world.request_push_start(S_P1, 1) is None
    world.set_command(S_P1, 1.0, 0.0)
    events = world.step(1.5)                              # S_P1 grip time: held still, then pushing
    assert [e.kind for e in events] == ["push_started"] and world.robot_pose(S_P1)[0] == 0.0
    assert world.speed_limit(S_P1) == 0.4
    for _ in range(100):
        events += world.step(0.05)
        if entity(world, 1).state == CLUSTERED:
            break
    assert [e.kind for e in events] == ["push_started", "clustered"]
    # held in front (x = 0.2 + 0.1), pushed until 0.3 m short of x = 2.0 at 0.4 m/s, then the 1 s release
    assert world.time == pytest.approx(1.5 + (2.0 - 0.3 - 0.3) / 0.4 + 1.0, abs=0.11)
    first, second = entity(world, 1), entity(world, 2)
    assert first.cluster_id == 2 and second.cluster_id == 1 and second.state == CLUSTERED
    assert math.hypot(first.x - second.x, first.y - second.y) <= scenario.entities.cluster_distance + 1e-9
    assert world.pushing(S_P1) == 0                       # the push ends with the cluster
    assert world.request_grip(S_P1, [1]).detail == "over capacity"   # an S_P1 carries one
    world.robots[P2].body.position = (second.x - 0.3, second.y)
    assert world.request_grip(P2, [2]) is None
    world.step(2.0)
    assert {entity(world, 1).state, entity(world, 2).state} == {CARRIED}


def test_stopped_robot_drops_its_load_where_it_stands_and_leaves_the_team(scenario):
    world = make_world(scenario, [[-7.6, -8.0]])
    assert world.request_grip(P2, [1]) is None
    world.step(2.0)
    drive(world, P2, 0.4, 0.0, 2.0)
    event = world.stop_robot(P2, "test")
    assert event.entity_ids == (1,)
    assert entity(world, 1).state == SINGLE and entity(world, 1).x == pytest.approx(-7.2, abs=1e-6)
    assert P2 not in world.active_robot_ids()
    world.set_command(P2, 0.5, 0.0)
    world.step(1.0)
    assert world.robot_pose(P2)[0] == pytest.approx(-7.2, abs=1e-6)
    world.reset(np.array([[5.0, 5.0]]), start_poses(scenario))
    assert P2 in world.active_robot_ids()


def test_walls_and_other_robots_are_solid(scenario):
    poses = [[-8.0 + 2 * k, -8.0, 0.0] for k in range(5)]
    poses[0] = [9.0, 0.0, 0.0]
    poses[1] = [0.0, 0.0, 0.0]
    poses[2] = [3.0, 0.0, math.pi]
    world = make_world(scenario, [[5.0, 5.0]], poses)
    world.set_command(1, 0.5, 0.0)
    world.set_command(2, 0.5, 0.0)
    world.set_command(3, 0.5, 0.0)
    world.step(10.0)
    assert world.robot_pose(1)[0] <= 10.0 - 0.25 + 0.06
    (x2, y2, _), (x3, y3, _) = world.robot_pose(2), world.robot_pose(3)
    assert math.hypot(x3 - x2, y3 - y2) >= 0.5 - 0.05


def test_same_inputs_same_trajectory(scenario):
    def run():
        world = make_world(scenario, [[1.0, 3.0], [2.0, 2.0]], start_poses(scenario))
        trace = []
        for k in range(200):
            for rid in world.active_robot_ids():
                world.set_command(rid, 0.6 * math.sin(0.1 * k + rid), math.cos(0.05 * k * rid))
            world.step(0.25)
            trace.append([world.robot_pose(rid) for rid in world.active_robot_ids()])
        return np.array(trace)
    assert np.array_equal(run(), run())


def test_start_poses_inside_home_disc_without_overlap(scenario):
    poses = start_poses(scenario)
    assert np.allclose(np.hypot(poses[:, 0], poses[:, 1]), scenario.field.home_radius)
    gaps = [math.dist(poses[i, :2], poses[j, :2]) for i in range(5) for j in range(i + 1, 5)]
    assert min(gaps) > 2 * 0.25


def test_push_end_while_taking_hold_cancels_the_push(scenario):
    poses = [[-8.0 + 2 * k, -8.0, 0.0] for k in range(5)]
    poses[S_P1 - 1] = [0.0, 5.0, 0.0]
    world = make_world(scenario, [[0.45, 5.0], [2.0, 5.0], [0.0, 5.4]], poses)
    assert world.request_push_start(S_P1, 1) is None
    world.step(0.5)
    assert world.request_push_end(S_P1) is None
    world.step(2.0)
    assert world.pushing(S_P1) == 0 and not world.is_busy(S_P1)
    assert world.request_grip(S_P1, [3]) is None          # free to do something else


def _settled(motion, after, radii, margin):
    """core.robot_motion.settle_robots on robots at ``after`` (m x 2), far from the walls: xs, ys, moved, distance."""
    m = len(radii)
    first, second = np.triu_indices(m, 1)
    reach_squared = (radii[first] + radii[second] + physics_world.SEPARATION_MARGIN) ** 2
    before = np.zeros(robot_motion.STATE_WIDTH * m)
    xs, ys, moved, distance = np.zeros(m), np.zeros(m), np.zeros(m, dtype=bool), np.zeros(m)
    motion.settle_robots(after.ravel().copy(), before, np.arange(m), radii, np.full(m, 50.0), np.full(m, 50.0), first,
                         second, reach_squared, margin, distance, xs, ys, moved, robot_motion.SQUARE)
    return xs, ys, moved, distance


@pytest.mark.parametrize("crowded", [False, True])
def test_overlap_pass_over_near_pairs_equals_the_pass_over_every_pair(crowded):
    """A large team's overlap pass takes only the near pairs (and every pair again once a robot moved far):
    the positions are those of the pass over every pair, to the bit, in both twins of the kernel. Rows of
    robots 0.49 m apart (the P2s overlap by 1 cm) take the near pairs only; a crowd at random takes every
    pair again."""
    from social_foraging.scenario_file import load_scenario
    team = load_scenario(Path(__file__).resolve().parents[2] / "config" / "scenarios" / "team_50.yaml")
    m = team.n_robots
    radii = np.array([team.robot_types[robot.type].radius for robot in team.robots])
    rows = np.array([[0.49 * (k % 10), 2.0 * (k // 10)] for k in range(m)]) + 0.01 * np.arange(m)[:, None] ** 0.5
    xy = np.random.default_rng(3).uniform(-1.5, 1.5, (m, 2)) if crowded else rows
    first, second = np.triu_indices(m, 1)
    gaps = np.hypot(*(xy[second] - xy[first]).T) - radii[first] - radii[second]
    near = gaps < physics_world.SEPARATION_MARGIN
    assert near.any() and not near.all()
    xs, ys = xy[:, 0].copy(), xy[:, 1].copy()
    assert robot_motion.separate_pairs(xs, ys, radii, np.zeros(m, dtype=bool), first, second, near,
                                       physics_world.SEPARATION_MARGIN / 4.0, robot_motion.SQUARE) is not crowded
    every_pair = _settled(kernels.plain(), xy, radii, 0.0)
    assert not np.array_equal(every_pair[0], xy[:, 0])        # the pass moved robots
    for motion in (kernels.plain(), kernels.fast()):
        for margin in (0.0, physics_world.SEPARATION_MARGIN):
            for ours, theirs in zip(_settled(motion, xy, radii, margin), every_pair):
                assert ours.tobytes() == theirs.tobytes()


def test_the_motion_kernels_square_as_python_does():
    """A distance is the square root of a sum of Python's squares ``d ** 2``, which call libm's pow and for
    some d differ from d * d in the last bit; both twins of the kernel give Python's value to the bit."""
    pairs = np.random.default_rng(0).uniform(0.0, 1.0, (100_000, 2)).tolist()
    dx, dy = next((dx, dy) for dx, dy in pairs if math.sqrt(dx ** 2 + dy ** 2) != math.sqrt(dx * dx + dy * dy))
    for motion in (kernels.plain(), kernels.fast()):
        *_, distance = _settled(motion, np.array([[dx, dy]]), np.array([0.2]), 0.0)
        assert distance[0] == math.sqrt(dx ** 2 + dy ** 2)


def test_the_velocity_kernel_drives_the_robots_and_leaves_every_other_body_as_it_was():
    # Rows: two robots (batch rows 2 and 0) and an entity (row 1), as pymunk.batch lists a space's bodies.
    state = np.array([0.0, 0.0, 0.5, 9.0, 9.0, 9.0,      # robot 1, heading 0.5 rad, busy
                      1.0, 1.0, 0.0, 0.25, -0.5, 0.75,   # an entity, with whatever velocity it had
                      2.0, 2.0, -1.0, 0.0, 0.0, 0.0])    # robot 0, heading -1 rad
    for motion in (kernels.plain(), kernels.fast()):
        out = np.full(9, np.nan)
        motion.robot_velocities(state, np.array([2, 0]), np.array([0.4, 0.3]), np.array([0.2, -0.1]),
                                np.array([False, True]), out)
        assert out.tolist() == [0.0, 0.0, 0.0, 0.25, -0.5, 0.75, 0.4 * math.cos(-1.0), 0.4 * math.sin(-1.0), 0.2]


# In a process of its own: numba loads a kernel's code on its first call with each argument type, once.
LOADS_ONCE = r"""
import sys
from social_foraging.core import kernels
from social_foraging.core.scenario import experiment_placement
from social_foraging.scenario_file import load_scenario
from social_foraging.world.physics_world import load_kernels, start_poses, world_from_scenario
scenario = load_scenario(sys.argv[1])
fast = kernels.fast()
def loaded():
    return {name: list(getattr(fast, name).signatures) for name in ("robot_velocities", "settle_robots")}
assert not any(loaded().values())
load_kernels(scenario, 0.05)
after_load = loaded()
assert all(after_load.values()), after_load
world = world_from_scenario(scenario, 0.05)
world.reset(experiment_placement(scenario, 0), start_poses(scenario))
for robot in scenario.robots:
    world.set_command(robot.id, 0.5, 0.3)
world.step(5.0)
assert loaded() == after_load, (after_load, loaded())
"""


@pytest.mark.parametrize("name", ["scenario_2", "team_20"])
def test_loading_the_kernels_leaves_nothing_for_the_first_step_to_load(name):
    """world_sim loads the substep's kernels as it starts (load_kernels): a real step afterwards, with or
    without the near-pair filter, finds every kernel's code for its argument types already loaded."""
    path = SCENARIO_2.with_name(f"{name}.yaml")
    done = subprocess.run([sys.executable, "-c", LOADS_ONCE, str(path)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
