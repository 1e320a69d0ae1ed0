"""The lockstep byte accounting, driven with byte counts and wall times the test chooses."""

from __future__ import annotations

import random

import pytest

from link.lockstep import LockstepCounts, StepReads
from wire import bytecount
from wire import feed as fd

UNKNOWN = fd.TX_BYTES_UNKNOWN
TIMEOUT_S = 0.5


def lockstep_feed(tx: dict[int, int], seq: int = 1, t_s: float = 0.0) -> fd.Feed:
    nodes = tuple(fd.NodeState(node, 0.0, 0.0, 0.0, tx_bytes=b) for node, b in tx.items())
    return fd.Feed(int(round(t_s * 1e6)), seq, nodes, lockstep=True)


def read_all(reads: StepReads, have: dict[int, int], counts: LockstepCounts) -> dict[int, int]:
    """Serve one step as the emulator does, from ports holding `have` bytes each: every pass
    reads what the core allows; returns what was read from each port."""
    got = dict.fromkeys(have, 0)
    muted: set[int] = set()
    wall_s = 0.0
    while True:
        if reads.wait_s(wall_s) is None:
            return got
        for i in have:
            if i in muted or have[i] == got[i]:
                continue
            limit = reads.limit(i)
            n = 0 if limit == 0 else min(have[i] - got[i], 7 if limit is None else min(limit, 7))
            got[i] += n
            counts.on_read(i, n)
            if reads.on_read(i, n):
                muted.add(i)
        if reads.done():
            return got


def test_a_port_is_read_to_its_count_and_no_further() -> None:
    counts = LockstepCounts(3)
    counts.on_read(0, 40)
    reads = counts.begin_step(lockstep_feed({1: 100, 2: 0}, seq=0), 0.0, TIMEOUT_S)
    assert reads.targets == frozenset({0, 1}) and reads.remaining == {0: 60}
    assert reads.limit(0) == 60 and reads.limit(1) == 0
    assert reads.limit(2) is None  # not in the FEED (a ground station's radio): drained
    assert not reads.on_read(0, 25) and reads.limit(0) == 35
    assert reads.on_read(0, 35)  # complete: not watched again this step
    assert reads.on_read(1, 0)  # reached before the step began
    assert not reads.on_read(2, 500)
    assert not reads.done()  # the drained port had bytes: another pass
    assert reads.done()


def test_what_a_step_reads_is_what_each_obc_reported_having_written() -> None:
    """Over many steps, whatever the OBCs wrote beyond the frame they reported stays for the
    next FEED: each port's read count is the last count reported for it."""
    rng = random.Random(3)
    n = 4
    counts = LockstepCounts(n)
    written = [0] * n  # what each OBC has written (it may run ahead of what it reported)
    reported = [0] * n
    for step in range(50):
        for i in range(n):
            reported[i] = written[i]
            written[i] += rng.randrange(0, 300)  # its next frame, written before we read
        reads = counts.begin_step(lockstep_feed({i + 1: reported[i] for i in range(n)},
                                                seq=step), 0.0, TIMEOUT_S)
        in_port = {i: written[i] - counts.read[i] for i in range(n)}
        read_all(reads, in_port, counts)
        assert counts.read == [r % bytecount.MODULUS for r in reported]


def test_the_first_frame_is_held_at_what_was_read() -> None:
    counts = LockstepCounts(2)
    counts.on_read(0, 12)  # read before the first FEED (an early answer)
    reads = counts.begin_step(lockstep_feed({1: UNKNOWN, 2: UNKNOWN}, seq=0), 0.0, TIMEOUT_S)
    assert reads.targets == frozenset({0, 1}) and reads.remaining == {}
    assert reads.limit(0) == 0 and reads.limit(1) == 0  # its answer waits for the next FEED
    counts.begin_step(lockstep_feed({1: 30, 2: 5}), 0.0, TIMEOUT_S)
    # once a count came, an unknown one no longer holds the port: it is drained
    later = counts.begin_step(lockstep_feed({1: UNKNOWN, 2: 9}), 0.0, TIMEOUT_S)
    assert later.targets == frozenset({1}) and later.limit(0) is None


