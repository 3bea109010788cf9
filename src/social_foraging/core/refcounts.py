"""numba's reference counts in this process: atomic (numba's default) or plain, chosen once, before compiling.

numba updates reference counts with locked instructions so that compiled code running without the GIL
in several threads stays correct; those locked updates were half of the batch trainer's time on the
paper's scenarios. No kernel of this package releases the GIL (``njit`` without ``nogil`` or
``parallel``; a test checks it), so a process that runs only such numba code can update them plainly.

The style belongs to numba's runtime, of which a process has one, compiled on the process's first
compilation: it holds for *every* numba function in the process, a user's ``nogil`` or ``prange``
code included, where plain counts can corrupt memory. So nothing here chooses on import: the entry
points that own their process (the nodes, the study and its workers, the benchmarks, the commands)
call ``use_plain_refcounts()`` before they compile anything. A user of the environments who runs no
numba code of their own without the GIL may call it too, first thing::

    from social_foraging.core.refcounts import use_plain_refcounts
    use_plain_refcounts()

The choice leans on private parts of numba's runtime (``nrtdynmod._define_atomic_inc_dec``), so it is
refused, with one warning and numba's atomic counts kept, on numba or llvmlite versions it was not
tested with, when that function's signature differs, when the runtime has already been compiled, and
when the compiled runtime still holds atomic updates.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import inspect
import sys
import warnings
from importlib.metadata import version

TESTED_NUMBA = "0.68.1"
TESTED_LLVMLITE = "0.50.0"
HOOK_PARAMETERS = ("module", "op", "ordering")   # nrtdynmod._define_atomic_inc_dec's, in the tested numba
PLAIN = "plain"
ATOMIC = "atomic"

_warned = False
_style: str | None = None     # the runtime's, once compiled (it never changes after)


def use_plain_refcounts() -> bool:
    """Compile numba's runtime for this process with plain (non-atomic) reference counts.

    Call it before the process's first numba compilation, from an entry point that owns the process
    and runs no numba code without the GIL. Returns whether the runtime now uses plain counts: True
    again on a later call, False (after one ``RuntimeWarning`` per process) when the choice is
    refused and numba's atomic counts stay. numba's module is left as it was either way.
    """
    import numba
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import nrt

    with global_compiler_lock:      # no other thread compiles (and so builds the runtime) meanwhile
        reason = refusal_reason(numba.__version__, version("llvmlite"), _hook_parameters())
        if reason is None and nrt.rtsys._init:
            if refcount_style() == PLAIN:
                return True
            reason = "numba's runtime has already been compiled (the choice comes before the first compilation)"
        if reason is None:
            _compile_runtime_plain()
            if refcount_style() != PLAIN:
                reason = "numba's runtime was built with atomic updates all the same"
    if reason is None:
        return True
    _warn_once(f"plain reference counts refused, numba's atomic ones kept: {reason}")
    return False


def use_plain_refcounts_once_numba_loads() -> None:
    """Make ``use_plain_refcounts``'s choice as soon as numba is imported in this process (at once if it is).

    For a command that owns its process but may need no numba at all: the choice still comes before
    anything compiles, since nothing compiles before numba is imported, and a run that never imports numba
    never pays its start-up (about 0.6 s).
    """
    if "numba" in sys.modules:
        use_plain_refcounts()
    elif not any(isinstance(finder, _ChooseAfterNumbaImport) for finder in sys.meta_path):
        sys.meta_path.insert(0, _ChooseAfterNumbaImport())


class _ChooseAfterNumbaImport(importlib.abc.MetaPathFinder):
    """Finds numba as the other finders do, and has its module call ``use_plain_refcounts`` once executed."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)      # one import; numba's own submodules are found as usual
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        execute = spec.loader.exec_module

        def exec_then_choose(module):
            execute(module)
            use_plain_refcounts()

        spec.loader.exec_module = exec_then_choose     # this spec's own loader object, made for this import
        return spec


def refusal_reason(numba_version: str, llvmlite_version: str, hook_parameters: tuple[str, ...]) -> str | None:
    """Why plain counts cannot be had with these versions and this hook signature (None: they can)."""
    if (numba_version, llvmlite_version) != (TESTED_NUMBA, TESTED_LLVMLITE):
        return (f"numba {numba_version} with llvmlite {llvmlite_version} is not a tested version "
                f"(numba {TESTED_NUMBA}, llvmlite {TESTED_LLVMLITE})")
    if tuple(hook_parameters) != HOOK_PARAMETERS:
        return (f"numba's _define_atomic_inc_dec takes ({', '.join(hook_parameters)}), "
                f"not ({', '.join(HOOK_PARAMETERS)})")
    return None


def refcount_style() -> str:
    """``PLAIN`` or ``ATOMIC``: how numba's runtime in this process updates reference counts.

    Read from the runtime's LLVM IR. Compiles the runtime first if nothing has yet (numba's atomic
    counts then), which settles the style for the process.
    """
    global _style
    if _style is None:
        from numba.core.registry import cpu_target
        from numba.core.runtime import nrt
        nrt.rtsys.initialize(cpu_target.target_context)
        _style = ATOMIC if "atomicrmw" in runtime_ir() else PLAIN
    return _style


def runtime_ir() -> str:
    """The LLVM IR of numba's compiled runtime (its refcount updates, NRT_incref, NRT_decref, ...)."""
    from numba.core.runtime import nrt
    return nrt.rtsys.library.get_llvm_str()


def _hook_parameters() -> tuple[str, ...]:
    """The parameter names of numba's ``_define_atomic_inc_dec`` (none if numba has no such function)."""
    from numba.core.runtime import nrtdynmod
    hook = getattr(nrtdynmod, "_define_atomic_inc_dec", None)
    return tuple(inspect.signature(hook).parameters) if callable(hook) else ()


def _compile_runtime_plain() -> None:
    """Build numba's runtime with ``_plain_inc_dec`` in place of its atomic updates, then put numba's back."""
    from numba.core.registry import cpu_target
    from numba.core.runtime import nrt, nrtdynmod
    numba_own = nrtdynmod._define_atomic_inc_dec
    nrtdynmod._define_atomic_inc_dec = _plain_inc_dec
    try:
        nrt.rtsys.initialize(cpu_target.target_context)
    finally:
        nrtdynmod._define_atomic_inc_dec = numba_own


def _plain_inc_dec(module, op, ordering):
    """numba's ``nrt_atomic_add`` / ``nrt_atomic_sub`` as a plain load, op and store, returning the new count.

    numba's own switch (``nrtdynmod._disable_atomicity``, "to measure the overhead") returns the old
    count, so a decrement to zero would never free.
    """
    del ordering
    from numba.core.runtime import nrtdynmod
    ir = nrtdynmod.ir     # llvmlite's IR builder, as numba's runtime module uses it
    word = nrtdynmod._word_type
    function = ir.Function(module, ir.FunctionType(word, [word.as_pointer()]), name=f"nrt_atomic_{op}")
    [ptr] = function.args
    builder = ir.IRBuilder(function.append_basic_block())
    new = getattr(builder, op)(builder.load(ptr), ir.Constant(word, 1))
    builder.store(new, ptr)
    builder.ret(new)
    return function


def _warn_once(message: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        warnings.warn(message, RuntimeWarning, stacklevel=3)
