"""Repairing cut bags: truncated anywhere, garbage appended, zeroed tail; by the bag's index or a scan.

The expected content of each repaired bag comes from the whole bag's own summary, read with the
``mcap`` package: a chunk is complete before a cut when it ends, with its message indexes, at or
before the cut.
"""

from __future__ import annotations

import hashlib
import io
import pathlib
import random
import subprocess
import sys
from dataclasses import dataclass

import pytest
import yaml
from foreign_readers import counts, mcap_decoded, mcap_raw, node_read, rosbags_decoded
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from ros_processes import ros_env
from rosbags.highlevel import AnyReader
from team_traffic import EXPERIMENT

from bag_samples import REPO, write_team_bag
from social_foraging.bag.analysis import analyze_bag
from social_foraging.bag.bag_index import index_path, read_index
from social_foraging.bag.reader import read_bag
from social_foraging.bag.repair import repair_bag
from social_foraging.bag.writer import BagWriter
from social_foraging.errors import InputError

SCRIPT = REPO / "scripts" / "repair_bag.py"
ANALYZE = REPO / "scripts" / "analyze_bag.py"
TRIALS = 3


@dataclass
class Layout:
    """The whole bag: its bytes, its index as it was before the close, and what lies where."""

    data: bytes
    index: bytes
    header_end: int
    chunks: list[tuple[int, list[tuple[str, int, bytes]]]]  # (end with message indexes, messages)
    index_runs: list[range]  # where each chunk's message indexes lie
    trials: list[tuple[int, int]]  # (end of the trial record, trial index)
    rosbag2_end: int  # end of the rosbag2 record the writer wrote at the close

    def messages_before(self, cut: int) -> list[tuple[str, int, bytes]]:
        """The messages of the chunks complete before ``cut``, in file order."""
        return [m for end, messages in self.chunks if end <= cut for m in messages]

    def trials_before(self, cut: int) -> list[int]:
        return [index for end, index in self.trials if end <= cut]


@pytest.fixture(scope="module")
def layout(tmp_path_factory) -> Layout:
    folder = tmp_path_factory.mktemp("whole")
    path = folder / "whole.mcap"
    write_team_bag(path, trials=TRIALS, chunk_size=4096, index_copy=folder / "index")
    data = path.read_bytes()
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
    chunks, index_runs = [], []
    for entry in summary.chunk_indexes:
        start = entry.chunk_start_offset
        record = next(StreamReader(io.BytesIO(data[start:start + entry.chunk_length]),
                                   skip_magic=True, emit_chunks=True).records)
        assert isinstance(record, Chunk)
        messages = [(summary.channels[m.channel_id].topic, m.log_time, m.data)
                    for m in breakup_chunk(record) if isinstance(m, Message)]
        chunks.append((start + entry.chunk_length + entry.message_index_length, messages))
        index_runs.append(range(start + entry.chunk_length, chunks[-1][0]))
    trials = [(entry.offset + entry.length, int(record.metadata["trial_index"]))
              for entry, record in zip(summary.metadata_indexes, records)
              if record.name == "social_foraging.trial"]
    (rosbag2,) = [entry for entry in summary.metadata_indexes if entry.name == "rosbag2"]
    header_length = int.from_bytes(data[9:17], "little")
    return Layout(data, (folder / "index").read_bytes(), 17 + header_length, chunks, index_runs,
                  trials, rosbag2.offset + rosbag2.length)


