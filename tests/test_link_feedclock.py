"""The radio network's feed clock, driven with wall times the test chooses (no ports, no sleeps)."""

from __future__ import annotations

import pytest

from link.feedclock import FIRST_CAP_S, IDLE_WAKE_S, RATE_MAX, RATE_MIN, FeedClock, Frame, Mode
from wire import feed as fd

T0_S = 1000.0  # the wall time the emulator started at


def feed(t_s: float, *, lockstep: bool = False, seq: int = 0) -> fd.Feed:
    return fd.Feed(int(round(t_s * 1e6)), seq, (), lockstep)


def test_link_time_is_the_wall_clock_until_the_first_feed() -> None:
    clock = FeedClock(T0_S)
    for wall_s in (T0_S, T0_S + 0.25, T0_S + 7.5):
        assert clock.now_s(wall_s) == wall_s - T0_S
    assert clock.mode == Mode.WALL and clock.reads_between_feeds
    assert clock.read_stamp(T0_S + 3.0) == (3.0, None)


def test_the_first_feed_pins_its_sim_time_to_the_link_time_it_arrived_at() -> None:
    clock = FeedClock(T0_S)
    step = clock.on_feed(feed(5.0), T0_S + 2.0, 0.0)
    assert clock.offset_s == pytest.approx(2.0 - 5.0)
    assert step.t_link_s == pytest.approx(2.0) and not step.backwards
    assert step.advance_to_s == pytest.approx(2.0)
    # a later feed lands at its sim time plus the same offset
    later = clock.on_feed(feed(5.5), T0_S + 2.5, step.advance_to_s)
    assert later.t_link_s == pytest.approx(5.5 + clock.offset_s) == pytest.approx(2.5)


def test_a_feed_going_backwards_is_flagged_and_held_at_the_last_feeds_time() -> None:
    clock = FeedClock(T0_S)
    clock.on_feed(feed(1.0), T0_S + 1.0, 0.0)
    second = clock.on_feed(feed(1.1), T0_S + 1.1, 1.0)
    rate = clock.rate
    back = clock.on_feed(feed(1.05), T0_S + 1.2, second.advance_to_s)
    assert back.backwards and back.t_link_s == second.t_link_s
    assert clock.rate == rate  # a feed out of order says nothing about the sim's rate
    assert not clock.on_feed(feed(1.3), T0_S + 1.4, back.advance_to_s).backwards


def test_realtime_extrapolates_at_the_rate_seen_between_feeds_and_at_most_two_frames() -> None:
    clock = FeedClock(T0_S)
    first = clock.on_feed(feed(0.0), T0_S + 1.0, 0.0)
    # one feed only: the rate is unknown (1) and link time runs at most FIRST_CAP_S past it
    assert clock.now_s(T0_S + 1.5) == pytest.approx(first.t_link_s + 0.5)
    assert clock.now_s(T0_S + 60.0) == pytest.approx(first.t_link_s + FIRST_CAP_S)
    # 0.1 s of sim time in 0.05 s of wall time: twice real time
    second = clock.on_feed(feed(0.1), T0_S + 1.05, first.advance_to_s)
    assert clock.rate == pytest.approx(0.1 / 0.05)
    assert clock.frame_s == pytest.approx(0.1)
    assert clock.now_s(T0_S + 1.06) == pytest.approx(second.t_link_s + 0.01 * 2.0)
    assert clock.now_s(T0_S + 60.0) == pytest.approx(second.t_link_s + 2 * 0.1)


@pytest.mark.parametrize(("d_sim_s", "d_wall_s", "rate"), [
    (10.0, 0.001, RATE_MAX),  # a burst of feeds queued in the socket
    (0.001, 10.0, RATE_MIN),  # a sim stalled between two feeds
    (0.1, 0.00005, 1.0),  # too close in wall time to measure anything: the rate stays
])
def test_the_rate_estimate_is_clamped(d_sim_s: float, d_wall_s: float, rate: float) -> None:
    clock = FeedClock(T0_S)
    clock.on_feed(feed(1.0), T0_S + 1.0, 0.0)
    clock.on_feed(feed(1.0 + d_sim_s), T0_S + 1.0 + d_wall_s, 0.0)
    assert clock.rate == pytest.approx(rate)


def test_realtime_link_time_never_goes_behind_what_the_network_ran() -> None:
    clock = FeedClock(T0_S)
    clock.on_feed(feed(0.0), T0_S + 1.0, 0.0)
    step = clock.on_feed(feed(0.1), T0_S + 1.1, 1.4)  # extrapolation ran it to 1.4 already
    assert step.t_link_s == pytest.approx(1.1) and step.advance_to_s == 1.4
    assert clock.feed_link_s == 1.4


