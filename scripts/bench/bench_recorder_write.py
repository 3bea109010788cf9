#!/usr/bin/env python3
"""Benchmark: the recorder's per-message path (log time, bag write, loss ledger), checkout A against B.

    python scripts/bench/bench_recorder_write.py --bag BAG [--a HEAD~1] [--rounds 5]

Each round runs one fresh process per checkout, alternating, with that checkout's ``src/`` first on
PYTHONPATH (A: a git revision unpacked with ``git archive``; B: this working tree). A process starts rclpy,
makes the recorder node (sim time, a bag in a temporary directory), registers the topics of ``--bag`` and
times handing every message of ``--bag`` to the recorder as a raw take does (``Recorder._write``, with each
message's publish time and sequence number, one publisher gid per topic). No DDS traffic: only the work the
recorder does per message. ``--bag`` is a team's bag, e.g. from
``python scripts/run_team.py --scenario team_20 --trials 1 --bag bags/team_20.mcap``.

Printed per round: microseconds of CPU per message of A and B; then their medians (min-max) and the median
of the per-round ratios ``B/A``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_in_process import THIS_CHECKOUT, unpack   # this folder is first on sys.path for a script
from social_foraging.errors import InputError, run_cli

# Runs in a fresh process with a checkout's src/ first on PYTHONPATH; only APIs both checkouts share.
WORKER = r"""
import json, sys, tempfile, time
from pathlib import Path
import rclpy
from rclpy.parameter import Parameter
from mcap.reader import make_reader
from social_foraging.bag.writer import TopicInfo
from social_foraging.nodes.recorder import Recorder
bag = sys.argv[1]
with open(bag, "rb") as f:
    reader = make_reader(f)
    topics = {channel.topic: schema.name for channel in reader.get_summary().channels.values()
              for schema in [reader.get_summary().schemas[channel.schema_id]]}
    messages = [(channel.topic, message.data, message.publish_time, message.sequence)
                for _schema, channel, message in reader.iter_messages()]
gids = {topic: bytes([k % 256]) * 16 for k, topic in enumerate(topics)}
with tempfile.TemporaryDirectory() as scratch:
    rclpy.init(args=["--ros-args", "-p", f"bag_path:={scratch}/bench.mcap", "-p", "use_sim_time:=true"])
    recorder = Recorder()
    for topic, type_name in topics.items():
        recorder._writer.add_topic(TopicInfo(topic, type_name))
        recorder._loss.add_topic(topic)
    infos = [(topic, data, {"source_timestamp": publish, "received_timestamp": publish,
                            "publication_sequence_number": sequence, "publisher_gid": gids[topic]})
             for topic, data, publish, sequence in messages]
    cpu = time.process_time()
    for topic, data, info in infos:
        recorder._write(topic, data, info, False)
    cpu = time.process_time() - cpu
    recorder.close()
    recorder.destroy_node()
    rclpy.try_shutdown()
print(json.dumps({"messages": len(infos), "us_per_message": cpu / len(infos) * 1e6}))
"""


def run_once(root: Path, bag: Path) -> float:
    """One fresh process of checkout ``root``: microseconds of CPU per message."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(root / "src"), os.environ.get("PYTHONPATH"))
                                                       if p)}
    done = subprocess.run([sys.executable, "-c", WORKER, str(bag)], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"{root}: worker failed: {done.stderr.strip().splitlines()[-3:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])["us_per_message"]


def main() -> int:
    """Alternate A and B for the rounds; print each round and the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bag", type=Path, required=True, help="a team's bag whose messages are written")
    parser.add_argument("--a", default="HEAD~1", help="git revision of A (default HEAD~1)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds (default 5)")
    args = parser.parse_args()
    if not args.bag.is_file():
        raise InputError(str(args.bag), "--bag", "no such file")
    if args.rounds < 1:
        raise InputError("command line", "--rounds", f"must be >= 1, got {args.rounds}")
    a_us, b_us = [], []
    with tempfile.TemporaryDirectory() as scratch:
        a_root = unpack(args.a, Path(scratch))
        for k in range(args.rounds):
            a_us.append(run_once(a_root, args.bag))
            b_us.append(run_once(THIS_CHECKOUT, args.bag))
            print(f"round {k + 1}: A {a_us[-1]:.2f} us, B {b_us[-1]:.2f} us CPU per message", flush=True)
    ratios = [b / a for a, b in zip(a_us, b_us)]
    for name, values in (("A", a_us), ("B", b_us)):
        print(f"{name}: {statistics.median(values):.2f} us per message ({min(values):.2f}-{max(values):.2f})")
    print(f"B/A: {statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})")
    return 0


if __name__ == "__main__":
    run_cli(main)
