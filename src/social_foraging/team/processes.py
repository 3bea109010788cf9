"""The team's processes: a ROS domain claimed for the run, the children in one process group with a
reaper beside them, their environment, and the clean-up of what dead DDS processes leave behind.

If the team run itself dies, the reaper (``nodes/reaper.py``) ends every child within
``REAPER_GRACE`` + 1 s, whatever the child is doing.
"""

from __future__ import annotations

import ctypes
import fcntl
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from social_foraging.errors import InputError
from social_foraging.team.placement import Launcher

DOMAIN_RANGE = range(40, 70)           # ids run_team claims by itself (the tests' own: 10-39 and 70-99)
# The RTPS port map (DDSI-RTPS 2.x, 9.6.1.1): a participant's unicast discovery port on a domain.
RTPS_PORT_BASE, RTPS_DOMAIN_GAIN, RTPS_PARTICIPANT_GAIN, RTPS_UNICAST_OFFSET = 7400, 250, 2, 10
UDP_TABLES = ("/proc/net/udp", "/proc/net/udp6")
LOCK_DIR = Path(tempfile.gettempdir())
SHUTDOWN_GRACE = 2.0                  # s after SIGINT before SIGTERM, SIGKILL 1 s later: all end within 5 s
REAPER_GRACE = 2.0                    # s after the reaper's SIGTERM before its SIGKILL (run_team died)
REAPER = Path(__file__).resolve().parents[1] / "nodes" / "reaper.py"
PR_SET_PDEATHSIG = 1                  # linux/prctl.h
SHM_DIR = Path("/dev/shm")            # where Fast DDS keeps its shared-memory segments
DATA_SEGMENT = re.compile(r"fastrtps_[0-9a-f]{16}")   # one writer's segment, locked by it while it lives


def claim_domain(requested: int | None, candidates: list[int] | None = None, say=print):
    """A ROS_DOMAIN_ID no other run_team on this machine holds, and the lock that holds it.

    A domain found by itself (none requested) must also be quiet: the ``flock`` claim says which
    domains other team runs hold, and a probe of the domain's discovery ports passes by any domain on
    which a DDS participant of someone else (a ``ros2`` daemon, a user's tools) is alive, since those
    would join the team's graph. A requested domain is the user's choice: it is only locked.
    """
    if requested is not None:
        handle = lock_domain(requested)
        if handle is None:
            raise InputError("command line", "--domain-id", f"{requested} is held by another run")
        return requested, handle
    if candidates is None:          # runs started together start their search at different ids
        start = os.getpid() % len(DOMAIN_RANGE)
        candidates = list(DOMAIN_RANGE[start:]) + list(DOMAIN_RANGE[:start])
    for domain in candidates:
        handle = lock_domain(domain)
        if handle is None:
            continue
        alive = participants_on_domain(domain)
        if not alive:
            return domain, handle
        say(f"ROS_DOMAIN_ID={domain} is in use on this host ({alive} DDS participant{'s' if alive > 1 else ''} "
            "alive); trying another")
        handle.close()
    raise InputError("command line", "--domain-id", "no free ROS domain id (other runs or ROS nodes hold them all)")


