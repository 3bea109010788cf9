"""Suite-wide settings: the world checks its physical invariants every tick in every test.

Set in the environment (not per test) so that the processes the ROS tests start, world_sim among
them, inherit the checking mode too.
"""

from __future__ import annotations

import os
import pathlib
import signal
import sys

from social_foraging.core.refcounts import use_plain_refcounts
from social_foraging.world.invariants import CHECK_ENV

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))   # ros_domains, shared by every directory

os.environ[CHECK_ENV] = "1"

# A shell without job control starts a background command (`make test &`, a CI runner's job) with SIGINT
# ignored, and every process it starts inherits that: the tests that press Ctrl-C on a command would find
# it deaf, as Python keeps an inherited SIG_IGN. The suite takes Ctrl-C back, for itself and its children.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# The suite's own process makes the choice the commands make for theirs, before anything compiles, so
# it shares the plain-refcount kernel cache with the team's processes and the study's workers: a fresh
# clone compiles the kernels once, not once per style. (The refcount tests run their own processes.)
use_plain_refcounts()


def pytest_configure(config):
    """Hand the test files to the xdist workers in collection order.

    pytest-xdist's default hands out the files with the most tests first, so the long files of one or two
    tests (the wheel install, the leftovers of a SIGKILLed run) came last, one worker running them while
    the other idled; in collection order they spread over the run.
    """
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_sessionstart(session):
    """On a fresh clone the numba cache is empty, and both xdist workers' first tests compiled the trainer's
    kernel at the same time (about 40 s each). Each worker compiles a different one first instead: gw0 the
    trainer's (``run_trials``), gw1 the environments' (``run_events_external``); later each loads the other's from
    the cache (a warm cache only loads them). Without xdist nothing is done here."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker not in ("gw0", "gw1"):
        return
    import numpy as np

    if worker == "gw0":
        from social_foraging.core.scenario import experiment_placement
        from social_foraging.core.trainer import Condition, run_experiment
        from social_foraging.resources import shipped_scenario
        from social_foraging.scenario_file import load_scenario
        scenario = load_scenario(shipped_scenario("scenario_2"))
        placement = experiment_placement(scenario, 0)
        run_experiment(scenario, Condition.social_default(), placement, 1, np.random.default_rng(0))
        return
    from social_foraging.envs import foraging_v0
    env = foraging_v0.parallel_env(seed=0)
    observations, _ = env.reset()
    env.step({agent: int(np.flatnonzero(observations[agent]["action_mask"])[0]) for agent in env.agents})
