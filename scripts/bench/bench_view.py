#!/usr/bin/env python3
"""Benchmark: what the live view costs the lockstep team (not a timed test).

    python scripts/bench/bench_view.py [--scenario scenario_2] [--trials 2] [--rounds 3] [--no-record]

Runs the team (5 robots on scenario 2, recorder on, as run_team does by default) R times in each of
three variants, alternating within each round: without the view; with ``--view`` and no client; with
``--view`` and a Foxglove WebSocket client subscribed to every channel (the scene and every record),
reading all it is sent. Prints each run's real-time factor (and, with the view, the view process's share
of the CPU seconds the team's processes used while the world stepped, sampled from /proc every 0.2 s),
then the mean per variant and the ratio of each view variant's mean to the no-view mean (1.00 = free;
the target is at least 0.90).
"""

from __future__ import annotations

import argparse
import json
import socket
import os
import statistics
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path

from social_foraging.errors import run_cli
from social_foraging.team.options import DEFAULT_SCENARIO, TeamOptions
from social_foraging.team.run import run_team

VARIANTS = ("no view", "view, no client", "view, a client watching")


class Watcher:
    """A Foxglove WebSocket client in a thread: subscribes to every channel advertised and reads all."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.messages = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _connect(self):
        from websockets.sync.client import connect
        while not self._stop.is_set():
            try:
                return connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"], open_timeout=2,
                               legacy=True)
            except OSError:
                time.sleep(0.2)
        return None

    def _run(self) -> None:
        socket_ = self._connect()
        if socket_ is None:
            return
        subscribed = 0
        with socket_:
            while not self._stop.is_set():
                try:
                    data = socket_.recv(timeout=0.5)
                except TimeoutError:
                    continue
                except Exception:       # noqa: BLE001 - the server went away with the team
                    return
                if isinstance(data, str):
                    message = json.loads(data)
                    if message["op"] == "advertise":
                        subscriptions = [{"id": subscribed + k + 1, "channelId": c["id"]}
                                         for k, c in enumerate(message["channels"])]
                        subscribed += len(subscriptions)
                        socket_.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
                elif data[0] == 1:
                    self.messages += 1

    def stop(self) -> int:
        """Stop reading; the messages read."""
        self._stop.set()
        self._thread.join(timeout=5)
        return self.messages


class CpuSampler:
    """The CPU seconds of each of a run's processes (``processes.json``), sampled in a thread, and their
    increase while the world stepped (from ``world.json``'s ``stepping_started_at`` to the end)."""

    def __init__(self, run_dir: Path, period: float = 0.2) -> None:
        self.run_dir = run_dir
        self.samples: list[tuple[float, dict[str, float]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period,), daemon=True)
        self._thread.start()

    def _run(self, period: float) -> None:
        ticks = os.sysconf("SC_CLK_TCK")
        latest: dict[str, float] = {}
        while not self._stop.wait(period):
            try:
                pids = json.loads((self.run_dir / "processes.json").read_text())["pids"]
            except (OSError, ValueError, KeyError):
                continue
            for name, pid in pids.items():
                try:
                    with open(f"/proc/{pid}/stat", encoding="ascii") as handle:
                        fields = handle.read().rsplit(")", 1)[1].split()
                    latest[name] = (int(fields[11]) + int(fields[12])) / ticks
                except OSError:
                    pass               # exited: its last sample stands
            self.samples.append((time.time(), dict(latest)))

    def stepping_share(self, name: str) -> float:
        """Process ``name``'s share of the team's CPU seconds while the world stepped."""
        self._stop.set()
        self._thread.join()
        started = json.loads((self.run_dir / "world.json").read_text())["stepping_started_at"]
        before = next((c for t, c in reversed(self.samples) if t <= started), {})
        after = self.samples[-1][1]
        used = {k: v - before.get(k, 0.0) for k, v in after.items()}
        return used.get(name, 0.0) / sum(used.values())


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _run(options: TeamOptions, variant: str) -> tuple[float, float, int]:
    """One team run of the variant: its real-time factor, the view's CPU share and the messages a watcher read."""
    with tempfile.TemporaryDirectory(prefix="bench_view_") as scratch:
        run_dir = Path(scratch)
        options = replace(options, run_dir=run_dir)
        if variant == VARIANTS[0]:
            result, share, read = run_team(options, say=lambda _line: None), 0.0, 0
        else:
            port = _free_port()
            watcher = Watcher(port) if variant == VARIANTS[2] else None
            sampler = CpuSampler(run_dir)
            result = run_team(replace(options, view=port), say=lambda _line: None)
            share = sampler.stepping_share("view")
            read = watcher.stop() if watcher is not None else 0
        if not result.all_completed:
            raise SystemExit(f"bench_view: a trial did not complete (run directory {result.run_dir})")
    return result.real_time_factor, share, read


def main() -> int:
    """Alternate the three variants for the rounds asked; print the factors and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO)
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-record", action="store_true", help="without the recorder")
    args = parser.parse_args()
    options = TeamOptions(scenario=args.scenario, trials=args.trials, seed=args.seed, record=not args.no_record,
                          progress=False)
    print(f"scenario: {args.scenario}, lockstep, {args.trials} trials per run, recorder "
          f"{'off' if args.no_record else 'on'}, {args.rounds} rounds", flush=True)
    factors: dict[str, list[float]] = {v: [] for v in VARIANTS}
    shares: dict[str, list[float]] = {v: [] for v in VARIANTS[1:]}
    for round_index in range(1, args.rounds + 1):
        line = []
        for variant in VARIANTS:
            factor, share, read = _run(options, variant)
            factors[variant].append(factor)
            note = [f"view {100 * share:.1f} % of the team's CPU"] if variant != VARIANTS[0] else []
            note += [f"{read} messages read"] if read else []
            if variant != VARIANTS[0]:
                shares[variant].append(share)
            line.append(f"{variant} {factor:.1f}x" + (f" ({', '.join(note)})" if note else ""))
        print(f"round {round_index}: " + ", ".join(line), flush=True)
    means = {v: statistics.mean(f) for v, f in factors.items()}
    print(f"real-time factor, mean of {args.rounds}: " + ", ".join(f"{v} {m:.1f}x" for v, m in means.items()))
    print("the view's share of the team's CPU while stepping, mean: " + ", ".join(
        f"{v} {100 * statistics.mean(s):.1f} %" for v, s in shares.items()))
    for variant in VARIANTS[1:]:
        print(f"ratio ({variant} / no view): {means[variant] / means[VARIANTS[0]]:.2f}")
    return 0


if __name__ == "__main__":
    run_cli(main, plain_refcounts=True)
