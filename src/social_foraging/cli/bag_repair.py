"""``social-foraging bag repair`` (``scripts/repair_bag.py``): a cut bag made whole for every reader."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """Repair a bag cut short (recorder killed, power lost) into a valid MCAP copy every reader opens.

Writes TARGET (default <BAG stem>.repaired.mcap beside BAG) with every complete chunk, the schemas and
channels, the metadata records (every finished trial's among them), a rosbag2 metadata record and a
summary; BAG itself is left as it is, and an existing TARGET is never overwritten. The index the
recorder keeps beside the bag (BAG.index) makes the repair a checked copy; without it the bag is
scanned. A whole bag is left alone. Bad input: one line on stderr, exit code 2."""
EXAMPLE = "social-foraging bag repair bags/run.mcap"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """BAG [--out TARGET]."""
    parser.add_argument("bag", type=Path, help="the cut MCAP file")
    parser.add_argument("--out", type=Path, help="the copy to write (default <BAG stem>.repaired.mcap)")


def run(args: argparse.Namespace) -> int:
    """Repair the bag and say what the copy holds."""
    from social_foraging.bag.repair import repair_bag
    report = repair_bag(args.bag, args.out)
    if report.whole:
        print(f"{args.bag} is whole ({report.describe()}); nothing to repair")
        return 0
    how = "by its index" if report.indexed_units and not report.scanned_units else (
        "by a scan" if not report.indexed_units else "by its index, then a scan")
    print(f"wrote {report.target} ({report.describe()}), found {how}; "
          f"{report.dropped_bytes} bytes after byte {report.kept_bytes} left out: {report.stop}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python scripts/repair_bag.py BAG [--out TARGET]``."""
    from social_foraging.cli import run_command
    return run_command(__name__, "repair_bag.py", argv)
