"""numba's reference counts: atomic unless a process chooses plain ones before compiling; imports change nothing.

Each check runs in a fresh process (numba has one runtime per process, compiled once), with its own
NUMBA_CACHE_DIR where it compiles, so the compiled code is this run's, not a cache's.
"""

import json
import os
import subprocess
import sys

import pytest

from social_foraging.core.refcounts import HOOK_PARAMETERS, TESTED_LLVMLITE, TESTED_NUMBA, refusal_reason

PROBE = r"""
import json, sys, warnings
from numba.core.runtime import nrtdynmod
from social_foraging.core import refcounts
chosen = []
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    if sys.argv[1] == "before":
        chosen.append(refcounts.use_plain_refcounts())
    from social_foraging.core import kernels
    fast = kernels.fast()
    size = fast.table_size(fast.clone_table(fast.empty_table()))
    if sys.argv[1] == "after":
        chosen += [refcounts.use_plain_refcounts(), refcounts.use_plain_refcounts()]
stats = fast.clone_table.stats
print(json.dumps({
    "chosen": chosen, "size": int(size), "style": refcounts.refcount_style(),
    "warnings": [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)],
    "runtime_atomic": "atomicrmw" in refcounts.runtime_ir(),
    "runtime_has_updates": "@nrt_atomic_add" in refcounts.runtime_ir(),
    "kernel_atomic": ("atomicrmw" in "".join(fast.clone_table.inspect_llvm().values())
                      if sum(stats.cache_misses.values()) else None),
    "hook_module": nrtdynmod._define_atomic_inc_dec.__module__,
    "cache_hits": sum(stats.cache_hits.values()), "cache_misses": sum(stats.cache_misses.values()),
}))
"""


def probe(when: str, cache_dir) -> dict:
    """Run PROBE in a fresh process: choose plain counts ``before`` or ``after`` compiling, or ``never``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", PROBE, when], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_importing_every_module_leaves_numba_as_it_was():
    code = ("import importlib, pkgutil, social_foraging; "
            "from numba.core.runtime import nrt, nrtdynmod; "
            "names = [m.name for m in pkgutil.walk_packages(social_foraging.__path__, 'social_foraging.')]; "
            "[importlib.import_module(n) for n in names]; "
            "print(len(names), nrtdynmod._define_atomic_inc_dec.__module__, nrt.rtsys._init)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    count, hook_module, runtime_compiled = out.stdout.split()
    assert int(count) > 30
    assert hook_module == "numba.core.runtime.nrtdynmod"
    assert runtime_compiled == "False"     # nothing compiled on import either


def test_chosen_before_compiling_the_runtime_and_the_kernels_update_plainly(tmp_path):
    result = probe("before", tmp_path)
    assert result["chosen"] == [True] and result["warnings"] == []
    assert result["cache_misses"] == 1             # compiled here, so its IR is this run's
    assert result["runtime_has_updates"] and not result["runtime_atomic"]
    assert result["kernel_atomic"] is False
    assert result["style"] == "plain" and result["size"] == 0
    assert result["hook_module"] == "numba.core.runtime.nrtdynmod"


def test_without_the_choice_numba_keeps_its_atomic_updates(tmp_path):
    result = probe("never", tmp_path)
    assert result["chosen"] == [] and result["warnings"] == []
    assert result["cache_misses"] == 1
    assert result["runtime_atomic"] and result["kernel_atomic"] is True
    assert result["style"] == "atomic" and result["size"] == 0


def test_a_command_chooses_plain_counts_as_numba_first_loads_and_not_before(tmp_path):
    code = ("import json, sys, warnings\n"
            "warnings.simplefilter('error')\n"
            "from social_foraging.core import refcounts\n"
            "refcounts.use_plain_refcounts_once_numba_loads()\n"
            "before = 'numba' in sys.modules\n"
            "from numba.typed import List\n"        # numba's own code compiles first here, not the kernels
            "typed = List(); typed.append(1.0)\n"
            "print(json.dumps([before, refcounts.refcount_style(), 'atomicrmw' in refcounts.runtime_ir()]))")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == [False, "plain", False]


def test_a_choice_after_compiling_is_refused_with_one_warning(tmp_path):
    result = probe("after", tmp_path)
    assert result["chosen"] == [False, False]
    assert len(result["warnings"]) == 1 and "already been compiled" in result["warnings"][0]
    assert result["runtime_atomic"] and result["style"] == "atomic"


def test_a_cache_written_under_one_style_is_never_loaded_under_the_other(tmp_path):
    assert probe("before", tmp_path)["cache_misses"] == 1
    atomic = probe("never", tmp_path)
    assert atomic["cache_hits"] == 0 and atomic["kernel_atomic"] is True
    plain = probe("before", tmp_path)
    assert plain["cache_hits"] == 1 and plain["cache_misses"] == 0       # the atomic run did not overwrite it
    assert {p.name for p in tmp_path.rglob("*_refcounts")} == {"plain_refcounts", "atomic_refcounts"}


@pytest.mark.parametrize("versions", [("0.69.0", TESTED_LLVMLITE), (TESTED_NUMBA, "0.51.0")])
def test_untested_versions_are_refused(versions):
    reason = refusal_reason(*versions, HOOK_PARAMETERS)
    assert "not a tested version" in reason and versions[0] in reason and versions[1] in reason


def test_a_changed_hook_signature_is_refused():
    assert "takes (module, op)" in refusal_reason(TESTED_NUMBA, TESTED_LLVMLITE, ("module", "op"))
    assert refusal_reason(TESTED_NUMBA, TESTED_LLVMLITE, ()) is not None
    assert refusal_reason(TESTED_NUMBA, TESTED_LLVMLITE, HOOK_PARAMETERS) is None


def test_the_installed_numba_is_the_tested_one():
    import inspect
    from importlib.metadata import version

    import numba
    from numba.core.runtime import nrtdynmod
    assert refusal_reason(numba.__version__, version("llvmlite"),
                          tuple(inspect.signature(nrtdynmod._define_atomic_inc_dec).parameters)) is None
