# Parameters of one robot node (here robot 1 of scenario 2), the shape run_team.py writes for every
# robot from the scenario file (results/team_runs/<run>/robot_<id>.yaml). To start a node alone:
#
#   python -m social_foraging.nodes.robot --ros-args -r __ns:=/robot_1 --params-file config/robot_params.yaml
#
# type, rank and affiliation must agree with the scenario file (the node refuses to start otherwise);
# relative paths are relative to the working directory.
/**:
  ros__parameters:
    use_sim_time: true
    robot_id: 1                      # id in the scenario (1..m); namespace /robot_<id>
    scenario_file: config/scenarios/scenario_2.yaml
    type: P2                         # P2 or S_P1, as in the scenario
    rank: 1                          # task-force rank (1 = highest) from the scenario's social structure
    affiliation: blue                # coalition label, as in the scenario
    alpha: 0.99                      # learning rate (Table I)
    gamma: 0.9                       # discount factor (Table I)
    temperature_initial: 5.0         # Boltzmann temperature schedule over trials
    temperature_final: 0.05
    temperature_decay_trials: 2000
    policy_file: results/policies/scenario_2_seed0_social_10000.npz   # '' = fresh tables
    learn: false                     # keep learning online
    save_policy_file: ''             # where to save this robot's tables when learning ('' = do not)
    condition: social                # social or non_social
    seed: 0                          # the robot's generator is seeded (seed, robot_id)
    lockstep: true                   # wait for every pose of a tick before computing it
    control_period: 0.25             # sim s per tick, as world_sim's
    summary_file: ''                 # JSON of per-trial tallies ('' = none)
