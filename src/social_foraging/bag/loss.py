"""Per-topic loss of a recording: messages received, and messages missed (gaps in the publishers'
sequence numbers), stored in the bag as ``social_foraging.loss`` metadata records.

Every DDS publisher numbers its samples 1, 2, 3, ...; a sample the recorder never took leaves a gap.
Jazzy's rclpy passes the sequence number with a message but not the publisher's gid, so the
publishers of one topic are told apart by their sequence streams: a sample continues the stream
whose last number is the closest below its own, or starts a stream of its own when it would leave a
gap while the topic has more publishers than streams (a publisher that was already sending when
the recorder subscribed). With one publisher per topic, as every topic of the team has, the count
is exact. Samples published before the recorder subscribed, and samples lost after the last one it
took, leave no gap and are not counted.

One record per finished trial holds the counts since the previous record (so a cut bag keeps those
of its finished trials); one record at the end holds the totals of the whole recording.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable, Iterable

LOSS_METADATA_NAME = "social_foraging.loss"
SCOPE_TRIAL = "trial"
SCOPE_TOTAL = "total"


@dataclass
class TopicLoss:
    """Messages of one topic the recorder received, and those it missed."""

    received: int = 0
    missed: int = 0

    def add(self, other: "TopicLoss") -> None:
        """Add another count to this one."""
        self.received += other.received
        self.missed += other.missed


class SequenceGaps:
    """The sequence streams of one topic's publishers, with the gaps each new sample leaves."""

    def __init__(self) -> None:
        self._streams: list[int] = []  # last sequence number of each stream, least recent first

    def observe(self, sequence: int, publishers: Callable[[], int]) -> int:
        """Take one sample's sequence number; return how many samples before it were missed.

        ``publishers()`` is the topic's current publisher count (asked only when a gap appears).
        """
        below = [k for k, last in enumerate(self._streams) if last < sequence]
        if below:
            closest = max(below, key=self._streams.__getitem__)
            gap = sequence - self._streams[closest] - 1
            if gap == 0 or len(self._streams) >= publishers():
                del self._streams[closest]
                self._streams.append(sequence)
                return gap
        self._streams.append(sequence)
        if len(self._streams) > max(1, publishers()):
            del self._streams[0]  # a publisher that left (or restarted with a new numbering)
        return 0


class LossLedger:
    """Received and missed counts per topic, for the current trial and for the whole recording."""

    def __init__(self) -> None:
        self._gaps: dict[str, SequenceGaps] = {}
        self._since_record: dict[str, TopicLoss] = {}
        self._total: dict[str, TopicLoss] = {}

    def add_topic(self, topic: str) -> None:
        """List a recorded topic (with zero counts until its first message)."""
        self._gaps.setdefault(topic, SequenceGaps())
        self._since_record.setdefault(topic, TopicLoss())
        self._total.setdefault(topic, TopicLoss())

    def on_message(self, topic: str, sequence: int, publishers: Callable[[], int]) -> None:
        """Count one received message; ``sequence`` 0 (none given) counts it without a gap check."""
        self.add_topic(topic)
        missed = self._gaps[topic].observe(sequence, publishers) if sequence > 0 else 0
        for counts in (self._since_record[topic], self._total[topic]):
            counts.received += 1
            counts.missed += missed

    def trial_metadata(self, trial_index: int) -> dict[str, str]:
        """The record written with a finished trial: counts since the previous record (then reset)."""
        data = loss_metadata(SCOPE_TRIAL, self._since_record, trial_index)
        self._since_record = {topic: TopicLoss() for topic in self._since_record}
        return data

    def total_metadata(self) -> dict[str, str]:
        """The record written at the end: counts of the whole recording."""
        return loss_metadata(SCOPE_TOTAL, self._total)


def loss_metadata(scope: str, counts: dict[str, TopicLoss],
                  trial_index: int | None = None) -> dict[str, str]:
    """The string map of a ``social_foraging.loss`` record: ``scope``, ``trial_index`` for a trial,
    and one key per topic (topic names start with ``/``) with ``{"received": R, "missed": M}``."""
    data = {"scope": scope}
    if trial_index is not None:
        data["trial_index"] = str(trial_index)
    for topic in sorted(counts):
        data[topic] = json.dumps({"received": counts[topic].received, "missed": counts[topic].missed})
    return data


@dataclass
class LossRecord:
    """One parsed ``social_foraging.loss`` record."""

    scope: str
    trial_index: int | None
    topics: dict[str, TopicLoss]


def parse_loss_metadata(data: dict[str, str]) -> LossRecord:
    """Read a record written by :func:`loss_metadata`; ValueError/KeyError if malformed."""
    topics = {}
    for key, value in data.items():
        if key.startswith("/"):
            counts = json.loads(value)
            topics[key] = TopicLoss(int(counts["received"]), int(counts["missed"]))
    trial = data.get("trial_index")
    return LossRecord(data["scope"], int(trial) if trial is not None else None, topics)


def summed(records: Iterable[LossRecord]) -> dict[str, TopicLoss]:
    """Per-topic sums of several records."""
    total: dict[str, TopicLoss] = {}
    for record in records:
        for topic, counts in record.topics.items():
            total.setdefault(topic, TopicLoss()).add(counts)
    return dict(sorted(total.items()))
