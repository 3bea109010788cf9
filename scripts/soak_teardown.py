#!/usr/bin/env python3
"""Soak the nodes' DDS teardown: many rclpy processes destroy their nodes at the same instant.

    python scripts/soak_teardown.py [--rounds 40] [--processes 8] [--domain-id 71]

Each round starts ``--processes`` processes on one domain, each a node with 25 publishers and 25
subscriptions on shared topics; once they have discovered each other, all destroy their node at the same
wall-clock instant under ``shutdown.bounded_teardown`` (status 0, a 3 s bound), as a team's processes do
when the world ends its run. Fast DDS 2.14 rarely deadlocks there (once in 800 process exits on a
2-core machine), and the bound then ends the process with status 0. Printed: each exit whose bound fired (its Python stack shows where it
hung), and at the end ``exits: N, bound fired: K, other status: J, still running: H``. Exit 0 when every
process ended with status 0, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from social_foraging.errors import run_cli

CHILD = """
import sys, time, rclpy
from std_msgs.msg import String
from social_foraging.shutdown import bounded_teardown

at, k = float(sys.argv[1]), int(sys.argv[2])
rclpy.init()
node = rclpy.create_node(f"teardown_{k}")
publishers = [node.create_publisher(String, f"/soak_{i}", 10) for i in range(25)]
subscriptions = [node.create_subscription(String, f"/soak_{i}", lambda _m: None, 10) for i in range(25)]
while time.time() < at:
    rclpy.spin_once(node, timeout_sec=0.05)
with bounded_teardown(0, 3.0):
    node.destroy_node()
    rclpy.try_shutdown()
"""
DISCOVERY_S = 4.0     # from the start of a round to the common teardown instant


def main() -> int:
    """Run the rounds and report what ended how."""
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40, help="rounds (default 40)")
    parser.add_argument("--processes", type=int, default=8, help="processes per round (default 8)")
    parser.add_argument("--domain-id", type=int, default=71, help="ROS_DOMAIN_ID (default 71)")
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    fired = other = hung = 0
    for round_index in tqdm(range(args.rounds), desc="rounds", unit="round"):
        at = time.time() + DISCOVERY_S
        children = [subprocess.Popen([sys.executable, "-c", CHILD, str(at), str(k)], env=env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                    for k in range(args.processes)]
        for child in children:
            try:
                _, err = child.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                child.kill()
                child.communicate()
                hung += 1
                continue
            if child.returncode != 0:
                other += 1
                tqdm.write(f"round {round_index}: status {child.returncode}: {err.strip()[-300:]}")
            elif "Timeout" in err:
                fired += 1
                tqdm.write(f"round {round_index}: bound fired, status 0:\n{err.strip()}")
    print(f"exits: {args.rounds * args.processes}, bound fired: {fired}, other status: {other}, still running: {hung}")
    return 0 if other == hung == 0 else 1


if __name__ == "__main__":
    run_cli(main)
