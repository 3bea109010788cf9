#!/usr/bin/env python3
"""Benchmark: real-time factor of the ROS team on scenario 2 in lockstep (not a timed test).

    python scripts/bench_team.py [--trials N] [--seed S] [--record]

Runs world_sim and the five robot processes (and the recorder with --record) exactly as run_team.py
does, and prints sim seconds, wall seconds of the world's stepping and ``real-time factor: <x>``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.errors import run_cli  # noqa: E402
from social_foraging.team_run import DEFAULT_SCENARIO, TeamOptions, run_team  # noqa: E402


def main() -> int:
    """Run the benchmark workload and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true", help="also run the recorder (as run_team does by default)")
    parser.add_argument("--control-period", type=float, default=0.25, help="sim s per control tick (default 0.25)")
    args = parser.parse_args()
    result = run_team(TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, record=args.record,
                                  control_period=args.control_period, progress=False), say=lambda _line: None)
    completed = sum(1 for t in result.trials if t["completed"])
    print(f"scenario: {args.scenario.name}, lockstep, tick {args.control_period:g} s, {len(result.trials)} trials "
          f"({completed} completed), recorder {'on' if args.record else 'off'}")
    print(f"sim seconds: {result.sim_seconds:.1f}")
    print(f"wall seconds: {result.wall_seconds:.1f}")
    print(f"real-time factor: {result.real_time_factor:.1f}")
    return 0 if result.all_completed else 1


if __name__ == "__main__":
    run_cli(main)
