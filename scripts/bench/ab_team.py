#!/usr/bin/env python3
"""Benchmark: two commits of the team side by side, alternating, in one run (not a timed test).

    python scripts/bench/ab_team.py --a COMMIT [--b COMMIT] [--rounds 3] -- BENCH_TEAM_ARGS...

e.g. ``--a HEAD~1 -- --scenario config/scenarios/team_50.yaml --ticks 240 --trials 1``. Each commit's
``src/`` is checked out into a temporary directory (``git worktree``, detached; ``--b`` defaults to the working
tree as it is) and put first on ``PYTHONPATH``, so its package is the one every node of the team imports; each
round runs ``scripts/bench/bench_team.py`` (of the working tree) once with A, then once with B. It prints every
run's real-time factor and the team's CPU seconds while the world stepped (the steadier figure on a shared
machine), then their means and ``B/A: rtf <x> cpu <y>``.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_in_process import byte_compile   # this folder is first on sys.path for a script
from social_foraging.errors import InputError, run_cli

ROOT = Path(__file__).resolve().parents[2]
BENCH = Path(__file__).with_name("bench_team.py")
FIGURES = {"rtf": r"real-time factor: ([\d.]+)", "cpu": r"while the world stepped: ([\d.]+)"}


def _checkout(commit: str, into: Path) -> Path:
    """The ``src`` directory of ``commit`` checked out (detached) under ``into``."""
    found = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", f"{commit}^{{commit}}"],
                           capture_output=True, text=True, check=False)
    if found.returncode != 0:
        raise InputError("command line", "--a/--b", f"not a commit: {commit}")
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(into), found.stdout.strip()],
                   check=True)
    byte_compile(into / "src")     # as the working tree is: a bare tree moves start-up and short runs' speed
    return into / "src"


def _run(src: Path, bench_args: list[str]) -> dict[str, float]:
    """One bench_team run with ``src`` first on PYTHONPATH: its real-time factor and stepping CPU s."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    out = subprocess.run([sys.executable, str(BENCH), *bench_args], capture_output=True, text=True, env=env,
                         check=False)
    figures = {name: re.search(pattern, out.stdout) for name, pattern in FIGURES.items()}
    if out.returncode != 0 or not all(figures.values()):
        raise SystemExit(f"ab_team: a run failed ({src}): {(out.stdout + out.stderr).strip()[-800:]}")
    return {name: float(found.group(1)) for name, found in figures.items()}


def main() -> int:
    """Alternate the two commits' runs and print both figures per run and the ratio of their means."""
    argv = sys.argv[1:]
    own, bench_args = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--a", required=True, help="the commit before (e.g. HEAD~1)")
    parser.add_argument("--b", help="the commit of the change (default: the working tree)")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(own)
    if args.rounds < 1:
        raise InputError("command line", "--rounds", f"must be >= 1, got {args.rounds}")
    with tempfile.TemporaryDirectory(prefix="ab_team_") as scratch:
        trees = []
        try:
            sources = {"A": _checkout(args.a, Path(scratch) / "a")}
            trees.append(Path(scratch) / "a")
            if args.b:
                sources["B"] = _checkout(args.b, Path(scratch) / "b")
                trees.append(Path(scratch) / "b")
            else:
                sources["B"] = ROOT / "src"
            results: dict[str, list[dict[str, float]]] = {"A": [], "B": []}
            for round_index in range(1, args.rounds + 1):
                for label, src in sources.items():
                    results[label].append(_run(src, bench_args))
                print(f"round {round_index}: " + ", ".join(
                    f"{label} {results[label][-1]['rtf']:.1f}x ({results[label][-1]['cpu']:.1f} CPU s)"
                    for label in sources), flush=True)
        finally:
            for tree in trees:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    means = {label: {name: statistics.mean(r[name] for r in runs) for name in FIGURES}
             for label, runs in results.items()}
    for label in ("A", "B"):
        print(f"{label} ({args.a if label == 'A' else args.b or 'working tree'}): mean {means[label]['rtf']:.1f}x, "
              f"{means[label]['cpu']:.1f} CPU s while the world stepped")
    print(f"B/A: rtf {means['B']['rtf'] / means['A']['rtf']:.2f} cpu {means['B']['cpu'] / means['A']['cpu']:.2f}")
    return 0


if __name__ == "__main__":
    run_cli(main)
