"""Readers this project did not write, each reading a whole bag and decoding every message:
``rosbags``' AnyReader, ``mcap``'s indexed reader with ``mcap_ros2``'s decoder, and (through node)
``@mcap/core``'s McapIndexedReader with ``@foxglove/rosmsg2-serialization``."""

from __future__ import annotations

import json
import pathlib
import shutil
import subprocess
from collections import Counter

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

JS_DIR = pathlib.Path(__file__).resolve().parent / "js"


def rosbags_decoded(path: pathlib.Path) -> list[tuple[str, int, object]]:
    """(topic, log time, decoded message) of every message, in the reader's (log-time) order."""
    with AnyReader([path]) as reader:
        return [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


def mcap_decoded(path: pathlib.Path) -> list[tuple[str, int, object]]:
    """(topic, log time, decoded message) of every message, read through the file's summary."""
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        return [(channel.topic, message.log_time, decoded)
                for _, channel, message, decoded in reader.iter_decoded_messages()]


def mcap_raw(path: pathlib.Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, CDR bytes) of every message, from ``make_reader(f).iter_messages()``."""
    with open(path, "rb") as handle:
        return [(channel.topic, message.log_time, message.data)
                for _, channel, message in make_reader(handle).iter_messages(log_time_order=False)]


def counts(messages) -> dict[str, int]:
    """Messages per topic of (topic, ...) tuples."""
    return dict(Counter(item[0] for item in messages))


def node_read(path: pathlib.Path) -> dict:
    """What ``js/read_bag.mjs`` prints for a bag; skips the test when node or npm is absent."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are needed for the @mcap/core reader (not installed)")
    assert (JS_DIR / "node_modules" / "@mcap" / "core").is_dir(), \
        "test/bag/js has no node_modules: run `make setup` (it runs npm ci there)"
    run = subprocess.run([node, str(JS_DIR / "read_bag.mjs"), str(path)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)
