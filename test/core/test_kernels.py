"""The kernel registry: compiled twins of plain functions, and a cache stamp over every kernel file."""

import ast
import inspect
from pathlib import Path

import numpy as np

from social_foraging.core import _dual, kernels, refcounts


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
            "abstract_state.py", "q_table.py", "decision.py"} <= files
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


def test_the_numba_cache_stamp_adds_the_refcount_style_to_the_source_stamp():
    kernels.fast()
    kernel = kernels.plain().masked_max
    locator = _dual._InTreeKernelLocator.from_function(kernel, inspect.getfile(kernel))
    assert locator.get_source_stamp() == (_dual.kernel_source_stamp(), refcounts.refcount_style())
    assert Path(locator.get_cache_path()).name == f"{refcounts.refcount_style()}_refcounts"


def test_no_kernel_module_imports_the_registry_or_anything_above_it():
    # The kernel modules sit below kernels.py, which sits below learners.py: no import climbs back up,
    # not even one inside a function.
    above = {"social_foraging.core.kernels", "social_foraging.core.learners", "social_foraging.core.trainer",
             "social_foraging.core.policy_table"}
    kernel_modules = {inspect.getmodule(f) for f in kernels.PLAIN_FUNCTIONS.values()}
    assert len(kernel_modules) >= 8
    for module in kernel_modules:
        for node in ast.walk(ast.parse(inspect.getsource(module))):
            if isinstance(node, ast.ImportFrom):
                names = {node.module} | {f"{node.module}.{alias.name}" for alias in node.names}
            elif isinstance(node, ast.Import):
                names = {alias.name for alias in node.names}
            else:
                continue
            assert not names & above, (module.__name__, names & above)
