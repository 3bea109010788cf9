"""Suite-wide settings: the world checks its physical invariants every tick in every test.

Set in the environment (not per test) so that the processes the ROS tests start, world_sim among
them, inherit the checking mode too.
"""

from __future__ import annotations

import os

from social_foraging.world.invariants import CHECK_ENV

os.environ[CHECK_ENV] = "1"
