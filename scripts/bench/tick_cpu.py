#!/usr/bin/env python3
"""Profile: where a lockstep team's CPU goes per robot per tick, by thread CPU time (not a timed test).

    python scripts/bench/tick_cpu.py [--scenario team_50] [--trials 1] [--record] [--robots-per-process K]

Runs ``run_team.py`` (its defaults for the size, recorder off unless ``--record``) with
``scripts/bench/tick_cpu_hooks`` first on the team's ``PYTHONPATH``: every node process then adds up the main-thread
CPU time of each part of its tick (``tick_cpu_hooks/sitecustomize.py``). Unlike py-spy's samples, which count a
thread that waits for a core, these are CPU seconds. Printed for the robot processes together, per robot per
tick: reading the tick's bytes, the agent, building messages, publishing, the rest of the tick callback, the
executor's takes and wake-ups (the main thread's CPU in the serving loop that no callback took) and the other
threads (DDS); for world_sim, per tick: reading the acks, the physics, the rest of the world's step, building
and publishing its messages, the rest of its callbacks, the executor and the other threads; and the recorder's,
with ``--record``. The accounting's own cost (about 2 us per wrapped call, measured in each process) is taken
out of the parts and the threads, and printed. The last line is
``tick cpu: robot <us> us per robot per tick (agent <us>); world_sim <us> us per tick (physics <us>)``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from social_foraging.errors import InputError, run_cli

HERE = Path(__file__).resolve().parent
HOOKS = HERE / "tick_cpu_hooks"
RUN_TEAM = HERE.parent / "run_team.py"
ROBOT_PARTS = ("read bytes", "agent", "build messages", "publish", "callback, the rest")
WORLD_PARTS = ("read bytes", "physics", "world step, the rest", "build messages", "publish", "callback, the rest")
EXECUTOR = "executor: takes, wake-ups"
THREADS = "other threads (DDS)"


def _load(out: Path) -> list[dict]:
    records = []
    for path in sorted(out.glob("*.json")):
        records.append(json.loads(path.read_text(encoding="utf-8")))
    return records


def _summed(records: list[dict], parts: tuple[str, ...]) -> dict[str, float]:
    """CPU s per part over ``records``, with the executor's and the other threads' share."""
    total = {part: sum(r["parts_s"].get(part, 0.0) for r in records) for part in parts}
    wrapped = sum(sum(r["parts_s"].values()) for r in records)
    total[EXECUTOR] = sum(r["main_s"] for r in records) - wrapped
    total[THREADS] = sum(r["all_threads_s"] - r["main_s"] for r in records)
    return total


def _print(title: str, total: dict[str, float], per: float, unit: str) -> float:
    whole = sum(total.values())
    print(f"{title}: {whole * 1e6 / per:.0f} us of CPU per {unit}")
    for part, seconds in total.items():
        print(f"  {part:30s} {seconds * 1e6 / per:8.1f} us  {100 * seconds / whole:5.1f} %")
    return whole * 1e6 / per


def main() -> int:
    """Run the team with the hooks and print its CPU per part."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="team_50", help="shipped scenario name or YAML (default team_50)")
    parser.add_argument("--trials", type=int, default=1, help="trials of the run (default 1)")
    parser.add_argument("--record", action="store_true", help="with the recorder (default off)")
    parser.add_argument("--robots-per-process", type=int, default=0, help="robot nodes per process (0: run_team's)")
    args = parser.parse_args()
    if args.trials < 1 or args.robots_per_process < 0:
        raise InputError("command line", "--trials/--robots-per-process", "must be >= 1 (>= 0)")
    with tempfile.TemporaryDirectory(prefix="tick_cpu_") as scratch:
        out = Path(scratch) / "cpu"
        out.mkdir()
        env = dict(os.environ, SF_TICK_CPU_OUT=str(out),
                   PYTHONPATH=os.pathsep.join(p for p in (str(HOOKS), os.environ.get("PYTHONPATH")) if p))
        team = subprocess.run([sys.executable, str(RUN_TEAM), "--scenario", args.scenario, "--trials", str(args.trials),
                               "--no-progress", "--run-dir", str(Path(scratch) / "run"),
                               "--robots-per-process", str(args.robots_per_process),
                               *(["--bag", str(Path(scratch) / "bag.mcap")] if args.record else ["--no-record"])],
                              env=env, capture_output=True, text=True)
        if team.returncode != 0:
            print(team.stdout[-2000:], team.stderr[-2000:], file=sys.stderr)
            raise SystemExit(f"tick_cpu: run_team exited {team.returncode}")
        records = _load(out)
    worlds = [r for r in records if r["kind"] == "world_sim"]
    robots = [r for r in records if r["kind"] == "robot"]
    if len(worlds) != 1 or not robots:
        raise SystemExit(f"tick_cpu: expected world_sim's and the robots' records, got {len(records)} files")
    ticks = worlds[0]["calls"].get("world step, the rest", 0)
    rtf = next((line for line in team.stdout.splitlines() if line.startswith("real-time factor")), "")
    print(f"scenario {args.scenario}, recorder {'on' if args.record else 'off'}, {ticks} ticks, "
          f"{len(robots)} robot processes of {', '.join(str(r['robots']) for r in robots)}; {rtf}")
    team_robots = sum(r["robots"] for r in robots)
    robot_total = _summed(robots, ROBOT_PARTS)
    robot_us = _print("robot processes", robot_total, ticks * team_robots, "robot per tick")
    world_total = _summed(worlds, WORLD_PARTS)
    world_us = _print("world_sim", world_total, ticks, "tick")
    recorders = [r for r in records if r["kind"] == "recorder"]
    accounting = sum(r["accounting_s"] for r in records)
    print(f"the accounting itself, taken out above: {accounting * 1e6 / ticks:.0f} us per tick in all "
          f"({records[0]['accounting_us_per_call']:.2f} us per wrapped call)")
    if recorders:
        _print("recorder", _summed(recorders, ("callback, the rest", "read bytes")), ticks, "tick")
    print(f"tick cpu: robot {robot_us:.0f} us per robot per tick (agent "
          f"{robot_total['agent'] * 1e6 / (ticks * team_robots):.0f}); world_sim {world_us:.0f} us per tick "
          f"(physics {world_total['physics'] * 1e6 / ticks:.0f})")
    return 0


if __name__ == "__main__":
    run_cli(main)
