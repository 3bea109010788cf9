#!/usr/bin/env python3
"""Profile: where a lockstep team's CPU goes per robot per tick, by thread CPU time (not a timed test).

    python scripts/bench/tick_cpu.py [--scenario team_50] [--trials 1] [--record] [--robots-per-process K] [--warm-up-ticks 50]

Runs ``run_team.py`` (its defaults for the size, recorder off unless ``--record``) with
``scripts/bench/tick_cpu_hooks`` first on the team's ``PYTHONPATH``: every node process then adds up the main-thread
CPU time of each part of its tick (``tick_cpu_hooks/sitecustomize.py``). Unlike py-spy's samples, which count a
thread that waits for a core, these are CPU seconds. Printed for the robot processes together, per robot per
tick: reading the tick's bytes, the agent, building messages, publishing, the rest of the tick callback, the
executor's takes and wake-ups (the main thread's CPU in the serving loop that no callback took) and the other
threads (DDS); for world_sim, per tick: reading the acks, the physics, the rest of the world's step, building
and publishing its messages, the rest of its callbacks, the executor and the other threads; and the recorder's,
with ``--record``. Then, as the reference measured in the same run, the same team in one process (the world and
every agent, no ROS, ``team/in_process.py``) over the same ticks after the same warm-up, by the same clock. The
accounting's own cost (about 2 us per wrapped call, measured in each process) is taken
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
# The same team in one process (the world and every agent, no ROS), timed by the same clock: the reference.
REFERENCE = r"""
import json, sys, time
from dataclasses import replace
from social_foraging.core.scenario import experiment_placement
from social_foraging.robot.agent import RobotAgent
from social_foraging.team.in_process import agents_acting_on, drive_team
from social_foraging.team.options import TeamOptions
from social_foraging.team.policy import ensure_policy
from social_foraging.world.physics_world import PhysicsWorld
from social_foraging.world.sequencer import WorldSequencer
options = replace(TeamOptions(), scenario=sys.argv[1])
from social_foraging.scenario_file import load_scenario
scenario = load_scenario(options.scenario_file())
_path, policy, _trained = ensure_policy(scenario, options, say=lambda *_: None)
spent = {"agent": 0, "physics": 0}
def timed(part, function):
    def wrapper(*args):
        start = time.thread_time_ns()
        try:
            return function(*args)
        finally:
            spent[part] += time.thread_time_ns() - start
    return wrapper
RobotAgent.step = timed("agent", RobotAgent.step)
PhysicsWorld.step = timed("physics", PhysicsWorld.step)
def team():
    return (WorldSequencer(scenario, experiment_placement(scenario, 0), 1, 0.25, 0.05, 3600.0, check_invariants=False),
            agents_acting_on(scenario, policy, 0))
drive_team(*team(), int(sys.argv[2]))          # a team of its own loads the kernels
sequencer, agents = team()
drive_team(sequencer, agents, int(sys.argv[2]))  # this team's warm-up ticks, left out as in the team's processes
spent = dict.fromkeys(spent, 0)
start = time.thread_time_ns()
ticks = drive_team(sequencer, agents, int(sys.argv[3]))
print(json.dumps({"ticks": ticks, "tick_us": (time.thread_time_ns() - start) / 1e3 / ticks,
                  "agent_us": spent["agent"] / 1e3 / ticks / scenario.n_robots, "physics_us": spent["physics"] / 1e3 / ticks}))
"""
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
    parser.add_argument("--warm-up-ticks", type=int, default=50,
                        help="ticks each process handles before its window opens (default 50)")
    args = parser.parse_args()
    if args.trials < 1 or args.robots_per_process < 0 or args.warm_up_ticks < 0:
        raise InputError("command line", "--trials/--robots-per-process/--warm-up-ticks", "must be >= 1 (>= 0)")
    with tempfile.TemporaryDirectory(prefix="tick_cpu_") as scratch:
        out = Path(scratch) / "cpu"
        out.mkdir()
        env = dict(os.environ, SF_TICK_CPU_OUT=str(out), SF_TICK_CPU_WARM=str(args.warm_up_ticks),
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
    if len(worlds) != 1 or not robots or worlds[0]["ticks"] < 1:
        raise SystemExit(f"tick_cpu: expected world_sim's and the robots' records, got {len(records)} files")
    ticks = worlds[0]["ticks"]
    rtf = next((line for line in team.stdout.splitlines() if line.startswith("real-time factor")), "")
    print(f"scenario {args.scenario}, recorder {'on' if args.record else 'off'}, {ticks} ticks measured after "
          f"{args.warm_up_ticks} of warm-up, {len(robots)} robot processes of "
          f"{', '.join(str(r['robots']) for r in robots)}; {rtf}")
    robot_ticks = sum(r["ticks"] * r["robots"] for r in robots)      # robot-ticks, each process over its window
    robot_total = _summed(robots, ROBOT_PARTS)
    robot_us = _print("robot processes", robot_total, robot_ticks, "robot per tick")
    world_total = _summed(worlds, WORLD_PARTS)
    world_us = _print("world_sim", world_total, ticks, "tick")
    recorders = [r for r in records if r["kind"] == "recorder"]
    if recorders:
        _print("recorder", _summed(recorders, ("callback, the rest", "read bytes")), recorders[0]["ticks"], "tick")
    accounting = sum(r["accounting_s"] for r in records)
    print(f"the accounting itself, taken out above: {accounting * 1e6 / ticks:.0f} us per tick in all "
          f"({records[0]['accounting_us_per_call']:.2f} us per wrapped call)")
    reference = subprocess.run([sys.executable, "-c", REFERENCE, args.scenario, str(args.warm_up_ticks), str(ticks)],
                               capture_output=True, text=True)
    if reference.returncode != 0:
        raise SystemExit(f"tick_cpu: the in-process reference failed: {reference.stderr.strip()[-500:]}")
    ref = json.loads(reference.stdout.strip().splitlines()[-1])
    print(f"reference, the same team in one process right after ({ref['ticks']} ticks after the warm-up): "
          f"{ref['tick_us']:.0f} us per tick, the agent {ref['agent_us']:.1f} us per robot per tick, "
          f"physics {ref['physics_us']:.1f} us per tick")
    print(f"tick cpu: robot {robot_us:.0f} us per robot per tick (agent {robot_total['agent'] * 1e6 / robot_ticks:.0f}); "
          f"world_sim {world_us:.0f} us per tick (physics {world_total['physics'] * 1e6 / ticks:.0f})")
    return 0


if __name__ == "__main__":
    run_cli(main)
