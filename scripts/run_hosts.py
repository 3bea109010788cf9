#!/usr/bin/env python3
"""Run the team across simulated hosts: Linux network namespaces joined by a bridge (needs root).

    python scripts/run_hosts.py --hosts N [--loss PERCENT] [--rate RATE] [run_team options]

Host 0 runs world_sim and the recorder, hosts 1..N-1 the robots; DDS discovers across the bridge
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``) over UDPv4 only. ``--loss P`` drops P % of the packets each
host sends (nftables), ``--rate`` limits every host link (tc tbf, e.g. ``10mbit``). Prints each host's
traffic, then run_team's per-trial table and last ``real-time factor: <x>``. The namespaces, links
and processes are removed at the end, after Ctrl-C, a crash, or (by the reaper) a SIGKILL.
Exit code 0 only when every trial completed; 2 for bad input or a missing tool (before anything starts).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from social_foraging.core.refcounts import use_plain_refcounts  # noqa: E402
from social_foraging.errors import InputError, fail, run_cli  # noqa: E402
from social_foraging.experiments.atomic_write import write_text_atomic  # noqa: E402
from social_foraging.hosts import NetworkError, SimulatedHosts, check_rate, missing_tools  # noqa: E402
from social_foraging.team_cli import add_team_arguments, team_options  # noqa: E402
from social_foraging.team_run import RUNS_DIR, format_report, robot_process_groups, run_team, validate  # noqa: E402


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, like every other bad input
        raise InputError("command line", "", message)


def parse(argv: list[str]) -> argparse.Namespace:
    """The command line: the network's options, then run_team's."""
    parser = _Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hosts", type=int, default=3, help="simulated hosts: 1 for the world, the rest for robots")
    parser.add_argument("--loss", type=int, default=0, help="percent of packets each host link drops (nftables)")
    parser.add_argument("--rate", help="rate limit of every host link, a tc rate such as 10mbit (tbf)")
    add_team_arguments(parser)
    args = parser.parse_args(argv)
    if args.hosts < 2:
        raise InputError("command line", "--hosts", "must be >= 2 (one for the world, one or more for robots)")
    if not 0 <= args.loss <= 100:
        raise InputError("command line", "--loss", "must be a percentage in 0..100")
    if args.rate is not None:
        check_rate(args.rate)
    return args


def _stop_on_sigterm(signum, _frame):
    raise KeyboardInterrupt   # the network is removed on the way out, as after Ctrl-C


def main() -> int:
    """Check the inputs and the machine, build the network, run the team on it, print, remove the network."""
    use_plain_refcounts()
    args = parse(sys.argv[1:])
    options = team_options(args)
    scenario = validate(options)
    robots = [r.id for r in scenario.robots]
    if args.hosts - 1 > len(robots):
        raise InputError("command line", "--hosts", f"at most {len(robots) + 1} for {len(robots)} robots")
    missing = missing_tools(args.loss, args.rate)
    if missing is not None:
        fail(missing)
    if options.run_dir is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        options.run_dir = RUNS_DIR / f"{scenario.name}_seed{options.seed}_{stamp}_hosts{args.hosts}"
    Path(options.run_dir).mkdir(parents=True, exist_ok=True)
    processes = {"world_sim": [], **({"recorder": []} if options.record else {}),
                 **robot_process_groups(robots, options.robots_per_process)}
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        with SimulatedHosts(args.hosts, processes, args.loss, args.rate) as network:
            description = network.describe()
            write_text_atomic(Path(options.run_dir) / "hosts.json", json.dumps(description, indent=1))
            result = run_team(options, launcher=network)
            description["traffic"] = network.traffic()
            write_text_atomic(Path(options.run_dir) / "hosts.json", json.dumps(description, indent=1))
    except KeyboardInterrupt:
        print("problem: interrupted while building the network (removed)")
        return 1
    except NetworkError as exc:
        fail(f"cannot build the simulated hosts: {exc}")
    for host in description["hosts"]:
        traffic = description["traffic"][host["index"]]
        print(f"host {host['index']} ({host['address']}, {', '.join(host['processes'])}): sent "
              f"{traffic['tx_bytes'] / 1e6:.1f} MB, received {traffic['rx_bytes'] / 1e6:.1f} MB")
    extras = [f"loss {args.loss} %"] if args.loss else []
    extras += [f"rate {args.rate}"] if args.rate else []
    print(f"{args.hosts} hosts over a bridge, UDPv4 only" + (f", {', '.join(extras)}" if extras else ""))
    print(format_report(result, scenario))
    return 0 if result.all_completed else 1


if __name__ == "__main__":
    run_cli(main)
