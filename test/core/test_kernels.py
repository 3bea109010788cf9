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


def test_no_kernel_runs_without_the_gil_so_plain_reference_counts_are_safe():
    # _dual turns numba's atomic reference counts off; that is only safe while every kernel holds the GIL.
    fast = kernels.fast()
    for name in kernels.PLAIN_FUNCTIONS:
        options = getattr(fast, name).targetoptions
        assert not options.get("nogil") and not options.get("parallel"), name


def test_reference_counts_are_plain_in_a_fresh_process_and_results_unchanged():
    import subprocess
    import sys
    code = ("from social_foraging.core import _dual, kernels; import numpy as np; "
            "from numba.core.runtime import nrtdynmod; "
            "print(_dual.NON_ATOMIC_REFCOUNTS, nrtdynmod._define_atomic_inc_dec is _dual._plain_inc_dec, "
            "kernels.fast().masked_max(np.array([1.0, 5.0]), np.array([True, False])))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "True", "1.0"]