def _bag(folder: pathlib.Path, data: bytes, index: bytes | None = None) -> pathlib.Path:
    """``folder/bag.mcap`` with these bytes (and ``bag.mcap.index`` if given)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bag.mcap"
    path.write_bytes(data)
    if index is not None:
        index_path(path).write_bytes(index)
    return path


def _rosbag2_record(path: pathlib.Path) -> list[dict]:
    with open(path, "rb") as handle:
        return [yaml.load(m.metadata["serialized_metadata"], Loader=yaml.CSafeLoader)
                for m in make_reader(handle).iter_metadata() if m.name == "rosbag2"]


def test_truncated_at_20_offsets_keeps_exactly_the_complete_chunks(layout, tmp_path):
    rng = random.Random(20)
    cuts = sorted(rng.randrange(layout.header_end, len(layout.data)) for _ in range(20))
    # Among them, cuts between a whole chunk record and the end of its message indexes.
    assert any(cut in run for cut in cuts for run in layout.index_runs)
    by_index = 0
    for k, cut in enumerate(cuts):
        scanned = repair_bag(_bag(tmp_path / f"scan_{k}", layout.data[:cut]))
        # The index as a crash may leave it too: cut anywhere.
        index = layout.index[:rng.randrange(len(layout.index) + 1)]
        indexed = repair_bag(_bag(tmp_path / f"index_{k}", layout.data[:cut], index))
        assert not scanned.indexed_units
        assert indexed.target.read_bytes() == scanned.target.read_bytes(), cut
        by_index += indexed.indexed_units

        expected = layout.messages_before(cut)
        assert mcap_raw(scanned.target) == expected, cut
        with AnyReader([scanned.target]) as reader:
            read = [(c.topic, t, raw) for c, t, raw in reader.messages()]
        assert sorted(read) == sorted(expected), cut
        assert scanned.messages == len(expected)
        assert scanned.trials == layout.trials_before(cut)
        assert read_bag(scanned.target).complete
        (bag_metadata,) = _rosbag2_record(scanned.target)
        assert bag_metadata["message_count"] == len(expected)
        # A cut after the close's own rosbag2 record keeps it as the writer wrote it.
        named = "whole.mcap" if cut >= layout.rosbag2_end else scanned.target.name
        assert bag_metadata["relative_file_paths"] == [named]
        topic_counts = {t["topic_metadata"]["name"]: t["message_count"]
                        for t in bag_metadata["topics_with_message_count"]}
        assert {t: n for t, n in topic_counts.items() if n} == counts(expected)
    assert by_index > 0


def test_garbage_appended_or_zeroed_tail_repairs_like_the_cut(layout, tmp_path):
    rng = random.Random(7)
    size = len(layout.data)
    for k in range(6):
        cut = rng.randrange(layout.header_end, size)
        cut_repair = repair_bag(_bag(tmp_path / f"cut_{k}", layout.data[:cut])).target.read_bytes()
        garbage = layout.data[:cut] + rng.randbytes(rng.randrange(1, 5000))
        zeroed = layout.data[:cut] + bytes(size - cut)
        for name, data in (("garbage", garbage), ("zeroed", zeroed)):
            for index in (None, layout.index):
                folder = tmp_path / f"{name}_{k}_{'index' if index else 'scan'}"
                report = repair_bag(_bag(folder, data, index))
                assert report.target.read_bytes() == cut_repair, (name, cut)


def test_whole_bag_with_garbage_appended_keeps_everything(layout, tmp_path):
    source = _bag(tmp_path / "garbage", layout.data + b"\x00\x01 trailing bytes of a copy gone wrong")
    assert not read_bag(source).complete
    report = repair_bag(source)
    all_messages = layout.messages_before(len(layout.data))
    assert report.messages == len(all_messages) and report.trials == list(range(TRIALS))
    decoded = rosbags_decoded(report.target)
    assert counts(decoded) == counts(all_messages) == counts(mcap_decoded(report.target))
    assert [(m.trial_index, m.event) for topic, _, m in decoded if topic == "/world/trial"] == [
        (k, event) for k in range(TRIALS) for event in (0, 1)]
    assert all(m.experiment == EXPERIMENT for topic, _, m in decoded if topic == "/world/trial")
    # The writer's own rosbag2 record is kept, not doubled.
    (bag_metadata,) = _rosbag2_record(report.target)
    assert bag_metadata["relative_file_paths"] == ["whole.mcap"]


def test_foxglove_reader_decodes_every_message_of_a_repaired_bag(layout, tmp_path):
    cut = layout.chunks[len(layout.chunks) * 2 // 3][0] + 5  # just past a chunk and its indexes
    report = repair_bag(_bag(tmp_path / "cut", layout.data[:cut]))
    expected = layout.messages_before(cut)
    result = node_read(report.target)
    assert result["messages"] == len(expected)
    assert result["counts"] == counts(expected)
    finished = layout.trials_before(cut)
    assert [pair for pair in result["trialEvents"] if pair[1] == 1] == [[k, 1] for k in finished]
    assert result["metadata"].count("social_foraging.trial") == len(finished)
    assert result["metadata"][-1] == "rosbag2"


def test_whole_bag_is_left_alone_and_nothing_is_overwritten(layout, tmp_path):
    whole = _bag(tmp_path / "whole", layout.data)
    report = repair_bag(whole)
    assert report.whole and not list(whole.parent.glob("*.repaired.mcap"))
    cut = _bag(tmp_path / "cut", layout.data[: len(layout.data) // 2])
    digest = hashlib.sha256(cut.read_bytes()).hexdigest()
    taken = cut.with_name("bag.repaired.mcap")
    taken.write_bytes(b"precious")
    with pytest.raises(InputError, match="already exists"):
        repair_bag(cut)
    with pytest.raises(InputError, match="never overwritten"):
        repair_bag(cut, cut)
    assert taken.read_bytes() == b"precious"
    report = repair_bag(cut, tmp_path / "elsewhere.mcap")
    assert report.target == tmp_path / "elsewhere.mcap" and read_bag(report.target).complete
    assert hashlib.sha256(cut.read_bytes()).hexdigest() == digest
    assert sorted(p.name for p in cut.parent.iterdir()) == ["bag.mcap", "bag.repaired.mcap"]


def test_writer_index_names_every_unit_and_goes_with_the_close(tmp_path):
    path = tmp_path / "open.mcap"
    write_team_bag(path, trials=1, chunk_size=4096, index_copy=tmp_path / "index")
    assert not index_path(path).exists()
    units = read_index(tmp_path / "index")
    with open(path, "rb") as handle:
        summary = make_reader(handle).get_summary()
    indexed_chunks = [u.chunk_index for u in units if u.chunk_index is not None]
    assert indexed_chunks == summary.chunk_indexes
    assert [u.metadata_index for u in units if u.metadata_index is not None] == \
        summary.metadata_indexes[:-2]  # all but the loss totals and the rosbag2 record of the close
    assert {c.id: c for u in units for c in u.channels} == summary.channels
    assert {s.id: s for u in units for s in u.schemas} == summary.schemas


def test_repair_command_reports_and_refuses_bad_input(layout, tmp_path):
    cut = _bag(tmp_path / "cut", layout.data[: len(layout.data) // 3], layout.index)
    run = subprocess.run([sys.executable, str(SCRIPT), str(cut)], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr
    expected = len(layout.messages_before(len(layout.data) // 3))
    assert f"wrote {cut.with_name('bag.repaired.mcap')} ({expected} messages in" in run.stdout
    assert "found by its index" in run.stdout
    whole = _bag(tmp_path / "whole", layout.data)
    run = subprocess.run([sys.executable, str(SCRIPT), str(whole)], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0 and "nothing to repair" in run.stdout
    for content in (b"not a bag", layout.data[:20], None):
        bad = tmp_path / "bad.mcap"
        bad.unlink(missing_ok=True)
        if content is not None:
            bad.write_bytes(content)
        run = subprocess.run([sys.executable, str(SCRIPT), str(bad)], capture_output=True,
                             text=True, timeout=60)
        assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
        assert str(bad) in run.stderr and "Traceback" not in run.stderr
        assert not (tmp_path / "bad.repaired.mcap").exists()


def test_analyze_bag_points_a_cut_bag_to_the_repair(layout, tmp_path):
    cut = _bag(tmp_path / "cut", layout.data[: len(layout.data) // 2])
    run = subprocess.run([sys.executable, str(ANALYZE), str(cut), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    notes = [line for line in run.stdout.splitlines() if line.startswith("note:")]
    assert notes == [next(line for line in notes if "cut short" in line)]
    assert f"scripts/repair_bag.py {cut}" in notes[0]
    repaired = analyze_bag(repair_bag(cut).target)  # the command notes only what is not whole
    assert repaired.complete_file and repaired.trials == analyze_bag(cut).trials


def test_a_bag_cut_in_its_header_cannot_be_repaired(layout, tmp_path):
    with pytest.raises(InputError, match="before its MCAP header"):
        repair_bag(_bag(tmp_path / "head", layout.data[: layout.header_end - 1]))


def test_bag_with_nothing_but_its_header_repairs_to_an_empty_bag(tmp_path):
    path = tmp_path / "empty.mcap"
    BagWriter.create(path)  # killed before the first chunk
    report = repair_bag(path)
    assert report.messages == 0 and report.chunks == 0
    assert mcap_raw(report.target) == [] and rosbags_decoded(report.target) == []


@pytest.mark.ros
def test_replay_bag_points_a_cut_bag_to_the_repair(layout, tmp_path, domain_id):
    cut = _bag(tmp_path / "cut", layout.data[: len(layout.data) // 4])
    run = subprocess.run([sys.executable, str(REPO / "scripts" / "replay_bag.py"), str(cut),
                          "--rate", "100", "--delay", "0"], env=ros_env(domain_id),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    notes = [line for line in run.stderr.splitlines() if line.startswith("note:")]
    assert len(notes) == 1 and "cut short" in notes[0]
    assert f"scripts/repair_bag.py {cut}" in notes[0]
    assert f"replayed {len(read_bag(cut).messages)} messages" in run.stdout
