"""The rclpy executors a team node can be spun by (``nodes/spin.py``), named without importing rclpy,
so the team run can check its options before any node starts."""

from __future__ import annotations

from social_foraging.errors import InputError

EXECUTORS = ("single_threaded", "events")


def check_executor(source: str, kind: str) -> str:
    """``kind`` when it names one of EXECUTORS; otherwise InputError naming ``source`` and ``executor``."""
    if kind not in EXECUTORS:
        raise InputError(source, "executor", f"must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    return kind
