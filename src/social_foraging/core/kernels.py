"""Registry of the core's kernels: ``plain()`` (pure Python) and ``fast()`` (numba-compiled twins).

Every rule is written once, in its module (role_learner, path_learner, decision, intent_estimate,
actions, observation, abstract_sim, robot_motion); this module only collects them, and no kernel module
imports it (the Python-side objects over the compiled kernels are in ``learners``, above it). The first
``fast()`` call builds the dispatchers; numba compiles each on first use (cached on disk, ``cache=True``,
one cache per refcount style: ``refcounts``).
"""

from __future__ import annotations

from types import SimpleNamespace

from social_foraging.core import (abstract_sim, abstract_state, actions, decision, intent_estimate, observation,
                                  path_learner, q_table, robot_motion, role_learner)
from social_foraging.core._dual import compile_kernels

_MODULES = (q_table, role_learner, path_learner, decision, intent_estimate, actions, observation, abstract_sim,
            robot_motion)
PLAIN_FUNCTIONS = {name: getattr(module, name) for module in _MODULES for name in module.KERNELS}
PLAIN_FUNCTIONS["encode_state"] = abstract_state.encode_state
INLINE = frozenset(name for module in _MODULES for name in getattr(module, "INLINE", ()))

_fast: SimpleNamespace | None = None
_plain = SimpleNamespace(**PLAIN_FUNCTIONS)


def plain() -> SimpleNamespace:
    """The kernels as plain Python functions."""
    return _plain


def fast() -> SimpleNamespace:
    """The numba-compiled kernels (same source, same random draws)."""
    global _fast
    if _fast is None:
        _fast = SimpleNamespace(**compile_kernels(PLAIN_FUNCTIONS, INLINE))
    return _fast