def test_a_count_going_backwards_drains_that_port_from_then_on() -> None:
    counts = LockstepCounts(2)
    counts.begin_step(lockstep_feed({1: 100, 2: 100}, seq=0), 0.0, TIMEOUT_S)
    reads = counts.begin_step(lockstep_feed({1: 40, 2: 150}), 0.0, TIMEOUT_S)  # OBC 1 restarted
    assert counts.draining == {0}
    assert reads.targets == frozenset({1}) and reads.limit(0) is None
    again = counts.begin_step(lockstep_feed({1: 500, 2: 160}), 0.0, TIMEOUT_S)
    assert counts.draining == {0} and again.targets == frozenset({1})


def test_an_emulator_restarted_mid_run_drains_every_port() -> None:
    counts = LockstepCounts(3)
    reads = counts.begin_step(lockstep_feed({1: 10, 2: 20, 3: 30}, seq=4711), 0.0, TIMEOUT_S)
    assert counts.draining == {0, 1, 2} and reads.targets == frozenset()
    fresh = LockstepCounts(3)
    fresh.begin_step(lockstep_feed({1: 10}, seq=0), 0.0, TIMEOUT_S)
    assert fresh.draining == set()  # the run's first FEED has seq 0


def test_counts_wrap_around_uint32() -> None:
    counts = LockstepCounts(1)
    start = bytecount.MODULUS - 10
    counts.on_read(0, start)
    counts.begin_step(lockstep_feed({1: start}, seq=0), 0.0, TIMEOUT_S)
    reads = counts.begin_step(lockstep_feed({1: 5}), 0.0, TIMEOUT_S)  # 15 bytes on, wrapped
    assert counts.draining == set()  # past the wrap is forwards, not backwards
    assert reads.remaining == {0: (5 - start) % 2**32} == {0: 15}
    counts.on_read(0, 15)
    assert counts.read[0] == 5
    assert reads.on_read(0, 15)


def test_radios_outside_the_network_are_ignored() -> None:
    counts = LockstepCounts(2)
    reads = counts.begin_step(lockstep_feed({0: 10, 3: 10, 2: 4}, seq=0), 0.0, TIMEOUT_S)
    assert reads.targets == frozenset({1}) and counts.last_target == [None, 4]


def test_the_ack_echoes_the_feed_with_every_radios_written_count() -> None:
    counts = LockstepCounts(3)
    counts.on_written(0, 27)
    counts.on_written(2, bytecount.MODULUS - 1)
    counts.on_written(2, 8)  # wraps to 7
    f = lockstep_feed({1: 0}, seq=12, t_s=0.25)
    ack = counts.ack(f)
    assert ack == fd.FeedAck(250_000, 12, ((1, 27), (2, 0), (3, 7)))
    assert fd.decode_ack(fd.encode_ack(ack)) == ack


def test_the_reads_wait_for_a_short_port_until_the_deadline_and_not_longer() -> None:
    counts = LockstepCounts(1)
    reads = counts.begin_step(lockstep_feed({1: 10}, seq=0), 100.0, TIMEOUT_S)
    assert reads.deadline_s == 100.0 + TIMEOUT_S
    assert reads.wait_s(100.0) == 0.0  # the first pass takes what is already there
    assert reads.wait_s(100.1) == pytest.approx(TIMEOUT_S - 0.1)
    assert not reads.done()  # a target short: not done, whatever else happened
    assert reads.wait_s(100.0 + TIMEOUT_S) is None  # time is up: a sync timeout


def test_with_every_count_reached_the_reads_only_drain_what_is_there() -> None:
    counts = LockstepCounts(2)
    reads = counts.begin_step(lockstep_feed({1: 0}, seq=0), 100.0, TIMEOUT_S)
    assert reads.wait_s(100.0) == 0.0
    assert reads.wait_s(1e9) == 0.0  # nothing to wait for: never a timeout
    assert not reads.on_read(1, 3) and not reads.done()
    assert reads.done()
