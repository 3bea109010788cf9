#!/usr/bin/env python3
"""Profile: where a lockstep team's time goes, per robot per tick (not a timed test; py-spy, from the lock).

    python scripts/bench/profile_team.py [--scenario team_20] [--no-record] [--seconds 5] [--trials 2]

Runs the team as run_team does (its defaults for the size), and once the world steps samples one robot
process, world_sim and the recorder with py-spy (``--nonblocking``, 200 Hz) for ``--seconds``. Each sample
goes to the first part of its process's list whose function is on the stack: a robot's publish, agent,
entity list, pose snapshot, building its messages, the rest of its tick, and the executor (rclpy's take,
the message's conversion to Python, the wake-up); the world's publish, physics, markers, building the
frame, acks and executor; the recorder's wait set, takes, writes. A sample is a thread on a core or
waiting for one, so a publish that wakes a reader on a busy machine counts the time the woken reader
holds the core. Printed per process: its CPU (all threads, and the main thread) and its involuntary
context switches per robot per tick (per tick for the world and the recorder), from /proc over the same
window; per part: the share of the samples and the sampled microseconds per robot per tick (samples /
rate / ticks in the window / robots of the process). Last ``profile: <kind> <us> us CPU per ...``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from social_foraging.errors import InputError, run_cli

RATE = 200   # py-spy samples per second
PARTS = {    # process kind -> (part, function on the stack), first match wins
    "robot": [("publish", "Publisher.publish"), ("agent", "RobotAgent.step"), ("entity list", "_on_entities"),
              ("pose snapshot", "_take_snapshot"), ("build messages", "RobotNode._publish"),
              ("build messages", "step_ack_cdr"), ("rest of the tick", "RobotNode._on_tick")],
    "world_sim": [("publish", "Publisher.publish"), ("physics", "WorldSequencer.advance"),
                  ("markers", "WorldSim._markers"), ("build frame", "WorldSim._publish_frame"),
                  ("acks", "WorldSim._on_ack")],
    "recorder": [("wait set", "TakingSpinner._wait"), ("take", "_SerializedTake.__call__"),
                 ("write", "Recorder._write")],
}
OTHER = "executor (take, to Python, wake-up)"


def _pids(scratch: str) -> dict[str, tuple[int, int]]:
    """kind -> (pid, robots in it) of the first robot process, world_sim and the recorder of the run whose
    files are under ``scratch``, from /proc."""
    found: dict[str, tuple[int, int]] = {}
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as handle:
                argv = handle.read().decode(errors="replace").split("\0")
        except OSError:
            continue
        if scratch not in " ".join(argv):
            continue
        for kind in PARTS:
            if f"social_foraging.nodes.{kind}" in argv and kind not in found:
                robots = len(argv[argv.index("--robots") + 1].split(",")) if "--robots" in argv else 1
                found[kind] = (int(entry), robots if kind == "robot" else 1)
    return found


def _wait_for_stepping(scratch: str, run_dir: Path, team: subprocess.Popen,
                       timeout: float = 180.0) -> dict[str, tuple[int, int]]:
    """The run's processes once every robot logged that it is ready (the world steps a moment later)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and team.poll() is None:
        pids = _pids(scratch)
        robots = _robots_of(run_dir)
        if robots and "world_sim" in pids and sum(
                log.read_text(encoding="utf-8", errors="replace").count(") ready") for log in
                run_dir.glob("robot*.log")) >= robots:
            return pids
        time.sleep(0.2)
    raise SystemExit("profile_team: the robots did not all start")


def _robots_of(run_dir: Path) -> int:
    """The team's size, from its parameter file (0 while it is not written)."""
    try:
        return sum(1 for line in (run_dir / "team_params.yaml").read_text(encoding="utf-8").splitlines()
                   if line.startswith("/robot_"))
    except OSError:
        return 0


def _parts(kind: str, raw: Path) -> Counter:
    """Samples per part of one py-spy raw (collapsed stacks) file."""
    counts: Counter = Counter()
    for line in raw.read_text(encoding="utf-8").splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack:
            continue
        part = next((name for name, function in PARTS[kind] if f"{function} (" in stack), OTHER)
        counts[part] += int(count)
    return counts


def _cpu(pid: int) -> tuple[float, float, int]:
    """(CPU s of the process's main thread, of all its threads, its involuntary context switches so far)."""
    main, total = 0.0, 0.0
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat", encoding="utf-8") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        seconds = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        total += seconds
        main += seconds if int(tid) == pid else 0.0
    with open(f"/proc/{pid}/status", encoding="utf-8") as handle:
        switches = next(int(line.split(":")[1]) for line in handle if line.startswith("nonvoluntary_ctxt_switches"))
    return main, total, switches


