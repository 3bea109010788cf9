"""A memo of a function's last call, for what every agent or robot node of a process derives alike.

The agents of one process receive the same objects each tick (the decoded tick, its pose dict, the entity list
a node keeps), and objects that are never changed once made: what is derived from one is made once, for the
first agent to ask, and the others get the same result.
"""

from __future__ import annotations

import functools
from typing import Callable, TypeVar

R = TypeVar("R")


def last_call(function: Callable[..., R]) -> Callable[..., R]:
    """``function`` remembering its last call: called again with the same first argument (the same object,
    ``is``) and equal other arguments, it returns the same result without running. The first argument must
    never be changed once made."""
    last: list = [None]            # (first argument, the others, result)

    @functools.wraps(function)
    def remembered(first, *rest):
        entry = last[0]
        if entry is not None and entry[0] is first and entry[1] == rest:
            return entry[2]
        result = function(first, *rest)
        last[0] = (first, rest, result)
        return result

    return remembered