def test_realtime_reads_are_stamped_with_the_frame_they_were_written_in() -> None:
    clock = FeedClock(T0_S)
    clock.on_feed(feed(3.0), T0_S + 1.0, 0.0)
    # one feed: no frame yet, reads are dated by the clock
    assert clock.read_stamp(T0_S + 1.01) == (pytest.approx(1.01), None)
    step = clock.on_feed(feed(3.02), T0_S + 1.02, 1.0)
    t_s, frame = clock.read_stamp(T0_S + 1.035)  # woke late: still the frame's start
    assert t_s == step.advance_to_s
    assert frame == Frame(step.advance_to_s, pytest.approx(0.02), 3_020_000)


def test_the_timeout_waits_for_the_next_event_in_wall_time() -> None:
    clock = FeedClock(T0_S)
    tick_s = 0.001
    wall_s = T0_S + 10.0
    assert clock.timeout_s(None, wall_s, tick_s) == IDLE_WAKE_S
    assert clock.timeout_s(9.9, wall_s, tick_s) == 0.0  # overdue
    assert clock.timeout_s(10.0002, wall_s, tick_s) == tick_s  # sooner than a tick
    assert clock.timeout_s(10.1, wall_s, tick_s) == pytest.approx(0.1)
    assert clock.timeout_s(30.0, wall_s, tick_s) == IDLE_WAKE_S
    # at twice real time, 0.1 s of link time is 0.05 s of wall time
    clock.on_feed(feed(0.0), T0_S + 1.0, 0.0)
    clock.on_feed(feed(0.1), T0_S + 1.05, 1.0)
    now_s = clock.now_s(T0_S + 1.05)
    assert clock.timeout_s(now_s + 0.1, T0_S + 1.05, tick_s) == pytest.approx(0.05)


def test_lockstep_stands_still_between_feeds_and_reads_at_the_previous_step() -> None:
    clock = FeedClock(T0_S)
    first = clock.on_feed(feed(0.0, lockstep=True), T0_S + 4.0, 0.0)
    assert clock.mode == Mode.LOCKSTEP and not clock.reads_between_feeds
    assert first.interest_changed  # the ports stop being read between feeds
    # the first step reads at the wall link time, and there is no frame before it
    assert first.read_at_s == pytest.approx(4.0) and first.frame is None
    assert first.advance_to_s == pytest.approx(4.0)
    for wall_s in (T0_S + 4.0, T0_S + 9.0, T0_S + 1e6):
        assert clock.now_s(wall_s) == first.advance_to_s
    assert clock.timeout_s(5.0, T0_S + 9.0, 0.001) is None
    second = clock.on_feed(feed(0.02, lockstep=True), T0_S + 9.0, first.advance_to_s)
    assert not second.interest_changed
    assert second.read_at_s == first.advance_to_s  # what the network ran to, not the wall
    assert second.advance_to_s == pytest.approx(4.02)
    assert second.frame == Frame(first.advance_to_s, pytest.approx(0.02), 0)
    third = clock.on_feed(feed(0.04, lockstep=True), T0_S + 9.5, second.advance_to_s)
    assert third.frame == Frame(second.advance_to_s, pytest.approx(0.02), 20_000)


def test_a_lockstep_feed_that_repeats_its_time_has_no_frame_and_does_not_go_back() -> None:
    clock = FeedClock(T0_S)
    a = clock.on_feed(feed(1.0, lockstep=True), T0_S + 1.0, 0.0)
    b = clock.on_feed(feed(1.0, lockstep=True), T0_S + 2.0, a.advance_to_s)
    assert b.frame is None and b.advance_to_s == a.advance_to_s
    c = clock.on_feed(feed(0.5, lockstep=True), T0_S + 3.0, b.advance_to_s)
    assert c.backwards and c.advance_to_s == a.advance_to_s


def test_an_expected_lockstep_reads_no_port_until_a_realtime_feed_says_otherwise() -> None:
    clock = FeedClock(T0_S, expect_lockstep=True)
    assert not clock.reads_between_feeds
    step = clock.on_feed(feed(0.0), T0_S + 1.0, 0.0)
    assert step.interest_changed and clock.reads_between_feeds and clock.mode == Mode.REALTIME
    locked = FeedClock(T0_S, expect_lockstep=True)
    assert not locked.on_feed(feed(0.0, lockstep=True), T0_S + 1.0, 0.0).interest_changed


def test_a_realtime_feed_after_lockstep_reads_the_ports_between_feeds_again() -> None:
    clock = FeedClock(T0_S)
    a = clock.on_feed(feed(1.0, lockstep=True), T0_S + 1.0, 0.0)
    step = clock.on_feed(feed(1.1), T0_S + 1.1, a.advance_to_s)
    assert step.interest_changed and clock.reads_between_feeds
    assert clock.rate == 1.0  # the first realtime feed: nothing to measure the rate against
