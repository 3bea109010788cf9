#!/usr/bin/env python3
"""Benchmark: the world's own cost per tick (physics and frames, no agents, no ROS), checkout A against B.

    python scripts/bench/bench_world_step.py                       # HEAD~1 (A) against this checkout (B)
    python scripts/bench/bench_world_step.py --a main --robots 5,50 --rounds 5 --ticks 1300

The in-process team of this checkout plays the first trial of team_<m> (scenario 2 for m = 5) once and its
commands and gripper requests are kept, tick by tick. Each round then replays them, for every team size, into a
fresh ``WorldSequencer`` of each checkout, one fresh process each, alternating and pinned to one core (A is a
``git archive`` of the revision, as ``bench_in_process.py`` makes it): the CPU time of ``advance`` alone, which is
what world_sim does per tick besides messaging. Replayed commands leave the agents out, so a change to the world
shows at its own size instead of a fraction of the team's.

Printed per round and size: the microseconds of CPU per tick of both; then a table of medians (min-max) and
B / A of the per-round times. Last it checks that both checkouts made the same frames (a digest of every frame's
stamp, active robots, poses, entity list when it changed, and the trial records): ``same results: yes`` or the
sizes where they differ (exit 1).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

# This folder is first on sys.path for a script.
from bench_in_process import (THIS_CHECKOUT, add_ab_arguments, first_core, policy_for, report_same_results,
                              run_worker, scenario_for, spread, team_sizes, unpack)
from social_foraging.errors import InputError, run_cli

# Runs in a fresh process with a checkout's src/ first on PYTHONPATH; only APIs both checkouts share.
WORKER = r"""
import hashlib, json, sys, time
import social_foraging
from social_foraging.core.scenario import experiment_placement
from social_foraging.scenario_file import load_scenario
from social_foraging.world.physics_world import load_kernels
from social_foraging.world.sequencer import WorldSequencer
scenario_file, commands_file, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
scenario = load_scenario(scenario_file)
ticks = [({rid: (linear, angular) for rid, linear, angular, _ in tick},
          {rid: [(command, tuple(ids)) for command, ids in requests] for rid, _, _, requests in tick})
         for tick in json.loads(open(commands_file).read())]
load_kernels(scenario, 0.05)
sequencer = WorldSequencer(scenario, experiment_placement(scenario, seed), 1, 0.25, 0.05, 3600.0,
                           check_invariants=False)
frames = [sequencer.begin()]
start = time.process_time()
for commands, requests in ticks:
    frame = sequencer.advance(commands, requests)
    if frame is None:
        break
    frames.append(frame)
cpu = time.process_time() - start
digest = hashlib.sha256()
for f in frames:
    digest.update(repr((f.tick, f.stamp_ns, f.active_ids, f.poses, f.entities if f.entities_changed else None,
                        f.entities_stamp_ns, f.trial_running, f.trial_events)).encode())
digest.update(repr([vars(record) for record in sequencer.records]).encode())
print(json.dumps({"package": social_foraging.__file__, "ticks": len(frames) - 1, "cpu": cpu,
                  "digest": digest.hexdigest()}))
"""


def record_commands(scenario_file: Path, policy_file: Path, seed: int, ticks: int, into: Path) -> int:
    """The in-process team's commands and requests over ``ticks`` ticks of its first trial, as JSON in ``into``
    (one list per tick of [robot id, linear, angular, [[command, [entity ids]], ...]]); the ticks kept."""
    from social_foraging.core.scenario import experiment_placement
    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.in_process import agents_acting_on, drive_team
    from social_foraging.team.policy import load_team_policy
    from social_foraging.world.sequencer import WorldSequencer
    scenario = load_scenario(scenario_file)
    kept = []

    def keep(_frame, outputs) -> None:
        kept.append([[rid, out.linear, out.angular, [[int(c), [int(e) for e in ids]] for c, ids in out.gripper]]
                     for rid, out in outputs.items()])

    sequencer = WorldSequencer(scenario, experiment_placement(scenario, seed), 1, 0.25, 0.05, 3600.0,
                               check_invariants=False)
    drive_team(sequencer, agents_acting_on(scenario, load_team_policy(policy_file, scenario), seed), ticks, keep)
    into.write_text(json.dumps(kept))
    return len(kept)


def replay_once(root: Path, scenario: Path, commands: Path, seed: int, core: int) -> dict:
    """One fresh process of checkout ``root`` replaying ``commands`` into its world."""
    return run_worker(root, WORKER, [str(scenario), str(commands), str(seed)], core)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_ab_arguments(parser, "5,20,50")
    args = parser.parse_args()
    sizes = team_sizes(args.robots)
    if args.rounds < 1 or args.ticks < 1:
        raise InputError("--rounds/--ticks", "", "must be >= 1")
    core = first_core()
    runs: dict[tuple[str, int], list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_world_step_") as scratch:
        roots = {"A": unpack(args.a, Path(scratch)), "B": THIS_CHECKOUT}
        commands = {}
        for m in sizes:
            commands[m] = Path(scratch) / f"commands_{m}.json"
            kept = record_commands(scenario_for(m), policy_for(scenario_for(m), args.seed), args.seed, args.ticks,
                                   commands[m])
            print(f"m={m}: {kept} ticks of commands recorded", flush=True)
        for root in roots.values():     # an unpacked checkout compiles its kernels once, before any round
            replay_once(root, scenario_for(sizes[0]), commands[sizes[0]], args.seed, core)
        for round_index in range(args.rounds):
            for m in sizes:
                parts = []
                for side, root in roots.items():
                    done = replay_once(root, scenario_for(m), commands[m], args.seed, core)
                    runs.setdefault((side, m), []).append(done)
                    parts.append(f"{side} {done['cpu'] / done['ticks'] * 1e6:.1f} us/tick")
                print(f"round {round_index + 1} m={m} ({done['ticks']} ticks): " + "; ".join(parts), flush=True)
    print(f"A = {args.a}, B = {THIS_CHECKOUT} (working tree); medians (min-max) over {args.rounds} rounds, one core")
    print("| m | A us of CPU per tick | B us of CPU per tick | B / A |")
    print("| --- | --- | --- | --- |")
    for m in sizes:
        spent = {side: [r["cpu"] / r["ticks"] * 1e6 for r in runs[(side, m)]] for side in "AB"}
        ratios = [sb / sa for sa, sb in zip(spent["A"], spent["B"])]
        print(f"| {m} | {spread(spent['A'])} | {spread(spent['B'])} | {spread(ratios, 2)} |")
    return report_same_results(runs, sizes)


if __name__ == "__main__":
    run_cli(main)
