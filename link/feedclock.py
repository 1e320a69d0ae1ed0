"""The radio network's clock: wall time until the sim's feed arrives, then the feed's sim time.

No sockets and no clock inside: every call takes the wall time (``wall_s``, seconds of a
monotonic clock, read by the caller) and returns what the link's time is, so the emulator
(:mod:`link.emulator`) only reads the clock and the tests choose its readings. Rules:

* Wall: before the first FEED link time is the wall clock since the emulator started.
* Offset: the first FEED pins its sim time to the link time it arrived at; from then on a
  feed's link time is its sim time plus that offset, so link time never jumps at the switch.
* Backwards: a feed whose link time is before the last feed's is counted and taken at the last
  feed's time (the network cannot run backwards).
* Lockstep (a FEED with LOCKSTEP): link time stands still between feeds; a step reads the
  ports at the link time the network had reached (the first step: the wall link time) and
  then runs the network to the feed's time, never backwards. Bytes read in a step were
  written during the frame that began at the previous lockstep feed, as long as the sim
  time between the two feeds; before the second feed there is no frame.
* Realtime (a FEED without LOCKSTEP): between feeds link time is extrapolated from the last
  feed at the rate sim time ran against the wall clock between the last two feeds (clamped to
  0.01 .. 1000), and by at most twice the last frame (1 s until a frame was seen), so a sim
  that stops does not leave the network running away from it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

from wire import feed as feedmod

IDLE_WAKE_S = 0.5  # the longest the emulator sleeps with nothing due (stop and stats requests)
RATE_MIN, RATE_MAX = 0.01, 1000.0  # realtime: the sim-time/wall-time rates believed
MIN_WALL_GAP_S = 1e-4  # realtime: feeds closer in wall time than this give no rate
FIRST_CAP_S = 1.0  # realtime: how far link time runs past a feed before a frame was seen


class Mode(enum.StrEnum):
    WALL = "wall"
    REALTIME = "realtime"
    LOCKSTEP = "lockstep"


class Frame(NamedTuple):
    """The sim frame a host wrote bytes in, as :meth:`link.network.Network.host_write` takes it:
    the host's delay then depends on the frame, not on when the emulator read the bytes."""

    start_s: float  # link time the frame began at
    length_s: float  # sim time between the frame's two feeds
    sim_start_us: int  # sim time the frame began at (names the frame)


@dataclass(frozen=True)
class FeedStep:
    """What one FEED asks of the emulator, in link time."""

    t_link_s: float  # the feed's link time (the last feed's when it went backwards)
    backwards: bool  # the feed's time was before the last feed's
    read_at_s: float  # lockstep: the link time the step's reads are stamped with
    frame: Frame | None  # lockstep: the frame those reads were written in
    advance_to_s: float  # run the network to this link time, then apply the positions
    interest_changed: bool  # whether ports are now read between feeds where they were not, or back


