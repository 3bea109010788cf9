"""The learning core: standard library and numpy (and numba) only; no ROS, no physics engine.

Every function takes its random generator (``rng: np.random.Generator``), time step ``dt`` and
current time ``now`` as arguments; nothing here reads clocks or global random state.
"""
