"""``social-foraging hosts`` (``scripts/run_hosts.py``): the team across simulated hosts."""

from __future__ import annotations

import argparse
import json
import signal
import time
from pathlib import Path

from social_foraging.errors import InputError, fail

DESCRIPTION = """Run the team across simulated hosts: Linux network namespaces joined by a bridge (needs root).

Host 0 runs world_sim and the recorder, hosts 1..N-1 the robots; DDS discovers across the bridge
(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET) over UDPv4 only. --loss P drops P % of the packets each host
sends (nftables), --rate limits every host link (tc tbf, e.g. 10mbit). Prints each host's traffic, then
the team's per-trial table and last 'real-time factor: <x>'. The namespaces, links and processes are
removed at the end, after Ctrl-C, a crash, or (by the reaper) a SIGKILL. Exit code 0 only when every
trial completed; 2 for bad input or a missing tool (before anything starts)."""
EXAMPLE = "sudo social-foraging hosts --hosts 3 --trials 2 --loss 2 --rate 10mbit"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The network's options, then the team run's."""
    from social_foraging.team.options import add_team_arguments
    parser.add_argument("--hosts", type=int, default=3, help="simulated hosts: 1 for the world, the rest for robots")
    parser.add_argument("--loss", type=int, default=0, help="percent of packets each host link drops (nftables)")
    parser.add_argument("--rate", help="rate limit of every host link, a tc rate such as 10mbit (tbf)")
    add_team_arguments(parser)


def _check(args: argparse.Namespace) -> None:
    from social_foraging.team.hosts import check_rate
    if args.hosts < 2:
        raise InputError("command line", "--hosts", "must be >= 2 (one for the world, one or more for robots)")
    if not 0 <= args.loss <= 100:
        raise InputError("command line", "--loss", "must be a percentage in 0..100")
    if args.rate is not None:
        check_rate(args.rate)
    if args.view is not None:
        raise InputError("command line", "--view", "not on simulated hosts: watch a team run on this host (run_team --view)")


def _stop_on_sigterm(signum, _frame):
    raise KeyboardInterrupt   # the network is removed on the way out, as after Ctrl-C


def _print_traffic(description: dict, args: argparse.Namespace) -> None:
    for host in description["hosts"]:
        traffic = description["traffic"][host["index"]]
        print(f"host {host['index']} ({host['address']}, {', '.join(host['processes'])}): sent "
              f"{traffic['tx_bytes'] / 1e6:.1f} MB, received {traffic['rx_bytes'] / 1e6:.1f} MB")
    extras = [f"loss {args.loss} %"] if args.loss else []
    extras += [f"rate {args.rate}"] if args.rate else []
    print(f"{args.hosts} hosts over a bridge, UDPv4 only" + (f", {', '.join(extras)}" if extras else ""))


def run(args: argparse.Namespace) -> int:
    """Check the inputs and the machine, build the network, run the team on it, print, remove the network."""
    from social_foraging.team.options import team_options, validate
    _check(args)
    options = team_options(args)
    scenario = validate(options)      # bad input is named before the team's libraries (numba, ROS) load
    robots = [r.id for r in scenario.robots]
    if args.hosts - 1 > len(robots):
        raise InputError("command line", "--hosts", f"at most {len(robots) + 1} for {len(robots)} robots")
    from social_foraging.atomic_write import write_text_atomic
    from social_foraging.team.hosts import NetworkError, SimulatedHosts, missing_tools
    from social_foraging.team.placement import robot_process_groups
    from social_foraging.team.report import format_report
    from social_foraging.team.run import prepare_team, run_team
    missing = missing_tools(args.loss, args.rate)
    if missing is not None:
        fail(missing)
    if options.run_dir is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        options.run_dir = options.results_root() / "team_runs" / f"{scenario.name}_seed{options.seed}_{stamp}_hosts{args.hosts}"
    plan = prepare_team(options)        # the policy and parameter file, before any network exists
    processes = {"world_sim": [], **({"recorder": []} if options.record else {}),
                 **robot_process_groups(robots, options.robots_per_process)}
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        with SimulatedHosts(args.hosts, processes, args.loss, args.rate) as network:
            description = network.describe()
            write_text_atomic(Path(options.run_dir) / "hosts.json", json.dumps(description, indent=1))
            result = run_team(options, launcher=network, plan=plan)
            description["traffic"] = network.traffic()
            write_text_atomic(Path(options.run_dir) / "hosts.json", json.dumps(description, indent=1))
    except KeyboardInterrupt:
        print("problem: interrupted while building the network (removed)")
        return 1
    except NetworkError as exc:
        fail(f"cannot build the simulated hosts: {exc}")
    _print_traffic(description, args)
    print(format_report(result, scenario))
    return 0 if result.all_completed else 1


def main(argv: list[str] | None = None) -> int:
    """``python scripts/run_hosts.py [options]``."""
    from social_foraging.cli import run_command
    return run_command(__name__, "run_hosts.py", argv)
