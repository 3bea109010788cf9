"""Counting the messages a recorder missed from the publishers' sequence numbers, and their records."""

from __future__ import annotations

import random
from collections import Counter

from team_traffic import team_messages

from bag_samples import write_team_bag
from social_foraging.bag.analysis import recorder_loss
from social_foraging.bag.loss import LossLedger, SequenceGaps
from social_foraging.bag.reader import read_bag
from social_foraging.bag.repair import repair_bag

TRIALS, DROP_EVERY = 3, 7


def _missed(streams: dict[bytes, list[int]], order_seed: int) -> int:
    """Feed the sequence numbers of several publishers, interleaved at random, to one topic."""
    rng = random.Random(order_seed)
    queues = {gid: list(numbers) for gid, numbers in streams.items()}
    gaps = SequenceGaps()
    missed = 0
    while any(queues.values()):
        gid = rng.choice([g for g, q in queues.items() if q])
        missed += gaps.observe(gid, queues[gid].pop(0))
    return missed


def test_gaps_are_counted_per_publisher():
    rng = random.Random(3)
    for seed in range(20):
        streams, lost = {}, 0
        # Two publishers numbering alike, one far along already when the recorder subscribed.
        for gid, start in ((b"a", 1), (b"b", 1), (b"c", 500)):
            numbers = list(range(start, start + 300))
            kept = [numbers[0]] + [n for n in numbers[1:-1] if rng.random() > 0.1] + [numbers[-1]]
            lost += len(numbers) - len(kept)
            streams[gid] = kept
        assert _missed(streams, seed) == lost, seed
    assert _missed({b"a": list(range(1, 400)), b"b": list(range(250, 700))}, 0) == 0


def test_ledger_records_per_trial_and_totals():
    ledger = LossLedger()
    ledger.add_topic("/quiet")
    for n in (1, 2, 5):
        ledger.on_message("/a", b"p", n)
    trial_0 = ledger.trial_metadata(0)
    for n in (6, 9):
        ledger.on_message("/a", b"p", n)
    ledger.on_message("/a", b"q", 40)  # a second publisher's first message: no gap yet
    ledger.on_message("/b", b"r", 0)  # no sequence number given: counted, no gap check
    trial_1 = ledger.trial_metadata(1)
    assert trial_0 == {"scope": "trial", "trial_index": "0", "/a": '{"received": 3, "missed": 2}',
                       "/quiet": '{"received": 0, "missed": 0}'}
    assert trial_1["/a"] == '{"received": 3, "missed": 2}'
    assert trial_1["/b"] == '{"received": 1, "missed": 0}'
    total = ledger.total_metadata()
    assert total["scope"] == "total" and "trial_index" not in total
    assert total["/a"] == '{"received": 6, "missed": 4}'


def _expected(trials: int) -> tuple[list[dict], dict]:
    """Per-trial and total counts of write_team_bag(drop_every=7), worked out from the traffic:
    each topic's n-th message (n a multiple of 7, /world/trial excepted) is missing, and a missing
    message counts once a later one of its topic arrives."""
    numbers: Counter = Counter()
    received: Counter = Counter()
    dropped: dict[str, list[int]] = {}
    last: dict[str, int] = {}
    snapshots = []

    def snapshot() -> dict:
        return {topic: {"received": received[topic],
                        "missed": sum(1 for n in dropped.get(topic, []) if n < last.get(topic, 0))}
                for topic in numbers}

    for item in team_messages(trials):
        numbers[item.topic] += 1
        if item.topic != "/world/trial" and numbers[item.topic] % DROP_EVERY == 0:
            dropped.setdefault(item.topic, []).append(numbers[item.topic])
            continue
        received[item.topic] += 1
        last[item.topic] = numbers[item.topic]
        if item.topic == "/world/trial" and item.message.event == 1:
            snapshots.append(snapshot())
    per_trial = [{t: {k: c[t][k] - (snapshots[i - 1][t][k] if i else 0) for k in c[t]} for t in c}
                 for i, c in enumerate(snapshots)]
    return per_trial, snapshot()


def test_bag_records_the_loss_per_trial_and_in_total(tmp_path):
    bag = tmp_path / "lossy.mcap"
    write_team_bag(bag, trials=TRIALS, chunk_size=4096, drop_every=DROP_EVERY)
    per_trial, total = _expected(TRIALS)
    loss = recorder_loss(read_bag(bag))
    assert loss["scope"] == "whole recording"
    assert loss["topics"] == dict(sorted(total.items()))
    assert sum(c["missed"] for c in total.values()) > 0
    for index, counts in enumerate(per_trial):
        assert {t: c for t, c in loss["trials"][str(index)].items() if c["received"]} == \
            {t: c for t, c in counts.items() if c["received"]}


def test_a_cut_bag_keeps_the_loss_of_its_finished_trials(tmp_path):
    whole = tmp_path / "whole.mcap"
    write_team_bag(whole, trials=TRIALS, chunk_size=4096, drop_every=DROP_EVERY)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size * 3 // 5])
    contents = read_bag(cut)
    finished = [t.trial_index for t in contents.trial_records()]
    assert 0 < len(finished) < TRIALS
    per_trial, _ = _expected(TRIALS)
    loss = recorder_loss(contents)
    assert loss["scope"] == "finished trials" and sorted(loss["trials"]) == [str(k) for k in finished]
    for topic, counts in loss["topics"].items():
        assert counts == {key: sum(per_trial[k][topic][key] for k in finished)
                          for key in ("received", "missed")}, topic
    assert recorder_loss(read_bag(repair_bag(cut).target)) == loss
