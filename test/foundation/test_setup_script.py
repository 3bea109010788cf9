"""The one-command set-up: idempotent, and a bad machine fails with one line that names what is missing."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SETUP = ROOT / "tools" / "setup_env.sh"


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("ROS_", "AMENT_", "VIRTUAL_ENV", "_ROS_WHEELS", "CMAKE_PREFIX"))}
    env.update(extra)
    return env


def _run(env: dict[str, str], timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SETUP)], env=env, capture_output=True, text=True, timeout=timeout)


def _bin_without(tmp_path: pathlib.Path, missing: str) -> str:
    """A PATH of links to the tools the set-up uses, less ``missing``."""
    tools = ["bash", "python3", "python3.11", "python3.12", "cmake", "cc", "c++", "gcc", "g++", "sha256sum",
             "cat", "cut", "head", "awk", "grep", "sed", "xargs", "mkdir", "rm", "touch", "nproc", "dirname",
             "mv", "basename", "tail"]
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in tools:
        found = shutil.which(tool)
        if tool != missing and found:
            (bin_dir / tool).symlink_to(found)
    return str(bin_dir)


@pytest.mark.parametrize("missing, words", [("cmake", "cmake not found"), ("cc", "no C compiler")])
def test_missing_tool_is_named_in_one_line(tmp_path, missing, words):
    env = _clean_env(PATH=_bin_without(tmp_path, missing))
    if missing == "cc":
        env["CC"] = "cc"
    out = _run(env, timeout=60)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], out.stderr


def test_old_python_is_refused_in_one_line(tmp_path):
    fake = tmp_path / "python3.10"
    fake.write_text('#!/bin/sh\necho 3.10\n')   # answers every version query as Python 3.10
    fake.chmod(0o755)
    out = _run(_clean_env(PYTHON=str(fake)), timeout=60)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Python 3.10" in lines[0] and "3.11 or 3.12" in lines[0], out.stderr


def test_other_ros_distro_is_refused(tmp_path):
    out = _run(_clean_env(ROS_DISTRO="humble"), timeout=60)
    assert out.returncode != 0 and "needs Jazzy" in out.stderr.strip()


def test_second_run_skips_work_already_done():
    assert _run(_clean_env()).returncode == 0   # brings the tree up to date first
    stamps = {p: p.stat().st_mtime_ns for p in [*ROOT.glob(".venv/.stamp-*"), ROOT / "build" / ".stamp-interfaces"]
              if p.exists()}
    out = _run(_clean_env(), timeout=300)
    assert out.returncode == 0, out.stderr
    assert "installing" not in out.stdout and "building" not in out.stdout, out.stdout
    # No step ran again: every step's stamp is the one the first run left.
    assert stamps and {p: p.stat().st_mtime_ns for p in stamps} == stamps
