"""One error type for bad user input, and the command-line guard that reports it.

Bad input (a scenario, parameter or policy file, a bag, a command-line value) is reported as one
line naming the file and the field, with exit code 2, never a traceback.
"""

from __future__ import annotations

import os
import sys
from typing import Callable, NoReturn

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130      # stopped by Ctrl-C (128 + SIGINT), as shells report it
EXIT_CRASH = 70             # a node ended by an unexpected exception (sysexits EX_SOFTWARE); the team run names it


class InputError(Exception):
    """A user-supplied file or value is missing, malformed or inconsistent."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}" if field else f"{self.source}: {problem}")

    def __reduce__(self):
        # Survives pickling, so an error raised in a worker process reaches the parent intact.
        return (InputError, (self.source, self.field, self.problem))


def fail(message: str) -> NoReturn:
    """Print one line to stderr and exit with the bad-input code."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_INPUT)


def run_cli(main: Callable[[], int | None] | str, bound_stop: bool = False,
            plain_refcounts: bool = False) -> NoReturn:
    """Run a script's ``main``; report an InputError as one line with exit code 2, and a Ctrl-C
    that reaches it (during start-up, say) as exit code 130 without a traceback.

    ``main`` may be named as ``"module:function"``, imported here, so that a Ctrl-C while the
    command's libraries load is a clean stop too. For a command that owns its process:
    ``bound_stop``, it ends within 5 s of Ctrl-C or SIGTERM, whatever it is doing
    (``shutdown.watch_for_stop``); ``plain_refcounts``, numba's runtime is built with plain reference
    counts before anything compiles, once numba is imported (``core.refcounts``).
    """
    try:
        if bound_stop:
            from social_foraging.shutdown import watch_for_stop
            watch_for_stop()
        if plain_refcounts:
            from social_foraging.core.refcounts import use_plain_refcounts_once_numba_loads
            use_plain_refcounts_once_numba_loads()
        if isinstance(main, str):
            import importlib
            module, function = main.split(":")
            main = getattr(importlib.import_module(module), function)
        code = main()
    except InputError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        raise SystemExit(EXIT_INTERRUPTED) from None
    except BrokenPipeError:
        # The reader of our output went away (``| head``): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        raise SystemExit(0) from None
    raise SystemExit(0 if code is None else code)
