"""The kernel registry: compiled twins of plain functions, and a cache stamp over every kernel file."""

from pathlib import Path

import numpy as np

from social_foraging.core import _dual, kernels


def test_every_kernel_has_a_compiled_twin_and_a_plain_original():
    fast = kernels.fast()
    for name, plain in kernels.PLAIN_FUNCTIONS.items():
        assert getattr(kernels.plain(), name) is plain
        assert hasattr(getattr(fast, name), "py_func"), name
        assert not hasattr(plain, "py_func"), name


def test_cache_stamp_covers_every_kernel_module():
    kernels.fast()
    files = {Path(p).name for p in _dual._KERNEL_FILES}
    assert {"role_learner.py", "path_learner.py", "abstract_sim.py", "actions.py", "intent_estimate.py",
            "matrix_games.py", "abstract_state.py"} <= files
    assert isinstance(_dual.kernel_source_stamp(), bytes)


def test_compiled_kernel_calls_compiled_kernels():
    # The compiled run_events resolves boltzmann_choice etc. to dispatchers, the plain one to functions.
    fast_globals = kernels.fast().run_events.py_func.__globals__
    assert hasattr(fast_globals["boltzmann_choice"], "py_func")
    assert not hasattr(kernels.plain().run_events.__globals__["boltzmann_choice"], "py_func")
    assert kernels.fast().masked_max(np.array([1.0, 5.0]), np.array([True, False])) == 1.0
