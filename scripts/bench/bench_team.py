#!/usr/bin/env python3
"""Benchmark: real-time factor of the ROS team on scenario 2 in lockstep (not a timed test).

    python scripts/bench_team.py [--trials N] [--seed S] [--record] [--executor single_threaded]
    python scripts/bench_team.py [--record] --compare-qos-events | --compare-executors [--rounds R]
    python scripts/bench_team.py --robots 5,10,20,50 [--robots-per-process K] [--plot FILE.png]
    python scripts/bench_team.py --robots 5,20,50 --floor [--rounds 3] [--ticks 800,600,400]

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

The ceiling (``--robots ... --floor``) runs, for each team size and at run_team's defaults for that size
(its robots-per-process grouping included), R alternating rounds of four runs of the same ticks: the
lockstep floor (``bench_lockstep_floor.py`` with the same grouping), the team with the recorder off, the
team with the recorder on, and the in-process team (world and agents in this process, no ROS: the bound
of what physics and agents cost). Each team run is one trial cut at the round's ticks (``trial_timeout``).
It prints every round, then a table of medians with the spread (min-max): real-time factor, the floor's,
their ratio, the serial bound (the ratio of a team that cost the floor's messaging and then the in-process
compute, nothing else: in-process RTF / (in-process RTF + floor RTF)), recorder on/off, the team's CPU s per
sim s, peak memory and start-up, and last
``floor ratio: m=5 <a> m=20 <b> ...; recorder on/off: m=5 <d> ...`` (medians of the per-round ratios).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from social_foraging.errors import InputError, run_cli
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


def _run(options: TeamOptions, qos_events: str = "0", complete: bool = True) -> tuple[TeamResult, float]:
    """One team run; its result and the CPU seconds of its processes (start-up included). ``complete``:
    every trial must complete (else: the run must only have no problems, for a trial cut by its timeout)."""
    os.environ[QOS_EVENTS_ENV] = qos_events
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = run_team(options, say=lambda _line: None)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if (not result.all_completed) if complete else (result.problems or not result.trials):
        raise SystemExit(f"bench_team: a trial did not complete (run directory {result.run_dir}): "
                         f"{'; '.join(result.problems)}")
    return result, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


class _PeakMemory:
    """Samples this process's descendants in a thread: the peak of their summed RSS, and their summed CPU
    seconds over time, so that the CPU of the world's stepping alone can be told from the start-up's."""

    def __init__(self, period: float = 0.1) -> None:
        import threading
        self.peak_kb = 0
        self.cpu: list[tuple[float, float, bool]] = []   # (epoch s, CPU s of every descendant so far, world alive)
        self._last_cpu: dict[int, float] = {}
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
            rss_kb, world_alive = 0, False
            for pid, (cpu, rss, is_world) in _descendants(os.getpid()).items():
                self._last_cpu[pid] = cpu
                rss_kb += rss
                world_alive = world_alive or is_world
            self.peak_kb = max(self.peak_kb, rss_kb)
            self.cpu.append((time.time(), sum(self._last_cpu.values()), world_alive))

    def stepping_cpu(self, started_at: float) -> float:
        """CPU s of the team from ``started_at`` (epoch: the world's first step) to the world's last sample."""
        during = [c for t, c, alive in self.cpu if t >= started_at and alive]
        before = [c for t, c, _alive in self.cpu if t < started_at]
        return (during[-1] - (before[-1] if before else 0.0)) if during else 0.0


_TICKS_PER_S = os.sysconf("SC_CLK_TCK")
_PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024


def _descendants(root: int) -> dict[int, tuple[float, int, bool]]:
    """pid -> (CPU s, RSS kB, is world_sim) of every descendant of ``root``, from /proc."""
    stats: dict[int, tuple[int, float, int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="utf-8") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        stats[int(entry)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / _TICKS_PER_S,
                             int(fields[21]) * _PAGE_KB)
    found = {}
    for pid, (_parent, cpu, rss) in stats.items():
        ancestor = stats[pid][0]
        while ancestor and ancestor != root:
            ancestor = stats.get(ancestor, (0,))[0]
        if ancestor == root:
            found[pid] = (cpu, rss, _is_world(pid))
    return found


def _is_world(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as handle:
            return b"social_foraging.nodes.world_sim" in handle.read()
    except OSError:
        return False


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


DEFAULT_CEILING_TICKS = {5: 800, 20: 600, 50: 400}    # ticks per round (fewer for larger teams: slower)
FLOOR_SCRIPT = Path(__file__).with_name("bench_lockstep_floor.py")


@dataclass
class _SizeRuns:
    """Every round's figures of one team size in the ceiling benchmark."""

    m: int
    per_process: int
    ticks: int
    floor: list[float] = field(default_factory=list)           # real-time factors
    off: list[float] = field(default_factory=list)
    on: list[float] = field(default_factory=list)
    local: list[float] = field(default_factory=list)
    cpu_off: list[float] = field(default_factory=list)          # team CPU s per sim s
    cpu_on: list[float] = field(default_factory=list)
    memory_on: list[float] = field(default_factory=list)        # MB
    startup_on: list[float] = field(default_factory=list)       # s
    team_ticks: list[int] = field(default_factory=list)

    def floor_ratios(self) -> list[float]:
        """Per round: the team's real-time factor (recorder off) over the floor's."""
        return [t / f for t, f in zip(self.off, self.floor)]

    def serial_bounds(self) -> list[float]:
        """Per round: the floor ratio of a team that cost the floor's messaging and then the in-process team's
        compute (physics and every agent, one core), one after the other, and nothing else: 1 / (1 + floor RTF /
        in-process RTF)."""
        return [local / (local + f) for local, f in zip(self.local, self.floor)]

    def recorder_ratios(self) -> list[float]:
        """Per round: recorder on over recorder off."""
        return [on / off for on, off in zip(self.on, self.off)]


def _spread(values: list[float], digits: int = 1) -> str:
    """``median (min-max)`` of a round's figures."""
    return f"{statistics.median(values):.{digits}f} ({min(values):.{digits}f}-{max(values):.{digits}f})"


def _floor_rtf(m: int, ticks: int, per_process: int, control_period: float) -> float:
    """The lockstep floor's real-time factor at m robots, ``per_process`` to a process, in a fresh process."""
    out = subprocess.run([sys.executable, str(FLOOR_SCRIPT), "--one", str(m), str(ticks), str(per_process)],
                         capture_output=True, text=True, check=False)
    found = re.search(r"([\d.]+) ticks/s", out.stdout)
    if out.returncode != 0 or found is None:
        raise SystemExit(f"bench_team: the floor at {m} robots failed: {out.stderr.strip()[-500:]}")
    return float(found.group(1)) * control_period


def _local_rtf(options: TeamOptions, ticks: int) -> float:
    """The in-process team's real-time factor over the same ticks: world and agents, no ROS."""
    from social_foraging.team.in_process import agents_acting_on, run_local_team
    from social_foraging.team.plan import prepare_team
    plan = prepare_team(replace(options, trials=1), say=lambda _line: None)
    shutil.rmtree(plan.run_dir, ignore_errors=True)
    agents = agents_acting_on(plan.scenario, plan.policy, options.seed)
    started = time.perf_counter()
    run = run_local_team(plan.scenario, plan.placement, agents, 1, options.control_period, options.physics_dt,
                         options.trial_timeout, max_ticks=ticks)
    return run.ticks * options.control_period / (time.perf_counter() - started)


def _team_round(runs: _SizeRuns, options: TeamOptions, record: bool, bags: Path, round_index: int) -> str:
    """One team run of the round, recorder off or on; its figures appended to ``runs``."""
    bag = bags / f"m{runs.m}_round{round_index}.mcap"
    with _PeakMemory() as memory:
        result, _ = _run(replace(options, record=record, bag=bag if record else None), complete=False)
    cpu = _stepping_cpu(memory, result)
    bag.unlink(missing_ok=True)
    Path(f"{bag}.index").unlink(missing_ok=True)
    shutil.rmtree(result.run_dir, ignore_errors=True)
    rtf = result.real_time_factor
    (runs.on if record else runs.off).append(rtf)
    (runs.cpu_on if record else runs.cpu_off).append(cpu / result.sim_seconds)
    if record:
        runs.memory_on.append(memory.peak_kb / 1024.0)
        runs.startup_on.append(result.startup_seconds)
    else:
        runs.team_ticks.append(round(result.sim_seconds / options.control_period))
    return (f"recorder {'on' if record else 'off'} {rtf:.1f}x ({cpu / result.sim_seconds:.2f} CPU s/sim s, "
            f"{memory.peak_kb / 1024:.0f} MB, start-up {result.startup_seconds:.1f} s)")


def _stepping_cpu(memory: _PeakMemory, result: TeamResult) -> float:
    """CPU s of the team's processes while the world stepped (start-up and shutdown left out)."""
    from social_foraging.team.report import read_json
    started = (read_json(result.run_dir / "world.json") or {}).get("stepping_started_at", 0.0)
    return memory.stepping_cpu(started)


def _ceiling_round(runs: _SizeRuns, options: TeamOptions, bags: Path, round_index: int) -> None:
    """The floor, the team off and on, and the in-process team, at one size, one after the other."""
    parts = []
    runs.floor.append(_floor_rtf(runs.m, runs.ticks, runs.per_process, options.control_period))
    parts.append(f"floor {runs.floor[-1]:.1f}x")
    for record in (False, True):
        parts.append(_team_round(runs, options, record, bags, round_index))
    runs.local.append(_local_rtf(options, runs.ticks))
    parts.append(f"in-process {runs.local[-1]:.1f}x")
    print(f"m={runs.m} round {round_index}: " + ", ".join(parts), flush=True)


def _ceiling_table(sizes: list[_SizeRuns]) -> None:
    """The medians (min-max) of every size, then the line to quote."""
    print("| robots | per process | ticks per round | RTF (recorder off) | floor RTF | ratio | serial bound "
          "| RTF (recorder on) | on/off | in-process RTF | team CPU s per sim s (off / on) | peak memory (on) "
          "| start-up (on) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in sizes:
        print(f"| {r.m} | {r.per_process} | {statistics.median(r.team_ticks):.0f} | {_spread(r.off)} | "
              f"{_spread(r.floor)} | {_spread(r.floor_ratios(), 2)} | {_spread(r.serial_bounds(), 2)} | "
              f"{_spread(r.on)} | {_spread(r.recorder_ratios(), 2)} | {_spread(r.local)} | "
              f"{statistics.median(r.cpu_off):.2f} / "
              f"{statistics.median(r.cpu_on):.2f} | {statistics.median(r.memory_on) / 1024:.2f} GB | "
              f"{statistics.median(r.startup_on):.1f} s |")
    print("floor ratio: " + " ".join(f"m={r.m} {statistics.median(r.floor_ratios()):.2f}" for r in sizes)
          + "; recorder on/off: " + " ".join(f"m={r.m} {statistics.median(r.recorder_ratios()):.2f}" for r in sizes))


def _ceiling(args, options: TeamOptions) -> int:
    """The team against its lockstep floor, recorder off and on, and the in-process bound, per size."""
    from social_foraging.team.placement import default_robots_per_process
    from social_foraging.team.processes import claim_domain
    ticks = args.ticks or [DEFAULT_CEILING_TICKS.get(m, 400) for m in args.robots]
    if len(ticks) != len(args.robots) or min(ticks) < 1:
        raise InputError("command line", "--ticks", "give one tick count >= 1 per team size")
    sizes = []
    with tempfile.TemporaryDirectory(prefix="bench_team_") as bags:
        for m, size_ticks in zip(args.robots, ticks):
            per_process = args.robots_per_process or default_robots_per_process(m)
            runs = _SizeRuns(m, per_process, size_ticks)
            sized = replace(options, scenario="scenario_2" if m == 5 else f"team_{m}", trials=1,
                            robots_per_process=per_process, trial_timeout=size_ticks * options.control_period)
            domain, lock = claim_domain(None, say=lambda _line: None)     # the floor's, while this size runs
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            try:
                for round_index in range(1, args.rounds + 1):
                    _ceiling_round(runs, sized, Path(bags), round_index)
            finally:
                lock.close()
            sizes.append(runs)
    _ceiling_table(sizes)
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
    parser.add_argument("--robots-per-process", type=int, default=0,
                        help="robot nodes per process (default: run_team's choice for the team's size)")
    parser.add_argument("--plot", type=Path, help="PNG of the sweep")
    parser.add_argument("--floor", action="store_true",
                        help="with --robots: the team against its lockstep floor, recorder off and on, R rounds")
    parser.add_argument("--ticks", type=lambda text: [int(v) for v in text.split(",")],
                        help="with --floor: ticks per round, one per team size (default 800 at 5, 600 at 20, 400 else); "
                             "without: each trial cut at that many ticks")
    args = parser.parse_args()
    options = TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, record=args.record,
                          control_period=args.control_period, executor=args.executor,
                          robots_per_process=args.robots_per_process, progress=False)
    if args.robots and args.floor:
        print(f"the team against its lockstep floor: m = {', '.join(map(str, args.robots))}, lockstep, tick "
              f"{args.control_period:g} s, {args.rounds} rounds", flush=True)
        return _ceiling(args, options)
    print(f"scenario: {args.scenario.name}, lockstep, tick {args.control_period:g} s, {args.trials} trials, "
          f"recorder {'on' if args.record else 'off'}", flush=True)
    if args.robots:
        return _sweep(args, options)
    if args.ticks and not args.robots:
        options = replace(options, trial_timeout=args.ticks[0] * args.control_period)
    if args.compare is None:
        with _PeakMemory() as memory:
            result, cpu = _run(options, complete=not args.ticks)
        print(f"executor: {args.executor}")
        print(f"sim seconds: {result.sim_seconds:.1f}")
        print(f"wall seconds: {result.wall_seconds:.1f}")
        print(f"CPU seconds of the team's processes (start-up included): {cpu:.1f}")
        print(f"CPU seconds of the team's processes while the world stepped: {_stepping_cpu(memory, result):.1f}")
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
