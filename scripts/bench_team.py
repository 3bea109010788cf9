#!/usr/bin/env python3
"""Benchmark: real-time factor of the ROS team on scenario 2 in lockstep (not a timed test).

    python scripts/bench_team.py [--trials N] [--seed S] [--record] [--executor events]
    python scripts/bench_team.py [--record] --compare-qos-events | --compare-executors [--rounds R]

Runs world_sim and the five robot processes (and the recorder with --record) exactly as run_team.py
does, and prints sim seconds, wall seconds of the world's stepping, the CPU seconds its processes
used and ``real-time factor: <x>``. A comparison runs the same workload R times in each of two
variants, alternating, and prints both real-time factors per round and ``ratio: <second/first>`` of
their means:

- --compare-qos-events: rclpy's default QoS event handlers against none (the team's LeanNode);
- --compare-executors: the SingleThreadedExecutor against the EventsExecutor (nodes/spin.py).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.errors import run_cli  # noqa: E402
from social_foraging.nodes.lean_node import QOS_EVENTS_ENV  # noqa: E402
from social_foraging.nodes.team_setup import EXECUTORS  # noqa: E402
from social_foraging.team_run import DEFAULT_SCENARIO, TeamOptions, TeamResult, run_team  # noqa: E402

# variant label -> (value of QOS_EVENTS_ENV in the team's processes, executor)
COMPARISONS = {
    "qos_events": (("with default QoS event handlers", "1", "single_threaded"),
                   ("without (LeanNode)", "0", "single_threaded")),
    "executors": (("SingleThreadedExecutor", "0", "single_threaded"),
                  ("EventsExecutor", "0", "events")),
}


def _run(options: TeamOptions, qos_events: str = "0") -> tuple[TeamResult, float]:
    """One team run; its result and the CPU seconds of its processes."""
    os.environ[QOS_EVENTS_ENV] = qos_events
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = run_team(options, say=lambda _line: None)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if not result.all_completed:
        raise SystemExit(f"bench_team: a trial did not complete (run directory {result.run_dir})")
    return result, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> int:
    """Run the benchmark workload and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true", help="also run the recorder (as run_team does by default)")
    parser.add_argument("--control-period", type=float, default=0.25, help="sim s per control tick (default 0.25)")
    parser.add_argument("--executor", choices=EXECUTORS, default="single_threaded")
    compare = parser.add_mutually_exclusive_group()
    compare.add_argument("--compare-qos-events", dest="compare", action="store_const", const="qos_events",
                         help="alternate runs with and without rclpy's default QoS event handlers")
    compare.add_argument("--compare-executors", dest="compare", action="store_const", const="executors",
                         help="alternate runs with the SingleThreadedExecutor and the EventsExecutor")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of a comparison (default 3)")
    args = parser.parse_args()
    options = TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, record=args.record,
                          control_period=args.control_period, executor=args.executor, progress=False)
    print(f"scenario: {args.scenario.name}, lockstep, tick {args.control_period:g} s, {args.trials} trials, "
          f"recorder {'on' if args.record else 'off'}", flush=True)
    if args.compare is None:
        result, cpu = _run(options)
        print(f"executor: {args.executor}")
        print(f"sim seconds: {result.sim_seconds:.1f}")
        print(f"wall seconds: {result.wall_seconds:.1f}")
        print(f"CPU seconds of the team's processes (start-up included): {cpu:.1f}")
        print(f"real-time factor: {result.real_time_factor:.1f}")
        return 0
    variants = COMPARISONS[args.compare]
    factors: list[list[float]] = [[], []]
    for round_index in range(1, args.rounds + 1):
        line = []
        for k, (label, qos_events, executor) in enumerate(variants):
            result, cpu = _run(replace(options, executor=executor), qos_events)
            factors[k].append(result.real_time_factor)
            line.append(f"{label} {result.real_time_factor:.1f}x ({cpu:.0f} CPU s)")
        print(f"round {round_index}: " + ", ".join(line), flush=True)
    means = [statistics.mean(f) for f in factors]
    print(f"real-time factor, mean of {args.rounds}: " + ", ".join(
        f"{label} {mean:.1f}x" for (label, _, _), mean in zip(variants, means)))
    print(f"ratio: {means[1] / means[0]:.2f}")
    return 0


if __name__ == "__main__":
    run_cli(main)
