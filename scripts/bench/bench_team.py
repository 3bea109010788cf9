#!/usr/bin/env python3
"""Benchmark: real-time factor of the ROS team on scenario 2 in lockstep (not a timed test).

    python scripts/bench_team.py [--trials N] [--seed S] [--record] [--executor single_threaded]
    python scripts/bench_team.py [--record] --compare-qos-events | --compare-executors [--rounds R]
    python scripts/bench_team.py --robots 5,10,20,50 [--robots-per-process K] [--plot FILE.png]

Runs world_sim and the five robot processes (and the recorder with --record) exactly as run_team.py
does, and prints sim seconds, wall seconds of the world's stepping, the CPU seconds its processes
used and ``real-time factor: <x>``. A comparison runs the same workload R times in each of two
variants, alternating, and prints both real-time factors per round and ``ratio: <second/first>`` of
their means:

- --compare-qos-events: rclpy's default QoS event handlers against none (the team's LeanNode);
- --compare-executors: the SingleThreadedExecutor against the EventsExecutor (nodes/spin.py).

A sweep (``--robots``) runs one trial per team size m (scenario 2 for m = 5, else
the shipped team_<m>), recorder off and on, and prints per run the real-time factor, the
team's CPU seconds, the peak of the summed RSS of all the team's processes (sampled every 0.2 s) and
the start-up time (spawn to the world's first step); ``--plot`` draws them against m.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
from dataclasses import replace
from pathlib import Path

from social_foraging.errors import run_cli
from social_foraging.nodes.lean_node import QOS_EVENTS_ENV
from social_foraging.nodes.executors import EXECUTORS
from social_foraging.team.options import DEFAULT_SCENARIO, TeamOptions
from social_foraging.team.report import TeamResult
from social_foraging.team.run import run_team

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


class _PeakMemory:
    """Peak of the summed RSS of this process's descendants, sampled in a thread."""

    def __init__(self, period: float = 0.2) -> None:
        import threading
        self.peak_kb = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period,), daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *_exc):
        self._stop.set()
        self._thread.join()

    def _run(self, period: float) -> None:
        while not self._stop.wait(period):
            self.peak_kb = max(self.peak_kb, _descendants_rss_kb(os.getpid()))


def _descendants_rss_kb(root: int) -> int:
    parents: dict[int, int] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/status", encoding="utf-8") as handle:
                fields = dict(line.split(":", 1) for line in handle if ":" in line)
        except OSError:
            continue
        parents[int(entry)] = int(fields.get("PPid", "0"))
        rss[int(entry)] = int(fields.get("VmRSS", "0 kB").split()[0])
    total = 0
    for pid in rss:
        ancestor = parents.get(pid, 0)
        while ancestor and ancestor != root:
            ancestor = parents.get(ancestor, 0)
        if ancestor == root:
            total += rss[pid]
    return total


def _sweep(args, options: TeamOptions) -> int:
    """One trial per team size, recorder off and on: the scaling table (and plot)."""
    rows = []
    for m in args.robots:
        scenario = "scenario_2" if m == 5 else f"team_{m}"      # shipped scenarios, by name
        for record in (False, True):
            with _PeakMemory() as memory:
                result, cpu = _run(replace(options, scenario=scenario, trials=1, record=record))
            rows.append((m, record, result.real_time_factor, cpu, memory.peak_kb / 1024.0, result.startup_seconds))
            print(f"m={m:>3} recorder {'on ' if record else 'off'}: real-time factor {result.real_time_factor:6.1f}, "
                  f"CPU {cpu:7.1f} s, peak memory {memory.peak_kb / 1024:7.0f} MB, start-up "
                  f"{result.startup_seconds:5.1f} s", flush=True)
    if args.plot:
        _plot(rows, args.plot)
    return 0


def _plot(rows, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from social_foraging.experiments.figures import save_png
    figure, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for record, style in ((False, "o-"), (True, "s--")):
        chosen = [r for r in rows if r[1] == record]
        label = f"recorder {'on' if record else 'off'}"
        for axis, column, ylabel in zip(axes, (2, 4, 5), ("real-time factor", "peak memory of the team (MB)",
                                                          "start-up (s)")):
            axis.plot([r[0] for r in chosen], [r[column] for r in chosen], style, label=label)
            axis.set_xlabel("robots")
            axis.set_ylabel(ylabel)
            axis.set_xscale("log", base=2)
    axes[0].legend()
    figure.suptitle("The ROS team as it grows (lockstep, one trial, 2 cores)")
    figure.tight_layout()
    save_png(figure, path)
    print(f"plot: {path}")


def main() -> int:
    """Run the benchmark workload and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO,
                        help="scenario name or YAML path (default scenario_2)")
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true", help="also run the recorder (as run_team does by default)")
    parser.add_argument("--control-period", type=float, default=0.25, help="sim s per control tick (default 0.25)")
    parser.add_argument("--executor", choices=EXECUTORS, default="events")
    compare = parser.add_mutually_exclusive_group()
    compare.add_argument("--compare-qos-events", dest="compare", action="store_const", const="qos_events",
                         help="alternate runs with and without rclpy's default QoS event handlers")
    compare.add_argument("--compare-executors", dest="compare", action="store_const", const="executors",
                         help="alternate runs with the SingleThreadedExecutor and the EventsExecutor")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of a comparison (default 3)")
    parser.add_argument("--robots", type=lambda text: [int(v) for v in text.split(",")],
                        help="sweep over team sizes, e.g. 5,10,20,50")
    parser.add_argument("--robots-per-process", type=int, default=1, help="robot nodes per process (default 1)")
    parser.add_argument("--plot", type=Path, help="PNG of the sweep")
    args = parser.parse_args()
    options = TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, record=args.record,
                          control_period=args.control_period, executor=args.executor,
                          robots_per_process=args.robots_per_process, progress=False)
    print(f"scenario: {args.scenario.name}, lockstep, tick {args.control_period:g} s, {args.trials} trials, "
          f"recorder {'on' if args.record else 'off'}", flush=True)
    if args.robots:
        return _sweep(args, options)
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
    run_cli(main, plain_refcounts=True)
