"""Write each kernel once as plain Python; build its numba-compiled twin.

``compile_kernels(functions)`` takes plain functions (which call each other through their module
globals) and returns numba ``njit(cache=True)`` dispatchers whose globals point at the compiled
twins, so a compiled kernel calls compiled kernels while the original functions stay plain Python
calling plain Python. Both twins run the same source and draw from the same
``np.random.Generator`` stream (numba shares the generator's state), so they agree draw by draw.
"""

from __future__ import annotations

import types
from typing import Callable

from numba import njit


def compile_kernels(functions: dict[str, Callable]) -> dict[str, Callable]:
    """Return {name: compiled dispatcher} for the plain ``functions`` (a closed set of kernels)."""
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
    compiled = {name: njit(cache=True)(copy) for name, copy in copies.items()}
    for table in global_dicts.values():
        for key, value in list(table.items()):
            if id(value) in plain_by_id:
                table[key] = compiled[plain_by_id[id(value)]]
    return compiled