def _sample(pids: dict[str, tuple[int, int]], seconds: int, out: Path) -> tuple[dict[str, Path], dict]:
    """py-spy on each process for ``seconds``; kind -> its raw file (the ones written), and kind -> the
    (main thread CPU s, all threads' CPU s, involuntary context switches) of the window."""
    before = {kind: _cpu(pid) for kind, (pid, _) in pids.items()}
    spies = {kind: subprocess.Popen(["py-spy", "record", "--nonblocking", "-r", str(RATE), "-d", str(round(seconds)),
                                     "-f", "raw", "-o", str(out / f"{kind}.txt"), "--pid", str(pid)],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for kind, (pid, _) in pids.items()}
    for spy in spies.values():
        spy.wait()
    try:
        used = {kind: tuple(b - a for a, b in zip(before[kind], _cpu(pid))) for kind, (pid, _) in pids.items()}
    except OSError:         # a process ended within the window: the team finished before the sampling did
        raise SystemExit("profile_team: the run ended before it was sampled (try --trials more)") from None
    return {kind: out / f"{kind}.txt" for kind in spies if (out / f"{kind}.txt").exists()}, used


def _ticks_per_second(world_log: Path) -> float:
    """Ticks per wall second of the run, from the world's trial lines (``... in X s sim (Y s wall)``)."""
    import re
    sims, walls = 0.0, 0.0
    for match in re.finditer(r"in ([\d.]+) s sim \(([\d.]+) s wall\)", world_log.read_text(encoding="utf-8")):
        sims, walls = sims + float(match.group(1)), walls + float(match.group(2))
    return sims / walls / 0.25 if walls else 0.0


def main() -> int:
    """Run the team, sample its processes, print the parts per robot per tick."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="team_20", help="shipped scenario name or YAML (default team_20)")
    parser.add_argument("--trials", type=int, default=2, help="trials of the run (long enough to sample)")
    parser.add_argument("--seconds", type=int, default=5, help="wall s sampled once the world steps")
    parser.add_argument("--warm-up", type=float, default=2.0, help="wall s from the world's first steps to the sampling")
    parser.add_argument("--no-record", action="store_true", help="without the recorder")
    args = parser.parse_args()
    if shutil.which("py-spy") is None:
        raise InputError("PATH", "py-spy", "not found: make setup installs it (requirements.lock), or pip install py-spy==0.4.4")
    with tempfile.TemporaryDirectory(prefix="profile_team_") as scratch:
        run_dir, out = Path(scratch) / "run", Path(scratch)
        team = subprocess.Popen([sys.executable, str(Path(__file__).resolve().parents[1] / "run_team.py"),
                                 "--scenario", args.scenario, "--trials", str(args.trials), "--no-progress",
                                 "--run-dir", str(run_dir), "--bag", str(Path(scratch) / "bag.mcap"),
                                 *(["--no-record"] if args.no_record else [])],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        pids = _wait_for_stepping(scratch, run_dir, team)
        time.sleep(args.warm_up)
        files, used = _sample(pids, args.seconds, out)
        output, _ = team.communicate()
        rate = _ticks_per_second(run_dir / "world_sim.log")
        if team.returncode != 0 or not files or rate <= 0:
            print(output, file=sys.stderr)
            raise SystemExit("profile_team: the run failed or ended before it was sampled (try --trials more)")
        print(f"scenario {args.scenario}, recorder {'off' if args.no_record else 'on'}, {rate:.1f} ticks/s over "
              f"the run, {args.seconds:g} s sampled at {RATE} Hz")
        summary = []
        for kind, raw in files.items():
            counts = _parts(kind, raw)
            total = sum(counts.values())
            robots = pids[kind][1]
            per_tick = 1e6 / RATE / (rate * args.seconds) / robots
            unit = "robot per tick" if kind == "robot" else "tick"
            main, cpu, switches = used[kind]
            print(f"{kind}{f' ({robots} robots)' if kind == 'robot' else ''}: {total} samples; CPU "
                  f"{cpu * 1e6 / (rate * args.seconds) / robots:.0f} us per {unit} (main thread "
                  f"{main * 1e6 / (rate * args.seconds) / robots:.0f} us), "
                  f"{switches / (rate * args.seconds) / robots:.1f} involuntary context switches per {unit}")
            for part, count in counts.most_common():
                print(f"  {part:38s} {100 * count / total:5.1f} %  {count * per_tick:7.1f} us sampled per {unit}")
            summary.append(f"{kind} {cpu * 1e6 / (rate * args.seconds) / robots:.0f} us CPU per {unit}")
        print("profile: " + "; ".join(summary))
    return 0


if __name__ == "__main__":
    run_cli(main)