@dataclass
class FeedClock:
    """Create with the wall time the emulator started at; `expect_lockstep`: the sim will
    feed in lockstep, so no port is read between feeds even before the first FEED (an answer
    to the first frame read before it would be stamped with the wall clock)."""

    t0_wall_s: float
    expect_lockstep: bool = False
    mode: Mode = Mode.WALL
    offset_s: float = 0.0  # link time = sim time + offset, once a feed arrived
    feed_link_s: float = 0.0  # link time of the last feed (lockstep: what the network ran to)
    feed_wall_s: float = 0.0  # wall time the last feed arrived at
    rate: float = 1.0  # realtime: link seconds per wall second
    frame_s: float = 0.0  # realtime: link time between the last two feeds (the frame)
    cap_s: float | None = None  # realtime: the most link time runs past the last feed
    feed_sim_us: int = 0  # realtime: the last feed's sim time
    last_lockstep_sim_s: float | None = None  # lockstep: the previous feed's sim time
    have_feed: bool = False

    def now_s(self, wall_s: float) -> float:
        """Link time at wall time `wall_s`."""
        if self.mode == Mode.WALL:
            return wall_s - self.t0_wall_s
        if self.mode == Mode.LOCKSTEP:
            return self.feed_link_s
        dt = (wall_s - self.feed_wall_s) * self.rate
        if self.cap_s is not None and dt > self.cap_s:
            dt = self.cap_s
        return self.feed_link_s + dt

    @property
    def reads_between_feeds(self) -> bool:
        """Whether ports are read whenever they have bytes (else only at a lockstep FEED)."""
        return self.mode != Mode.LOCKSTEP and not self.expect_lockstep

    def timeout_s(self, next_event_s: float | None, wall_s: float, tick_s: float) -> float | None:
        """How long to wait for the ports before the network's next event (link time
        `next_event_s`) is due: never sooner than `tick_s` unless it is already due, never more
        than :data:`IDLE_WAKE_S`; None (no timeout) in lockstep, where only FEEDs move time."""
        if self.mode == Mode.LOCKSTEP:
            return None
        if next_event_s is None:
            return IDLE_WAKE_S
        dt = (next_event_s - self.now_s(wall_s)) / self.rate
        if dt <= 0:
            return 0.0
        return min(max(dt, tick_s), IDLE_WAKE_S)

    def read_stamp(self, wall_s: float) -> tuple[float, Frame | None]:
        """The link time and frame of bytes read between feeds: in realtime, once a frame is
        known, those of the frame they were written in (bytes the emulator reads together
        because it woke late stay apart); else the link time now."""
        if self.mode == Mode.REALTIME and self.frame_s > 0:
            return self.feed_link_s, Frame(self.feed_link_s, self.frame_s, self.feed_sim_us)
        return self.now_s(wall_s), None

    def on_feed(self, feed: feedmod.Feed, wall_s: float, network_now_s: float) -> FeedStep:
        """A FEED arrived at wall time `wall_s`; the network has run to `network_now_s`."""
        reads_before = self.reads_between_feeds
        t_sim = feed.time_s
        if not self.have_feed:
            self.feed_link_s = self.now_s(wall_s)
            self.offset_s = self.feed_link_s - t_sim
            self.feed_wall_s = wall_s
        t_link = t_sim + self.offset_s
        backwards = self.have_feed and t_link < self.feed_link_s
        if backwards:
            t_link = self.feed_link_s
        if feed.lockstep:
            read_at, frame, advance_to = self._lockstep(t_sim, t_link, wall_s, network_now_s)
        else:
            self.expect_lockstep = False  # a realtime feed after all
            read_at, frame = t_link, None
            advance_to = self._realtime(feed.time_usec, t_link, backwards, wall_s,
                                        network_now_s)
        self.feed_wall_s = wall_s
        self.have_feed = True
        return FeedStep(t_link, backwards, read_at, frame, advance_to,
                        self.reads_between_feeds != reads_before)

    def _lockstep(self, t_sim: float, t_link: float, wall_s: float,
                  network_now_s: float) -> tuple[float, Frame | None, float]:
        t_prev = network_now_s if self.mode == Mode.LOCKSTEP else self.now_s(wall_s)
        self.mode = Mode.LOCKSTEP
        t_new = max(t_link, t_prev)
        # The frame's length is the sim time between the two feeds, not link time: the first
        # step's t_prev is the wall clock's.
        last, self.last_lockstep_sim_s = self.last_lockstep_sim_s, t_sim
        frame = (Frame(t_prev, t_sim - last, int(round(last * 1e6)))
                 if last is not None and t_sim > last else None)
        self.feed_link_s = t_new
        return t_prev, frame, t_new

    def _realtime(self, time_usec: int, t_link: float, backwards: bool, wall_s: float,
                  network_now_s: float) -> float:
        self.feed_sim_us = time_usec
        if self.mode == Mode.REALTIME and not backwards:
            d_sim = t_link - self.feed_link_s
            d_wall = wall_s - self.feed_wall_s
            if d_sim > 0:
                self.frame_s = d_sim
            if d_sim > 0 and d_wall > MIN_WALL_GAP_S:
                self.rate = min(max(d_sim / d_wall, RATE_MIN), RATE_MAX)
                self.cap_s = 2.0 * d_sim
        # keep link time continuous: never behind what the network already ran
        now_link = max(network_now_s, t_link)
        self.mode = Mode.REALTIME
        self.feed_link_s = now_link
        if self.cap_s is None:
            self.cap_s = FIRST_CAP_S
        return now_link
