"""Per-topic loss of a recording: messages received, and messages missed (gaps in the publishers'
sequence numbers), stored in the bag as ``social_foraging.loss`` metadata records.

Every DDS publisher numbers its samples 1, 2, 3, ...; a sample the recorder never took leaves a gap
in its publisher's numbers. The recorder tells publishers apart by their gid (taken with each
message, ``social_foraging.nodes.raw_take``), so the count is exact per publisher. Samples published
before the recorder subscribed, and samples lost after the last one it took from a publisher, leave
no gap and are not counted.

One record per finished trial holds the counts since the previous record (so a cut bag keeps those
of its finished trials); one record at the end holds the totals of the whole recording.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Iterable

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
    """The last sequence number taken from each publisher of one topic."""

    def __init__(self) -> None:
        self._last: dict[bytes, int] = {}

    def observe(self, publisher: bytes, sequence: int) -> int:
        """Take one sample; return how many samples of its publisher before it were missed."""
        last = self._last.get(publisher)
        self._last[publisher] = max(sequence, last or 0)
        return sequence - last - 1 if last is not None and sequence > last else 0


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

    def on_message(self, topic: str, publisher: bytes, sequence: int) -> None:
        """Count one message of ``publisher`` (its gid); ``sequence`` 0 (none given) counts it
        without a gap check."""
        if topic not in self._gaps:
            self.add_topic(topic)
        missed = self._gaps[topic].observe(publisher, sequence) if sequence > 0 else 0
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
