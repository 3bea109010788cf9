# Scenario 1 of the paper (Sec. IV): two heterogeneous robots (one S_P1, one P2)
# clear 20 randomly placed entities. All units SI (m, s, m/s); positions in the `map` frame.
schema_version: 1
name: scenario_1
description: one S_P1 and one P2 robot, 20 entities
field:
  width: 20.0
  height: 20.0
  home: {x: 0.0, y: 0.0, radius: 1.5}
entities:
  count: 20
  radius: 0.1
  min_spacing: 0.8
  cluster_distance: 0.3
robot_types:
  P2:
    capacity: 2
    can_sweep: false
    radius: 0.25
    speed: 0.5
    carry_speed: 0.4
    grip_time: 2.0
    release_time: 1.0
  S_P1:
    capacity: 1
    can_sweep: true
    radius: 0.2
    speed: 0.6
    carry_speed: 0.5
    sweep_speed: 0.4
    grip_time: 1.5
    release_time: 1.0
robots:
  - {id: 1, type: P2,   affiliation: blue, physical_rank: {mobility: 2, sensing: 1, capacity: 1}}
  - {id: 2, type: S_P1, affiliation: blue, physical_rank: {mobility: 1, sensing: 2, capacity: 2}}
social:
  features: [mobility, sensing, capacity]
  role_weights:
    picker:  {mobility: 0.3, sensing: 0.2, capacity: 0.5}
    sweeper: {mobility: 0.7, sensing: 0.3, capacity: 0.0}
  affiliation:
    - [1, 1]
    - [1, 1]
  kinship:
    - [1.0, 0.5]
    - [0.5, 1.0]
  leader_reward_weight: 0.2  # follower reward -duration * (1 - weight * kinship) near its leader
  leader_radius: 3.0         # m, target within this distance of the group leader
learning:
  alpha: 0.99
  gamma: 0.9
  temporal_weight: 1.0e-6
  temperature: {initial: 5.0, final: 0.05, decay_trials: 2000}
  exploration: {initial: 0.2, final: 0.01, decay_trials: 2000}   # path-level epsilon-greedy schedule
