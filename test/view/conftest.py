"""The view's tests: the helpers beside them, and the team tests' helpers (test/ros), by name."""

from __future__ import annotations

import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "ros"))
