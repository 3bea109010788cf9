"""The view's TCP port, checked before anything starts (no third-party import: the team's plan uses it)."""

from __future__ import annotations

import errno
import importlib.util
import socket

from social_foraging.errors import InputError

HOST = "127.0.0.1"
DEFAULT_PORT = 8765


def check_port(port: int, source: str = "command line", option: str = "--view") -> int:
    """``port`` when it is a TCP port free on localhost; InputError (one line) otherwise.

    Checked by binding it for a moment, so a run says so before it starts anything."""
    if not isinstance(port, int) or not 1 <= port <= 65535:
        raise InputError(source, option, f"port must be in 1..65535, got {port!r}")
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        # SO_REUSEADDR as the server's own socket: a port in TIME_WAIT is free, a listening one is not.
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        probe.bind((HOST, port))
    except OSError as exc:
        reason = "already in use" if exc.errno == errno.EADDRINUSE else (exc.strerror or str(exc))
        raise InputError(source, option, f"port {port} on {HOST}: {reason}") from None
    finally:
        probe.close()
    return port


def check_view_installed(source: str = "command line", option: str = "--view") -> None:
    """InputError (one line) unless the view's extra (foxglove-sdk) is installed."""
    if importlib.util.find_spec("foxglove") is None:
        raise InputError(source, option, "needs foxglove-sdk: pip install 'social_foraging[view]'")