def lock_domain(domain: int):
    """The held lock file of ``domain``, or None when another process holds it."""
    handle = open(LOCK_DIR / f"social_foraging_domain_{domain}.lock", "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return handle
    except OSError:
        handle.close()
        return None


def participants_on_domain(domain: int, tables=UDP_TABLES) -> int:
    """How many DDS participants are alive on ``domain`` in this host's network namespace.

    Every RTPS participant (Fast DDS, Cyclone DDS, ...) binds its unicast discovery port on the
    specification's port map, ``7400 + 250 * domain + 10 + 2 * participant_id``, for as long as it
    lives; counting those bound ports sees a participant at once, where waiting to discover its
    nodes takes seconds on a loaded host.
    """
    base = RTPS_PORT_BASE + RTPS_DOMAIN_GAIN * domain + RTPS_UNICAST_OFFSET
    discovery_ports = range(base, base + RTPS_DOMAIN_GAIN - RTPS_UNICAST_OFFSET, RTPS_PARTICIPANT_GAIN)
    bound = set()
    for table in tables:
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            port = int(line.split()[1].rsplit(":", 1)[1], 16)     # local_address is HEXIP:HEXPORT
            if port in discovery_ports:
                bound.add(port)
    return len(bound)


class ProcessGroup:
    """Children in one process group of their own, so one signal reaches all and Ctrl-C reaches none."""

    def __init__(self, env: dict, log_dir: Path, launcher: Launcher | None = None) -> None:
        self.env = env
        self.log_dir = log_dir
        self.launcher = launcher
        self.children: dict[str, subprocess.Popen] = {}
        self.pgid: int | None = None
        self.logs = []
        self.signalled: set[str] = set()       # children still running when run_team first signalled them
        # The reaper comes first, so no child ever runs without it. Only run_team holds the pipe's
        # write end (pipes are not inherited by the children), so its death alone closes the pipe.
        read_end, write_end = os.pipe()
        self.reaper = subprocess.Popen([sys.executable, "-S", str(REAPER), str(REAPER_GRACE)], stdin=read_end,
                                       stdout=subprocess.DEVNULL, start_new_session=True)
        os.close(read_end)
        self._reaper_pipe = os.fdopen(write_end, "w", buffering=1)

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        """Start a child with stdout/stderr to ``<log_dir>/<name>.log``."""
        log = open(self.log_dir / f"{name}.log", "w", encoding="utf-8")
        self.logs.append(log)
        if self.launcher is not None:
            argv = self.launcher.command(name, argv)
        child = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 process_group=0 if self.pgid is None else self.pgid, preexec_fn=_end_with_parent)
        if self.pgid is None:
            self.pgid = child.pid
            self._reaper_pipe.write(f"group {self.pgid}\n")
        self.children[name] = child
        return child

    def signal(self, names, sig: int) -> None:
        """Send ``sig`` to the named children that still run."""
        for name in names:
            child = self.children[name]
            if child.poll() is None:
                self.signalled.add(name)
                try:
                    child.send_signal(sig)
                except ProcessLookupError:
                    pass

    def wait_for_exit(self, names, seconds: float) -> bool:
        """Wait up to ``seconds`` for the named children to exit; True when they all did."""
        deadline = time.monotonic() + seconds
        while any(self.children[n].poll() is None for n in names):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True

    def stop(self, names, grace: float = SHUTDOWN_GRACE) -> None:
        """SIGINT the named children, SIGTERM after ``grace`` s, SIGKILL 1 s later."""
        names = list(names)
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 1.0), (signal.SIGKILL, 1.0)):
            self.signal(names, sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(self.children[n].poll() is None for n in names):
                time.sleep(0.05)
            if all(self.children[n].poll() is not None for n in names):
                return

    def stop_together(self, graces: dict[str, float]) -> None:
        """SIGINT the named children at once; each still running after its own grace gets SIGTERM,
        and SIGKILL 1 s later (the recorder gets longer, to close its bag)."""
        self.signal(graces, signal.SIGINT)
        started = time.monotonic()
        stage = dict.fromkeys(graces, 0)            # signals sent after the SIGINT: 0, 1 (SIGTERM), 2 (SIGKILL)
        while any(self.children[n].poll() is None for n in graces):
            elapsed = time.monotonic() - started
            for name, grace in graces.items():
                for step, (sig, after) in enumerate(((signal.SIGTERM, grace), (signal.SIGKILL, grace + 1.0)), 1):
                    if elapsed >= after and stage[name] < step:
                        stage[name] = step
                        self.signal([name], sig)
            time.sleep(0.05)

    def stop_all(self) -> None:
        """Stop every child, then make sure nothing of the group is left."""
        self.stop(self.children)
        if self.pgid is not None:
            try:
                os.killpg(self.pgid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        for log in self.logs:
            log.close()
        self.release_reaper()

    def release_reaper(self) -> None:
        """Tell the reaper the children are stopped (it exits without a signal) and wait for it."""
        if self._reaper_pipe.closed:
            return
        try:
            self._reaper_pipe.write("done\n")
            self._reaper_pipe.close()
        except OSError:
            pass                  # the reaper is gone already
        try:
            self.reaper.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.reaper.kill()

    def codes(self) -> dict[str, int | None]:
        """Exit code of every child (None while running)."""
        return {name: child.poll() for name, child in self.children.items()}


def _end_with_parent() -> None:
    """In the child before exec: get SIGTERM when run_team dies, even by SIGKILL (Linux prctl)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass                      # not Linux: run_team's own shutdown still stops the children


def remove_stale_shm_segments(directory: Path = SHM_DIR, min_age: float = 60.0) -> int:
    """Delete Fast DDS data segments (``fastrtps_<16 hex>``) left by dead processes; return how many.

    A live writer holds an exclusive flock on its segment's ``<segment>_el`` file, so a lock that
    can be taken means the owner is gone (a SIGKILLed run leaves such pairs behind). Files
    younger than ``min_age`` seconds are skipped: a segment being created may not be locked yet.
    """
    removed = 0
    now = time.time()
    for lock_path in directory.glob("fastrtps_*_el"):
        segment = lock_path.with_name(lock_path.name[:-len("_el")])
        if not DATA_SEGMENT.fullmatch(segment.name):
            continue            # port segments (fastrtps_port<N>) are shared and reclaimed by Fast DDS itself
        try:
            if now - lock_path.stat().st_mtime < min_age:
                continue
            with open(lock_path, "rb") as handle:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                segment.unlink(missing_ok=True)
                lock_path.unlink()
            removed += 1
        except OSError:
            continue            # held by a live process, or removed by someone else meanwhile
    return removed


def child_env(domain: int, launcher: Launcher | None = None) -> dict:
    """A child's environment: the run's domain, discovery on this host (unless the launcher says
    otherwise); the package is found as installed, like any other."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    if launcher is not None:
        env.update(launcher.env)
    env["PYTHONUNBUFFERED"] = "1"
    return env
