"""Suite-wide settings: the world checks its physical invariants every tick in every test.

Set in the environment (not per test) so that the processes the ROS tests start, world_sim among
them, inherit the checking mode too.
"""

from __future__ import annotations

import os
import pathlib
import sys

from social_foraging.world.invariants import CHECK_ENV

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))   # ros_domains, shared by every directory

os.environ[CHECK_ENV] = "1"
