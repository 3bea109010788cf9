"""Write each kernel once as plain Python; build its numba-compiled twin.

``compile_kernels(functions)`` takes plain functions (which call each other through their module
globals) and returns numba ``njit(cache=True)`` dispatchers whose globals point at the compiled
twins, so a compiled kernel calls compiled kernels while the original functions stay plain Python
calling plain Python. Both twins run the same source and draw from the same
``np.random.Generator`` stream (numba shares the generator's state), so they agree draw by draw.
"""

from __future__ import annotations

import hashlib
import os
import types
from typing import Callable

from numba import njit
from numba.core import caching

from social_foraging.core.refcounts import refcount_style

_KERNEL_FILES: set[str] = set()


def kernel_source_stamp() -> bytes:
    """Hash of every kernel source file: a compiled kernel inlines kernels from other files."""
    digest = hashlib.sha256()
    for path in sorted(_KERNEL_FILES):
        with open(path, "rb") as handle:
            digest.update(os.path.basename(path).encode() + b"\0" + handle.read())   # a moved checkout keeps its cache
    return digest.digest()


class _KernelStampMixin:
    """Cache stamp over all kernel files and the runtime's refcount style, one cache directory per style.

    numba's own stamp covers only the file defining the function; a change in any kernel file
    invalidates every cached kernel. Compiled code carries the runtime's refcount updates, so a cache
    written under one style is never loaded under the other, and the two never overwrite each other.
    """

    def get_source_stamp(self):
        return kernel_source_stamp(), refcount_style()

    def get_cache_path(self):
        return os.path.join(super().get_cache_path(), f"{refcount_style()}_refcounts")

    @classmethod
    def from_function(cls, py_func, py_file):
        if os.path.abspath(py_file) not in _KERNEL_FILES:
            return None
        return super().from_function(py_func, py_file)


class _UserDirKernelLocator(_KernelStampMixin, caching.UserProvidedCacheLocator):
    """NUMBA_CACHE_DIR set: numba's location, the all-kernels stamp."""


class _InTreeKernelLocator(_KernelStampMixin, caching.InTreeCacheLocator):
    """Default: ``__pycache__`` next to the source, the all-kernels stamp."""


def _install_locators() -> None:
    locators = caching.CacheImpl._locator_classes
    for ours in (_InTreeKernelLocator, _UserDirKernelLocator):
        if ours not in locators:
            locators.insert(0, ours)


def compile_kernels(functions: dict[str, Callable], inline: frozenset[str] = frozenset(),
                    cache: bool = True) -> dict[str, Callable]:
    """Return {name: compiled dispatcher} for the plain ``functions`` (a closed set of kernels).

    The kernels named in ``inline`` are also inlined into their compiled callers at numba's IR level
    (``inline="always"``); called from Python they are compiled as usual. ``cache``: kept on disk
    under the all-kernels stamp (a set beyond the registry's, as a test's, is compiled afresh).
    Settles numba's refcount style for the process (``refcounts``): atomic unless chosen before.
    """
    refcount_style()
    if cache:
        _KERNEL_FILES.update(os.path.abspath(f.__code__.co_filename) for f in functions.values())
        _install_locators()
    plain_by_id = {id(f): name for name, f in functions.items()}
    copies: dict[str, types.FunctionType] = {}
    global_dicts: dict[int, dict] = {}
    for name, f in functions.items():
        module_globals = f.__globals__
        if id(module_globals) not in global_dicts:
            global_dicts[id(module_globals)] = dict(module_globals)
        copies[name] = types.FunctionType(f.__code__, global_dicts[id(module_globals)], f.__name__,
                                          f.__defaults__, f.__closure__)
        copies[name].__qualname__ = f.__qualname__
        copies[name].__module__ = f.__module__
    compiled = {name: njit(cache=cache, inline="always" if name in inline else "never")(copy)
                for name, copy in copies.items()}
    for table in global_dicts.values():
        for key, value in list(table.items()):
            if id(value) in plain_by_id:
                table[key] = compiled[plain_by_id[id(value)]]
    return compiled
