"""The team run: the decentralized team on ROS 2, as ``scripts/run_team.py`` and ``social-foraging team`` start it.

- ``options``: what a run does, and the command line that fills it;
- ``plan``: every input checked, the policy, the one parameter file of the team;
- ``policy``: the policy given, cached, or trained now with the fast trainer;
- ``processes``: the domain claim, the children's process group and reaper, their environment;
- ``placement``: which robots share a process, and on which host each process runs;
- ``hosts``: simulated hosts (network namespaces) for runs across a network;
- ``run``: the run itself, from spawning the processes to collecting their summaries;
- ``report``: what the run measured, crash diagnosis, the per-trial table;
- ``in_process``: the same team stepped in one process, without ROS (it predicts a lockstep run exactly);
- ``soak``: the in-process team over many seeds and trials, the physical invariants checked every tick;
- ``physical_gap``: where the in-process team's time goes, against the abstract simulator's prediction.
"""
