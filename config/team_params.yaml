# Parameters of the whole team of scenario 2 in one file, the shape run_team.py writes for every run
# (results/team_runs/<run>/team_params.yaml, derived from the scenario file): what every robot shares
# under /**, each robot's own values under /robot_<id>/robot, world_sim's under /world_sim.
# Start one node alone with it, for example:
#
#   ros2 run social_foraging robot --ros-args -r __ns:=/robot_1 --params-file config/team_params.yaml
#   python -m social_foraging.nodes.world_sim --ros-args --params-file config/team_params.yaml
#
# It is what `social-foraging team --params-only --no-record --run-dir DIR` writes for scenario 2, with
# the scenario's path relative to the repository root (the working directory) and the files of a run
# left out: policy_file '' (fresh tables) and no summaries.
# type, rank, affiliation and scenario_hash (of the scenario's content, core.scenario.scenario_hash) must
# agree with the scenario file (a node refuses to start otherwise).
# Parameter meanings: docs/architecture.md.
/**:
  ros__parameters:
    scenario_file: config/scenarios/scenario_2.yaml
    alpha: 0.99
    gamma: 0.9
    temperature_initial: 5.0
    temperature_final: 0.05
    temperature_decay_trials: 2000
    policy_file: ''
    scenario_hash: 6c75f82e4eb36a47548cfc4df27ff05099608d17d084823c7e9a4339c909fa09
    force_policy: false
    learn: false
    save_policy_file: ''
    condition: social
    seed: 0
    lockstep: true
    control_period: 0.25
    executor: events
    pose_source: team_poses
    world_silence_timeout: 60.0
/robot_1/robot:
  ros__parameters:
    robot_id: 1
    type: P2
    rank: 1
    affiliation: blue
    summary_file: ''
/robot_2/robot:
  ros__parameters:
    robot_id: 2
    type: P2
    rank: 3
    affiliation: red
    summary_file: ''
/robot_3/robot:
  ros__parameters:
    robot_id: 3
    type: P2
    rank: 5
    affiliation: blue
    summary_file: ''
/robot_4/robot:
  ros__parameters:
    robot_id: 4
    type: S_P1
    rank: 2
    affiliation: blue
    summary_file: ''
/robot_5/robot:
  ros__parameters:
    robot_id: 5
    type: S_P1
    rank: 4
    affiliation: red
    summary_file: ''
/world_sim:
  ros__parameters:
    scenario_file: config/scenarios/scenario_2.yaml
    seed: 0
    trials: 3
    lockstep: true
    real_time_factor: 20.0
    control_period: 0.25
    physics_dt: 0.05
    executor: events
    step_timeout: 5.0
    trial_timeout: 3600.0
    summary_file: ''
    recorder_topics: ''
