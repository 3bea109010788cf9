#!/usr/bin/env python3
"""Benchmark: the in-process team's own cost per tick (world and agents, no ROS), checkout A against B.

    python scripts/bench/bench_in_process.py                      # HEAD~1 (A) against this checkout (B)
    python scripts/bench/bench_in_process.py --a main --robots 20,50 --rounds 3 --ticks 1300

A is a git revision of this repository, unpacked with ``git archive`` into a temporary directory; B is this
checkout's working tree. Each round runs, for every team size, one fresh process per checkout, alternating
(so the shared machine's drift hits both), pinned to one core, with that checkout's ``src/`` first on
PYTHONPATH (one untimed process per checkout first compiles its kernels). A process loads the scenario (team_<m>, scenario 2 for m = 5), the policy (trained or taken
from the cache once, before the rounds, by this checkout), runs a few ticks to load the compiled kernels,
then times ``--ticks`` ticks of the in-process team (``team.in_process.drive_team``) from a fresh world.

Printed per round and size: ticks per CPU second and the real-time factor by wall clock of both; then a
table of medians (min-max): ticks per CPU s, RTF, the ratio B / A of the per-round ticks per CPU s, and the
peak memory (max RSS) of each process. Last it checks that A and B ended in the same state (a digest of
every robot's pose and distance travelled, the entities and the agents' tallies, all as exact reprs):
``same results: yes`` or the sizes where they differ (exit 1).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from social_foraging.errors import InputError, run_cli

THIS_CHECKOUT = Path(__file__).resolve().parents[2]      # scripts/bench/ is two below the root

# Runs in a fresh process with a checkout's src/ first on PYTHONPATH; only APIs both checkouts share.
WORKER = r"""
import hashlib, json, resource, sys, time
import social_foraging
from social_foraging.core.scenario import experiment_placement
from social_foraging.scenario_file import load_scenario
from social_foraging.team.in_process import agents_acting_on, drive_team
from social_foraging.team.policy import load_team_policy
from social_foraging.world.sequencer import WorldSequencer
scenario_file, policy_file, seed, ticks, warm = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
scenario = load_scenario(scenario_file)
placement = experiment_placement(scenario, seed)
policy = load_team_policy(policy_file, scenario)
def team():
    return (WorldSequencer(scenario, placement, 1, 0.25, 0.05, 3600.0, check_invariants=False),
            agents_acting_on(scenario, policy, seed))
drive_team(*team(), warm)
sequencer, agents = team()
wall, cpu = time.perf_counter(), time.process_time()
done = drive_team(sequencer, agents, ticks)
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
world = sequencer.world
state = [sequencer.tick, [(rid, world.robot_pose(rid), r.distance) for rid, r in sorted(world.robots.items())],
         [tuple(vars(e).values()) if hasattr(e, "__dict__") else tuple(e) for e in world.entity_views()],
         [(rid, a.episode_index, vars(a.tally)) for rid, a in sorted(agents.items())]]
print(json.dumps({"package": social_foraging.__file__, "ticks": done, "wall": wall, "cpu": cpu,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                  "digest": hashlib.sha256(repr(state).encode()).hexdigest()}))
"""


def scenario_for(m: int) -> Path:
    """The shipped scenario of a team of m robots."""
    return THIS_CHECKOUT / "config" / "scenarios" / ("scenario_2.yaml" if m == 5 else f"team_{m}.yaml")


def policy_for(scenario: Path, seed: int) -> Path:
    """The policy file of the scenario's experiment ``seed``: this checkout's cache (trained now if missing)."""
    from social_foraging.team.options import TeamOptions
    from social_foraging.team.policy import ensure_policy
    from social_foraging.scenario_file import load_scenario
    options = replace(TeamOptions(), scenario=scenario, seed=seed, results=THIS_CHECKOUT / "results")
    path, _policy, _trained = ensure_policy(load_scenario(scenario), options, say=print)
    return path


def unpack(revision: str, into: Path) -> Path:
    """``git archive`` of ``revision``'s src/ into ``into``; returns the checkout-like root."""
    archive = subprocess.run(["git", "-C", str(THIS_CHECKOUT), "archive", revision, "src"], capture_output=True)
    if archive.returncode != 0:
        raise InputError("--a", revision, archive.stderr.decode(errors="replace").strip() or "not a revision")
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    byte_compile(into / "src")
    return into


def byte_compile(source: Path) -> None:
    """Compile a checkout's ``source`` tree to byte-code, as the set-up does this checkout's src/: under
    PYTHONDONTWRITEBYTECODE a bare tree was compiled from source in every process, and at 5 robots that alone gave
    it about 9 % more ticks per CPU s than the same code loaded from .pyc files (docs/benchmarks.md)."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(source)], check=True, stdout=subprocess.DEVNULL)


def run_worker(root: Path, worker: str, arguments: list[str], core: int) -> dict:
    """One fresh process of checkout ``root`` (its ``src/`` first on PYTHONPATH) running the Python source
    ``worker`` with ``arguments``, pinned to ``core``: the JSON of its last line, which names the package it
    imported (``package``), checked to be this checkout's."""
    source = root / "src"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(source), os.environ.get("PYTHONPATH")) if p)}
    pin = {"preexec_fn": lambda: os.sched_setaffinity(0, {core})} if hasattr(os, "sched_setaffinity") else {}
    result = subprocess.run([sys.executable, "-c", worker, *arguments], capture_output=True, text=True, env=env, **pin)
    if result.returncode != 0:
        raise RuntimeError(f"{root}: worker failed: {result.stderr.strip().splitlines()[-3:]}")
    done = json.loads(result.stdout.strip().splitlines()[-1])
    if source.resolve() not in Path(done["package"]).resolve().parents:
        raise RuntimeError(f"{root}: the worker imported {done['package']}, not this checkout's package")
    return done


