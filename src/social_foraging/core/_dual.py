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
from numba.core.runtime import nrt, nrtdynmod

_KERNEL_FILES: set[str] = set()

# numba updates reference counts atomically (for code that runs without the GIL), and those locked
# updates were half of the trainer's time on the paper's scenarios (measured with gdb on NRT_incref).
# No kernel here releases the GIL (``njit`` without nogil or parallel; a test checks it), so numba code
# never runs in two threads of a process at once and plain updates are safe. numba's own switch for
# this (``nrtdynmod._disable_atomicity``, "to measure the overhead") returns the old count, so a
# decrement to zero never frees; the generator below returns the new one, as the atomic version does.
# It must be in place before numba's runtime compiles these functions: on the process's first compile.


def _plain_inc_dec(module, op, ordering):
    """numba's ``nrt_atomic_add`` / ``nrt_atomic_sub`` (the new count), as a plain load, op and store."""
    del ordering
    ir = nrtdynmod.ir     # llvmlite's IR builder, as numba's runtime module uses it
    word = nrtdynmod._word_type
    function = ir.Function(module, ir.FunctionType(word, [word.as_pointer()]), name=f"nrt_atomic_{op}")
    [ptr] = function.args
    builder = ir.IRBuilder(function.append_basic_block())
    new = getattr(builder, op)(builder.load(ptr), ir.Constant(word, 1))
    builder.store(new, ptr)
    builder.ret(new)
    return function


NON_ATOMIC_REFCOUNTS = not nrt.rtsys._init
if NON_ATOMIC_REFCOUNTS:
    nrtdynmod._define_atomic_inc_dec = _plain_inc_dec


def kernel_source_stamp() -> bytes:
    """Hash of every kernel source file: a compiled kernel inlines kernels from other files."""
    digest = hashlib.sha256()
    for path in sorted(_KERNEL_FILES):
        with open(path, "rb") as handle:
            digest.update(path.encode() + b"\0" + handle.read())
    return digest.digest()


class _KernelStampMixin:
    """Cache stamp over all kernel files, so a change in any of them invalidates every cached kernel.

    numba's own stamp covers only the file defining the function.
    """

    def get_source_stamp(self):
        return kernel_source_stamp()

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


def compile_kernels(functions: dict[str, Callable], inline: frozenset[str] = frozenset()) -> dict[str, Callable]:
    """Return {name: compiled dispatcher} for the plain ``functions`` (a closed set of kernels).

    The kernels named in ``inline`` are also inlined into their compiled callers at numba's IR level
    (``inline="always"``); called from Python they are compiled as usual.
    """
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
    compiled = {name: njit(cache=True, inline="always" if name in inline else "never")(copy)
                for name, copy in copies.items()}
    for table in global_dicts.values():
        for key, value in list(table.items()):
            if id(value) in plain_by_id:
                table[key] = compiled[plain_by_id[id(value)]]
    return compiled
