"""Per-trial analysis, the analyze_bag.py command, and reading bags cut short."""

from __future__ import annotations

import json
import math
import pathlib
import struct
import subprocess
import sys

import pytest
from team_traffic import ACTION_PERIOD, EXPERIMENT, ROLE_PERIOD, completion_time, robot_position

from bag_samples import REPO, complete_chunks, write_team_bag
from social_foraging.bag.analysis import analyze_bag
from social_foraging.bag.reader import MCAP_MAGIC, read_bag
from social_foraging.errors import InputError

SCRIPT = REPO / "scripts" / "analyze_bag.py"
STEPS = 60


def test_trials_completion_times_and_counts(team_bag):
    path, _ = team_bag
    analysis = analyze_bag(path)
    assert analysis.complete_file and not analysis.incomplete_trials
    assert [t["trial_index"] for t in analysis.trials] == [0, 1]
    for trial in analysis.trials:
        assert trial["experiment"] == EXPERIMENT
        assert trial["completion_time"] == pytest.approx(completion_time(trial["trial_index"], STEPS))
        robot_1, robot_2 = trial["robots"]["1"], trial["robots"]["2"]
        assert robot_1["actions"]["started"] == STEPS // ACTION_PERIOD
        # robot 2 aborts every second action (because of a higher rank), robot 1 never does
        assert robot_1["aborted_actions"] == 0 and robot_2["aborted_actions"] == STEPS // 20
        assert robot_2["filtered_choices"] == STEPS // ACTION_PERIOD
        assert robot_2["conflicts_avoided"] == STEPS // ACTION_PERIOD + STEPS // 20
        assert trial["conflicts_avoided"] == robot_1["conflicts_avoided"] + robot_2["conflicts_avoided"]
        expected = sum(math.dist(robot_position(1, s), robot_position(1, s + 1)) for s in range(STEPS - 1))
        assert robot_1["distance_m"] == pytest.approx(expected)


def test_role_timeline_covers_the_trial(team_bag):
    path, _ = team_bag
    trial = analyze_bag(path).trials[1]
    timeline = trial["robots"]["1"]["role_timeline"]
    duration = trial["end_time"] - trial["start_time"]
    assert len(timeline) == STEPS // ROLE_PERIOD
    assert timeline[0]["start"] == pytest.approx(0.0)
    assert timeline[-1]["end"] == pytest.approx(duration)
    assert all(a["end"] == pytest.approx(b["start"]) for a, b in zip(timeline, timeline[1:]))
    assert [s["role"] for s in timeline] == ["sweeper", "picker", "sweeper"]


def test_analyze_bag_cli_writes_json_and_plots(team_bag, tmp_path):
    path, _ = team_bag
    out = tmp_path / "report"
    run = subprocess.run([sys.executable, str(SCRIPT), str(path), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    report = json.loads((out / "analysis.json").read_text())
    assert [t["completion_time"] for t in report["trials"]] == pytest.approx(
        [completion_time(0, STEPS), completion_time(1, STEPS)])
    for name in ("completion_times.png", "trajectories_trial_0.png", "trajectories_trial_1.png",
                 "roles_trial_0.png", "roles_trial_1.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


@pytest.mark.parametrize("content", [None, b"not an mcap file at all", MCAP_MAGIC])
def test_bad_or_missing_bag_is_one_line_exit_2(tmp_path, content):
    bag = tmp_path / "bad.mcap"
    if content is not None:
        bag.write_bytes(content)
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, str(SCRIPT), str(bag), "--out", str(out)],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert str(bag) in run.stderr
    assert not out.exists()


@pytest.mark.parametrize("keep", [0.25, 0.5, 0.8, 0.97])
def test_cut_short_bag_reads_every_complete_chunk(tmp_path, keep):
    full = tmp_path / "full.mcap"
    write_team_bag(full, trials=3, steps=STEPS, chunk_size=4096)
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    contents = read_bag(cut)
    assert not contents.complete
    assert contents.chunks_read == complete_chunks(cut) > 0
    assert contents.chunks_damaged == 0
    whole = read_bag(full)
    # Exactly the messages of the complete chunks: a prefix of the full bag, in file order.
    assert len(contents.messages) <= len(whole.messages)
    assert [m.data for m in contents.messages] == [m.data for m in whole.messages][: len(contents.messages)]
    analysis = analyze_bag(cut)
    finished = [t["trial_index"] for t in analysis.trials]
    assert finished == list(range(len(finished)))
    for trial in analysis.trials:
        assert trial["completion_time"] == pytest.approx(completion_time(trial["trial_index"], STEPS))
    run = subprocess.run([sys.executable, str(SCRIPT), str(cut), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "cut short" in run.stdout


def test_damaged_chunk_is_skipped_not_fatal(tmp_path):
    full = tmp_path / "full.mcap"
    write_team_bag(full, trials=1, steps=STEPS, chunk_size=4096)
    data = bytearray(full.read_bytes())
    # Flip a byte in the middle of the second chunk's payload: its CRC no longer matches.
    offset, seen = len(MCAP_MAGIC), 0
    while True:
        opcode, length = struct.unpack_from("<BQ", data, offset)
        if opcode == 0x06:
            seen += 1
            if seen == 2:
                data[offset + 9 + length // 2] ^= 0xFF
                break
        offset += 9 + length
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    contents = read_bag(damaged)
    assert contents.chunks_damaged == 1
    assert contents.chunks_read == complete_chunks(damaged) - 1


def test_bag_cut_inside_its_header_is_bad_input(team_bag, tmp_path):
    path, _ = team_bag
    cut = tmp_path / "header_only.mcap"
    cut.write_bytes(path.read_bytes()[:20])
    with pytest.raises(InputError, match="before its MCAP header"):
        read_bag(cut)


def test_read_bag_rejects_non_ros2_profile(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with open(path, "wb") as handle:
        writer = Writer(handle)
        writer.start(profile="protobuf", library="test")
        writer.finish()
    with pytest.raises(InputError, match="not a ROS 2 bag"):
        read_bag(path)
