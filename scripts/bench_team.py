#!/usr/bin/env python3
"""The ROS team's benchmark (scripts/bench/bench_team.py) under its short name; the same arguments.

    python scripts/bench_team.py --robots 5,20,50 --floor
"""

import runpy
from pathlib import Path

if __name__ == "__main__":
    runpy.run_path(str(Path(__file__).resolve().parent / "bench" / "bench_team.py"), run_name="__main__")
