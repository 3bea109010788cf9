"""Simulated hosts: Linux network namespaces joined by a bridge, for running the team across a network.

Host 0 runs world_sim and the recorder, hosts 1..N-1 the robots (contiguous runs of robot ids). Each
host is a namespace with one veth link, an address of its own on ``SUBNET`` and a multicast route
(DDS discovery); the links' peers hang on a bridge inside a switch namespace, so nothing of the
machine's own network changes. Optional on every host link: random loss on output through nftables
(``numgen random mod 100 < P drop``: each packet between two hosts leaves exactly one host, so P % of
them are lost) and a token-bucket rate limit (``tc qdisc ... tbf``). Deleting a namespace deletes its
links, bridge, rules and qdiscs with it; the reaper (``nodes/reaper.py``) deletes them if this process
dies first. The team's processes talk over UDPv4 only: ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` turns Fast
DDS's shared-memory transport off, as between real computers.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from social_foraging.errors import InputError
from social_foraging.resources import lossy_links_profile

SUBNET = "10.77.0"                     # host k is SUBNET.(k+1)/24; each run has a bridge of its own
WORLD_HOST = 0
BRIDGE = "br0"
TBF_BURST = "32kb"                     # bucket size: a few full-size datagrams
TBF_LATENCY = "400ms"                  # how long a packet may queue before tbf drops it
REAPER = Path(__file__).resolve().parents[1] / "nodes" / "reaper.py"
# Discovery across the subnet, UDPv4 only (no shared memory between hosts), and reliability timing
# that repairs a lost datagram in tens of milliseconds (the profile file says why).
ACROSS_HOSTS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
                    "FASTRTPS_DEFAULT_PROFILES_FILE": str(lossy_links_profile())}


def missing_tools(loss: int, rate: str | None) -> str | None:
    """The one line naming what this machine lacks for simulated hosts, or None."""
    if os.geteuid() != 0:
        return "simulated hosts need root (network namespaces): run as root"
    needed = [("ip", "iproute2")] + ([("nft", "nftables")] if loss else []) + ([("tc", "iproute2")] if rate else [])
    for tool, package in needed:
        if shutil.which(tool) is None:
            return f"{tool} not found: install {package}"
    return None


def host_of_robots(robot_ids: list[int], hosts: int) -> dict[int, int]:
    """Robot id -> its host (1..hosts-1), in contiguous runs as even as they come."""
    robot_hosts = hosts - 1
    per_host, extra = divmod(len(robot_ids), robot_hosts)
    placement, start = {}, 0
    for host in range(1, hosts):
        count = per_host + (1 if host <= extra else 0)
        for rid in robot_ids[start:start + count]:
            placement[rid] = host
        start += count
    return placement


class NetworkError(OSError):
    """A command that builds or changes the simulated network failed (the kernel lacks a feature, say)."""


def _ip(*args: str) -> None:
    completed = subprocess.run(["ip", *args], capture_output=True, text=True)
    if completed.returncode != 0:
        raise NetworkError(f"ip {' '.join(args)}: {completed.stderr.strip()}")


def _in(namespace: str, argv: list[str], stdin: str | None = None) -> None:
    completed = subprocess.run(["ip", "netns", "exec", namespace, *argv], input=stdin, capture_output=True, text=True)
    if completed.returncode != 0:
        raise NetworkError(f"{' '.join(argv)} in {namespace}: {completed.stderr.strip()}")


@dataclass
class Host:
    """One simulated host: its namespace, link and address."""

    index: int
    namespace: str
    link: str
    address: str
    processes: list[str] = field(default_factory=list)


class SimulatedHosts:
    """The network of simulated hosts of one run, and where each of the team's processes runs on it.

    A context manager: entering builds the network, leaving removes it (whatever happened inside).
    """

    def __init__(self, hosts: int, processes: dict[str, list[int]], loss: int = 0, rate: str | None = None,
                 run_id: str | None = None) -> None:
        """``processes``: each process of the team and the robot ids it runs (none: world_sim, the recorder,
        which go on host 0; a robot process goes on the host of its first robot)."""
        self.run_id = run_id or f"sf{secrets.token_hex(3)}"   # unique names: parallel runs never collide
        self.loss = loss
        self.rate = rate
        self.switch = f"{self.run_id}-switch"
        self.hosts = [Host(k, f"{self.run_id}-host{k}", f"{self.run_id}h{k}", f"{SUBNET}.{k + 1}")
                      for k in range(hosts)]
        self.env = dict(ACROSS_HOSTS_ENV)
        robot_host = host_of_robots(sorted(r for ids in processes.values() for r in ids), hosts)
        self.host_of = {name: robot_host[ids[0]] if ids else WORLD_HOST for name, ids in processes.items()}
        for name, host in self.host_of.items():
            self.hosts[host].processes.append(name)
        self._namespaces: list[str] = []
        self._reaper: subprocess.Popen | None = None

    def command(self, name: str, argv: list[str]) -> list[str]:
        """``argv`` run inside the namespace of the host of process ``name`` (the pid stays the process's)."""
        return ["ip", "netns", "exec", self.hosts[self.host_of[name]].namespace, *argv]

    def __enter__(self) -> "SimulatedHosts":
        self._start_reaper()
        try:
            self._build()
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.remove()

    # -- building ----------------------------------------------------------------------------------
    def _add_namespace(self, name: str) -> None:
        self._reaper_pipe.write(f"netns {name}\n")      # before it exists: the reaper never misses one
        _ip("netns", "add", name)
        self._namespaces.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def _build(self) -> None:
        self._add_namespace(self.switch)
        # No IGMP snooping: the bridge floods DDS's discovery multicast to every host, as a plain switch does.
        _ip("-n", self.switch, "link", "add", BRIDGE, "type", "bridge", "mcast_snooping", "0")
        _ip("-n", self.switch, "link", "set", BRIDGE, "up")
        for host in self.hosts:
            self._add_namespace(host.namespace)
            port = f"{self.run_id}p{host.index}"
            _ip("link", "add", host.link, "netns", host.namespace, "type", "veth", "peer", "name", port,
                "netns", self.switch)
            _ip("-n", self.switch, "link", "set", port, "master", BRIDGE, "up")
            _ip("-n", host.namespace, "addr", "add", f"{host.address}/24", "dev", host.link)
            _ip("-n", host.namespace, "link", "set", host.link, "up")
            _ip("-n", host.namespace, "route", "add", "224.0.0.0/4", "dev", host.link)
            if self.loss:
                _in(host.namespace, ["nft", "-f", "-"], self._loss_rules(host))
            if self.rate:
                _in(host.namespace, ["tc", "qdisc", "add", "dev", host.link, "root", "tbf", "rate", self.rate,
                                     "burst", TBF_BURST, "latency", TBF_LATENCY])

    def _loss_rules(self, host: Host) -> str:
        return (f"table inet social_foraging_loss {{\n chain out {{\n"
                f"  type filter hook output priority 0; policy accept;\n"
                f"  oifname \"{host.link}\" numgen random mod 100 < {self.loss} drop\n }}\n}}\n")

    def _start_reaper(self) -> None:
        # The reaper deletes the namespaces if this process dies before remove() runs (SIGKILL, OOM).
        read_end, write_end = os.pipe()
        self._reaper = subprocess.Popen([sys.executable, "-S", str(REAPER), "0"], stdin=read_end,
                                        stdout=subprocess.DEVNULL, start_new_session=True)
        os.close(read_end)
        self._reaper_pipe = os.fdopen(write_end, "w", buffering=1)

    # -- observing and changing ------------------------------------------------------------------
    def link_down(self, host: int) -> None:
        """Take host ``host``'s link down (its processes keep running, cut off)."""
        _ip("-n", self.hosts[host].namespace, "link", "set", self.hosts[host].link, "down")

    def traffic(self) -> dict[int, dict[str, int]]:
        """Bytes and packets each host's link sent and received so far."""
        counters = {}
        for host in self.hosts:
            completed = subprocess.run(["ip", "-j", "-s", "-n", host.namespace, "link", "show", "dev", host.link],
                                       capture_output=True, text=True)
            stats = json.loads(completed.stdout)[0]["stats64"] if completed.returncode == 0 else {}
            counters[host.index] = {"tx_bytes": stats.get("tx", {}).get("bytes", 0),
                                    "rx_bytes": stats.get("rx", {}).get("bytes", 0),
                                    "tx_packets": stats.get("tx", {}).get("packets", 0),
                                    "tx_dropped": stats.get("tx", {}).get("dropped", 0)}
        return counters

    def describe(self) -> dict:
        """The network as JSON-ready data: per host its namespace, link, address and processes."""
        return {"run_id": self.run_id, "switch": self.switch, "loss_percent": self.loss, "rate": self.rate,
                "env": self.env,
                "hosts": [{"index": h.index, "namespace": h.namespace, "link": h.link, "address": h.address,
                           "processes": h.processes} for h in self.hosts]}

    # -- removing --------------------------------------------------------------------------------
    def remove(self) -> None:
        """Delete every namespace of this run (their links, bridge, rules and qdiscs go with them)."""
        for name in reversed(self._namespaces):
            subprocess.run(["ip", "netns", "del", name], capture_output=True)
        self._namespaces.clear()
        if self._reaper is not None and not self._reaper_pipe.closed:
            try:
                self._reaper_pipe.write("done\n")
                self._reaper_pipe.close()
            except OSError:
                pass
            self._reaper.wait(timeout=10)


def check_rate(rate: str) -> str:
    """A tc rate (``10mbit``, ``500kbit``...) or InputError naming --rate."""
    if not re.fullmatch(r"[0-9]+(\.[0-9]+)?(bit|kbit|mbit|gbit|bps|kbps|mbps|gbps)", rate):
        raise InputError("command line", "--rate", f"{rate!r} is not a rate like 10mbit or 500kbit")
    return rate
