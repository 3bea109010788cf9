"""Bad input to the view's options: one line naming the option, exit code 2, before anything starts."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from team_support import REPO, RUN_TEAM, SMALL_SCENARIO

pytest.importorskip("foxglove")


@pytest.fixture()
def taken_port():
    """A port some other program listens on."""
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        yield held.getsockname()[1]


def _run(script: str, *args: str, cwd=REPO) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "scripts" / script), *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def _one_line(done: subprocess.CompletedProcess, *words: str) -> str:
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and all(w in lines[0] for w in words), done.stderr
    return lines[0]


@pytest.mark.parametrize("port", ["0", "70000"])
def test_run_team_refuses_a_port_out_of_range(port, tmp_path):
    done = _run(RUN_TEAM.name, "--scenario", str(SMALL_SCENARIO), "--view", port, "--run-dir", str(tmp_path / "run"),
                "--results", str(tmp_path / "results"))
    _one_line(done, "--view", "1..65535")
    assert not (tmp_path / "run").exists() and not (tmp_path / "results").exists()   # nothing started, nothing trained


def test_run_team_refuses_a_port_taken_before_the_team_starts(taken_port, tmp_path):
    done = _run(RUN_TEAM.name, "--scenario", str(SMALL_SCENARIO), "--view", str(taken_port), "--run-dir",
                str(tmp_path / "run"), "--results", str(tmp_path / "results"))
    _one_line(done, "--view", str(taken_port), "already in use")
    assert "team of" not in done.stdout and not (tmp_path / "run").exists()


def test_the_replayed_view_refuses_a_port_taken(taken_port, tmp_path):
    _one_line(_run("replay_bag.py", str(tmp_path / "any.mcap"), "--view", str(taken_port)), "--view", "already in use")


def test_a_video_must_be_mp4_or_gif(tmp_path):
    _one_line(_run("analyze_bag.py", str(tmp_path / "any.mcap"), "--video", str(tmp_path / "trial.avi")),
              "--video", ".mp4 or .gif")
