#!/usr/bin/env python3
"""Repair a bag cut short (recorder killed, power lost) into a valid MCAP copy every reader opens.

    python scripts/repair_bag.py BAG [--out TARGET]

Writes TARGET (default ``<BAG stem>.repaired.mcap`` beside BAG) with every complete chunk, the
schemas and channels, the metadata records (every finished trial's among them), a rosbag2 metadata
record and a summary; BAG itself is left as it is, and an existing TARGET is never overwritten. The
index the recorder keeps beside the bag (``BAG.index``) makes the repair a checked copy; without
it the bag is scanned. A whole bag is left alone. Bad input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from social_foraging.bag.repair import repair_bag
from social_foraging.errors import run_cli


def main() -> int:
    """Repair the bag and say what the copy holds."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="the cut MCAP file")
    parser.add_argument("--out", type=Path, help="the copy to write (default <BAG stem>.repaired.mcap)")
    args = parser.parse_args()
    report = repair_bag(args.bag, args.out)
    if report.whole:
        print(f"{args.bag} is whole ({report.describe()}); nothing to repair")
        return 0
    how = "by its index" if report.indexed_units and not report.scanned_units else (
        "by a scan" if not report.indexed_units else "by its index, then a scan")
    print(f"wrote {report.target} ({report.describe()}), found {how}; "
          f"{report.dropped_bytes} bytes after byte {report.kept_bytes} left out: {report.stop}")
    return 0


if __name__ == "__main__":
    run_cli(main)
