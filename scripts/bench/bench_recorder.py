#!/usr/bin/env python3
"""Recorder throughput on this machine: the highest message rate it records with no drops.

    python scripts/bench_recorder.py [--sizes 100 10000] [--rates 2000 4000 8000 16000]
                                     [--seconds 3] [--topics 4] [--domain-id 59] [--json FILE]

For every payload size and rate (ascending), the recorder node records ``--topics`` topics of
``std_msgs/msg/UInt8MultiArray`` published by this process at that total rate for ``--seconds``
(reliable, depth 1000, so the publisher is never the bottleneck); the recorded counts are
compared with the published ones. Prints per size and rate: achieved msgs/s, MB/s, drops, and the
best drop-free rate. Needs nothing else on the ROS domain (default 59).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from social_foraging.atomic_write import write_text_atomic
from social_foraging.bag.reader import read_bag
from social_foraging.errors import InputError, run_cli


def _recorder(bag: Path, topics: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    listing = "[" + ",".join(topics) + "]"
    with open(log, "wb") as handle:
        return subprocess.Popen(
            [sys.executable, "-m", "social_foraging.nodes.recorder", "--ros-args",
             "-p", f"bag_path:={bag}", "-p", f"topics:={listing}"],
            env=env, stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=30)
    finally:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait(timeout=10)


def run_step(node, size: int, rate: float, seconds: float, topics: int, env: dict[str, str],
             workdir: Path) -> dict:
    """Publish ``rate`` msgs/s of ``size`` bytes for ``seconds`` while recording; count drops."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt8MultiArray

    names = [f"/bench/size_{size}/topic_{k}" for k in range(topics)]
    bag = workdir / f"bench_{size}_{int(rate)}.mcap"
    recorder = _recorder(bag, names, env, workdir / f"recorder_{size}_{int(rate)}.log")
    publishers = [node.create_publisher(UInt8MultiArray, name,
                                        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
                  for name in names]
    try:
        deadline = time.monotonic() + 30
        while any(p.get_subscription_count() == 0 for p in publishers):
            if time.monotonic() > deadline or recorder.poll() is not None:
                raise RuntimeError(f"recorder did not subscribe (see {workdir})")
            time.sleep(0.05)
        time.sleep(1.0)
        message = UInt8MultiArray(data=bytes(size))
        total = int(rate * seconds)
        started = time.monotonic()
        for k in range(total):
            delay = started + k / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            publishers[k % topics].publish(message)
        elapsed = time.monotonic() - started
        time.sleep(1.0)
    finally:
        _stop(recorder)
        for publisher in publishers:
            node.destroy_publisher(publisher)
    contents = read_bag(bag)
    recorded = sum(1 for m in contents.messages if m.topic in names)
    payload = sum(len(m.data) for m in contents.messages if m.topic in names)
    bag.unlink()
    return {"size_bytes": size, "target_rate": rate, "published": total, "recorded": recorded,
            "drops": total - recorded, "msgs_per_s": total / elapsed,
            "mb_per_s": payload / elapsed / 1e6 if recorded == total else None}


def main() -> int:
    """Run every size and rate, print the table and the best drop-free rate per size."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 10000])
    parser.add_argument("--rates", type=float, nargs="+", default=[2000, 4000, 8000, 16000])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--topics", type=int, default=4)
    parser.add_argument("--domain-id", type=int, default=59)
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    if min(args.sizes) <= 0 or min(args.rates) <= 0 or args.seconds <= 0 or args.topics <= 0:
        raise InputError("command line", "--sizes/--rates/--seconds/--topics", "must be positive")

    import rclpy
    from rclpy.node import Node
    from tqdm import tqdm

    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rclpy.init(domain_id=args.domain_id)
    node = Node("bench_publisher")
    results = []
    try:
        with tempfile.TemporaryDirectory() as workdir, tqdm(
                total=len(args.sizes) * len(args.rates), desc="bench", unit="step") as bar:
            for size in args.sizes:
                for rate in sorted(args.rates):
                    results.append(run_step(node, size, rate, args.seconds, args.topics, env,
                                            Path(workdir)))
                    bar.update(1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"{'size B':>7} {'target/s':>9} {'msgs/s':>9} {'MB/s':>7} {'drops':>6}")
    for r in results:
        mb = f"{r['mb_per_s']:.2f}" if r["mb_per_s"] is not None else "-"
        print(f"{r['size_bytes']:>7} {r['target_rate']:>9.0f} {r['msgs_per_s']:>9.0f} {mb:>7} "
              f"{r['drops']:>6}")
    for size in args.sizes:
        clean = [r for r in results if r["size_bytes"] == size and r["drops"] == 0]
        if clean:
            best = max(clean, key=lambda r: r["msgs_per_s"])
            print(f"size {size} B: {best['msgs_per_s']:.0f} msgs/s, {best['mb_per_s']:.2f} MB/s "
                  "with no drops")
        else:
            print(f"size {size} B: drops at every rate tried")
    if args.json:
        write_text_atomic(args.json, json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    run_cli(main)
