# Scenario 2 of the paper (Sec. IV): five heterogeneous robots (three P2, two S_P1)
# clear 20 randomly placed entities. All units SI (m, s, m/s); positions in the `map` frame.
schema_version: 1
name: scenario_2
description: two S_P1 and three P2 robots, 20 entities
field:
  width: 20.0            # m; x spans [-width/2, width/2]
  height: 20.0           # m; y spans [-height/2, height/2]
  home: {x: 0.0, y: 0.0, radius: 1.5}   # home disc, m
entities:
  count: 20
  radius: 0.1            # m, entity body radius
  min_spacing: 0.8       # m, minimum centre distance at placement (so no cluster at t=0)
  cluster_distance: 0.3  # m, two entities whose centres are this close form a cluster
robot_types:
  P2:
    capacity: 2          # entities carried at once (a cluster, or a single)
    can_sweep: false
    radius: 0.25         # m
    speed: 0.5           # m/s, unloaded
    carry_speed: 0.4     # m/s, loaded
    grip_time: 2.0       # s
    release_time: 1.0    # s
  S_P1:
    capacity: 1
    can_sweep: true      # may take the sweeper role
    radius: 0.2
    speed: 0.6
    carry_speed: 0.5
    sweep_speed: 0.4     # m/s while pushing a single next to another
    grip_time: 1.5
    release_time: 1.0
robots:                  # physical rank per feature: 1 = most capable
  - {id: 1, type: P2,   affiliation: blue, physical_rank: {mobility: 3, sensing: 1, capacity: 1}}
  - {id: 2, type: P2,   affiliation: red,  physical_rank: {mobility: 4, sensing: 2, capacity: 2}}
  - {id: 3, type: P2,   affiliation: blue, physical_rank: {mobility: 5, sensing: 3, capacity: 3}}
  - {id: 4, type: S_P1, affiliation: blue, physical_rank: {mobility: 1, sensing: 4, capacity: 4}}
  - {id: 5, type: S_P1, affiliation: red,  physical_rank: {mobility: 2, sensing: 5, capacity: 5}}
social:
  features: [mobility, sensing, capacity]
  # Association level: a robot's score for a role is the weighted sum of (m + 1 - rank) over features.
  role_weights:
    picker:  {mobility: 0.3, sensing: 0.2, capacity: 0.5}
    sweeper: {mobility: 0.7, sensing: 0.3, capacity: 0.0}
  # Relational matrices, rows and columns in the order of `robots`.
  affiliation:           # 1 = same first-order coalition
    - [1, 0, 1, 1, 0]
    - [0, 1, 0, 0, 1]
    - [1, 0, 1, 1, 0]
    - [1, 0, 1, 1, 0]
    - [0, 1, 0, 0, 1]
  kinship:               # symmetric, in [0, 1]
    - [1.0, 0.2, 0.5, 0.5, 0.0]
    - [0.2, 1.0, 0.2, 0.0, 0.5]
    - [0.5, 0.2, 1.0, 0.2, 0.0]
    - [0.5, 0.0, 0.2, 1.0, 0.2]
    - [0.0, 0.5, 0.0, 0.2, 1.0]
  leader_reward_weight: 0.2  # follower reward -duration * (1 - weight * kinship) near its leader
  leader_radius: 3.0         # m, target within this distance of the group leader
learning:                # paper Table I defaults
  alpha: 0.99
  gamma: 0.9
  temporal_weight: 1.0e-6   # w of eq. 8: small so w*eta never overtakes a Q difference
  temperature: {initial: 5.0, final: 0.05, decay_trials: 2000}   # Boltzmann tau schedule over trials
  exploration: {initial: 0.2, final: 0.01, decay_trials: 2000}   # path-level epsilon-greedy schedule