def run_once(root: Path, scenario: Path, policy: Path, seed: int, ticks: int, warm: int, core: int) -> dict:
    """One fresh process of checkout ``root`` timing the in-process team."""
    return run_worker(root, WORKER, [str(scenario), str(policy), str(seed), str(ticks), str(warm)], core)


def team_sizes(text: str) -> list[int]:
    """The sizes of ``--robots`` (comma-separated), each with a shipped scenario (else InputError)."""
    try:
        sizes = [int(m) for m in text.split(",")]
    except ValueError:
        raise InputError("--robots", text, "must be comma-separated team sizes") from None
    for m in sizes:
        if not scenario_for(m).is_file():
            raise InputError("--robots", str(m), f"no shipped scenario {scenario_for(m).name}")
    return sizes


def first_core() -> int:
    """The first core this process may run on (benchmark workers are pinned to it)."""
    return sorted(os.sched_getaffinity(0))[0] if hasattr(os, "sched_getaffinity") else 0


def spread(values: list[float], digits: int = 1) -> str:
    """The median of ``values`` and their range, as ``median (min-max)``."""
    return f"{statistics.median(values):.{digits}f} ({min(values):.{digits}f}-{max(values):.{digits}f})"


def add_ab_arguments(parser: argparse.ArgumentParser, robots: str) -> None:
    """The options of a benchmark of checkout A against this one over team sizes: --a, --robots (default
    ``robots``), --rounds, --ticks and --seed."""
    parser.add_argument("--a", default="HEAD~1", help="git revision of checkout A (default HEAD~1)")
    parser.add_argument("--robots", default=robots, help=f"team sizes, comma-separated (default {robots})")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    parser.add_argument("--ticks", type=int, default=1300, help="ticks per run (default 1300: the first trial of "
                        "team_50 ends near it; a finished trial ends the run earlier)")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed (default 0)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_ab_arguments(parser, "20,50")
    parser.add_argument("--warm", type=int, default=20, help="untimed ticks first, loading the kernels (default 20)")
    args = parser.parse_args()
    sizes = team_sizes(args.robots)
    if args.rounds < 1 or args.ticks < 1 or args.warm < 0:
        raise InputError("--rounds/--ticks/--warm", "", "must be >= 1 (--warm >= 0)")
    core = first_core()
    policies = {m: policy_for(scenario_for(m), args.seed) for m in sizes}
    runs: dict[tuple[str, int], list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_in_process_") as scratch:
        roots = {"A": unpack(args.a, Path(scratch)), "B": THIS_CHECKOUT}
        for root in roots.values():     # an unpacked checkout compiles its kernels once, before any round
            run_once(root, scenario_for(sizes[0]), policies[sizes[0]], args.seed, 1, 1, core)
        for round_index in range(args.rounds):
            for m in sizes:
                parts = []
                for side, root in roots.items():
                    done = run_once(root, scenario_for(m), policies[m], args.seed, args.ticks, args.warm, core)
                    runs.setdefault((side, m), []).append(done)
                    parts.append(f"{side} {done['ticks'] / done['cpu']:.1f} ticks/CPU s, "
                                 f"RTF {done['ticks'] * 0.25 / done['wall']:.1f}x")
                print(f"round {round_index + 1} m={m} ({done['ticks']} ticks): " + "; ".join(parts), flush=True)
    print(f"A = {args.a}, B = {THIS_CHECKOUT} (working tree); medians (min-max) over {args.rounds} rounds, one core")
    print("| m | A ticks/CPU s | B ticks/CPU s | B / A | A RTF | B RTF | A peak MB | B peak MB |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for m in sizes:
        a, b = runs[("A", m)], runs[("B", m)]
        rate = {side: [r["ticks"] / r["cpu"] for r in runs[(side, m)]] for side in "AB"}
        rtf = {side: [r["ticks"] * 0.25 / r["wall"] for r in runs[(side, m)]] for side in "AB"}
        ratios = [rb / ra for ra, rb in zip(rate["A"], rate["B"])]
        print(f"| {m} | {spread(rate['A'])} | {spread(rate['B'])} | {spread(ratios, 2)} | {spread(rtf['A'])} | "
              f"{spread(rtf['B'])} | {max(r['peak_mb'] for r in a):.0f} | {max(r['peak_mb'] for r in b):.0f} |")
    return report_same_results(runs, sizes)


def report_same_results(runs: dict[tuple[str, int], list[dict]], sizes: list[int]) -> int:
    """Print whether every run of both checkouts ended in one digest per size (``same results: yes``, or the sizes
    where they differ); the exit code, 1 when some differ."""
    differ = [m for m in sizes if len({r["digest"] for side in "AB" for r in runs[(side, m)]}) != 1]
    print("same results: yes" if not differ else f"same results: NO at m={','.join(map(str, differ))}")
    return 1 if differ else 0


if __name__ == "__main__":
    run_cli(main)
