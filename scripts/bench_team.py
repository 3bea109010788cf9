#!/usr/bin/env python3
"""Benchmark: real-time factor of the ROS team on scenario 2 in lockstep (not a timed test).

    python scripts/bench_team.py [--trials N] [--seed S] [--record] [--compare-qos-events [--rounds R]]

Runs world_sim and the five robot processes (and the recorder with --record) exactly as run_team.py
does, and prints sim seconds, wall seconds of the world's stepping, the CPU seconds its processes
used and ``real-time factor: <x>``.
With --compare-qos-events it runs the same workload R times each with rclpy's default QoS event
handlers and without them (the team's default, see nodes/lean_node.py), alternating, and prints
both real-time factors per round and ``ratio: <lean/default>`` of their means.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.errors import run_cli  # noqa: E402
from social_foraging.nodes.lean_node import QOS_EVENTS_ENV  # noqa: E402
from social_foraging.team_run import DEFAULT_SCENARIO, TeamOptions, TeamResult, run_team  # noqa: E402


def _run(args, default_qos_events: bool = False) -> TeamResult:
    os.environ[QOS_EVENTS_ENV] = "1" if default_qos_events else "0"
    result = run_team(TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, record=args.record,
                                  control_period=args.control_period, progress=False), say=lambda _line: None)
    if not result.all_completed:
        raise SystemExit(f"bench_team: a trial did not complete (run directory {result.run_dir})")
    return result


def main() -> int:
    """Run the benchmark workload and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true", help="also run the recorder (as run_team does by default)")
    parser.add_argument("--control-period", type=float, default=0.25, help="sim s per control tick (default 0.25)")
    parser.add_argument("--compare-qos-events", action="store_true",
                        help="alternate runs with and without rclpy's default QoS event handlers")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the comparison (default 3)")
    args = parser.parse_args()
    print(f"scenario: {args.scenario.name}, lockstep, tick {args.control_period:g} s, {args.trials} trials, "
          f"recorder {'on' if args.record else 'off'}", flush=True)
    if not args.compare_qos_events:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        result = _run(args)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        print(f"sim seconds: {result.sim_seconds:.1f}")
        print(f"wall seconds: {result.wall_seconds:.1f}")
        print(f"CPU seconds of the team's processes (start-up included): {cpu:.1f}")
        print(f"real-time factor: {result.real_time_factor:.1f}")
        return 0
    lean, default = [], []
    for round_index in range(1, args.rounds + 1):
        default.append(_run(args, default_qos_events=True).real_time_factor)
        lean.append(_run(args).real_time_factor)
        print(f"round {round_index}: real-time factor {default[-1]:.1f} with default QoS event handlers, "
              f"{lean[-1]:.1f} without", flush=True)
    print(f"real-time factor, mean of {args.rounds}: {statistics.mean(default):.1f} with default QoS event "
          f"handlers, {statistics.mean(lean):.1f} without")
    print(f"ratio: {statistics.mean(lean) / statistics.mean(default):.2f}")
    return 0


if __name__ == "__main__":
    run_cli(main)
