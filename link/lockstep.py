"""The lockstep byte accounting: what each radio port must deliver before a FEED's step.

No sockets and no clock inside: the emulator (:mod:`link.emulator`) reports the bytes it read
from and wrote to each radio's port and the wall time (``wall_s``) when it asks; the core says
how many bytes to read from which port, when a step's reads are done and what the ACK says.

Rules (the sim's side of them: :mod:`wire.feed`):

* Counts: the bytes read from and written to each radio's port are counted from the start,
  as uint32 that wrap (:mod:`wire.bytecount`), as the OBCs count theirs.
* Targets: a FEED's ``tx_bytes`` for a radio is what its OBC had written by then; that port is
  read up to that count and no further (what the OBC writes after the frame it reported belongs
  to the next FEED: reading it now would stamp it one frame early, a race with that OBC).
* First frame: a radio whose OBC has not reported a count yet is held at what was read, so what
  it wrote in answer to the first frame is read at the next FEED, which counts it, however fast
  that answer came.
* Draining: a count that goes backwards means a new OBC (or a reopened port) behind it, and a
  first FEED with ``seq`` > 0 means this emulator was restarted mid-run (no count is ours):
  such radios are from then on drained at each FEED instead of read to a count, as are the
  ports of radios the FEED does not name (the ground station's).
* Done: a step's reads are done when every target is reached and a pass over the ports found
  nothing more to drain; or when ``sync_timeout_s`` of wall time ran out with a target short
  (a sync timeout: the step goes on with what was read).
* ACK: echoes the FEED's seq and time with every radio's written count: an OBC that has read
  that count from its port has seen everything its radio emitted up to the feed's time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from wire import bytecount
from wire import feed as feedmod


@dataclass
class StepReads:
    """One FEED's reads. Per pass over the ready ports: :meth:`wait_s`, then for each ready
    port :meth:`limit` and :meth:`on_read`, then :meth:`done`."""

    targets: frozenset[int]  # radios read to a count at this step (indices 0..n-1)
    remaining: dict[int, int]  # bytes still to read for the targets not reached yet
    deadline_s: float  # wall time the reads give up at
    _first_pass: bool = True
    _progress: bool = False

    def wait_s(self, wall_s: float) -> float | None:
        """How long to wait for ready ports in this pass; None when time ran out first.

        The first pass and a pass with every target reached only take what is there."""
        first, self._first_pass = self._first_pass, False
        if not self.remaining:
            return 0.0
        left_s = self.deadline_s - wall_s
        if left_s <= 0:
            return None
        return 0.0 if first else left_s

    def limit(self, i: int) -> int | None:
        """How many bytes to read from radio i's ready port: None for all there is (drained),
        0 for none (its frame is complete)."""
        if i in self.targets:
            return self.remaining.get(i, 0)
        return None

    def on_read(self, i: int, n_bytes: int) -> bool:
        """`n_bytes` were read from radio i's port; True when its frame is complete, so that
        port is not watched again until the step is over."""
        self._progress |= n_bytes > 0
        if i not in self.targets:
            return False
        left = self.remaining.get(i, 0) - n_bytes
        if left <= 0:
            self.remaining.pop(i, None)
            return True
        self.remaining[i] = left
        return False

    def done(self) -> bool:
        """At the end of a pass: whether the reads are over (else the next pass begins)."""
        progress, self._progress = self._progress, False
        return not self.remaining and not progress


@dataclass
class LockstepCounts:
    """The byte counts of `n` radio ports and what each radio's OBC reported."""

    n: int
    read: list[int] = field(init=False)  # cumulative bytes read from each radio's port
    written: list[int] = field(init=False)  # cumulative bytes accepted for each radio's port
    last_target: list[int | None] = field(init=False)  # the last tx_bytes fed per radio
    draining: set[int] = field(default_factory=set)  # radios whose counts are not ours
    steps: int = 0  # lockstep FEEDs seen

    def __post_init__(self) -> None:
        self.read = [0] * self.n
        self.written = [0] * self.n
        self.last_target = [None] * self.n

    def on_read(self, i: int, n_bytes: int) -> None:
        self.read[i] = bytecount.add(self.read[i], n_bytes)

    def on_written(self, i: int, n_bytes: int) -> None:
        self.written[i] = bytecount.add(self.written[i], n_bytes)

    def begin_step(self, feed: feedmod.Feed, wall_s: float, sync_timeout_s: float) -> StepReads:
        """A lockstep FEED arrived: the reads its step makes, starting at wall time `wall_s`."""
        self.steps += 1
        if self.steps == 1 and feed.seq > 0:
            self.draining.update(range(self.n))
        targets = self.targets(feed)
        remaining = {i: bytecount.remaining(self.read[i], target)
                     for i, target in targets.items()
                     if not bytecount.reached(self.read[i], target)}
        return StepReads(frozenset(targets), remaining, wall_s + sync_timeout_s)

    def targets(self, feed: feedmod.Feed) -> dict[int, int]:
        """The read count each radio's port must reach at this FEED, for the radios read to a
        count (radio numbers outside the network are ignored)."""
        targets: dict[int, int] = {}
        for s in feed.nodes:
            if not 1 <= s.node <= self.n:
                continue
            i = s.node - 1
            if s.tx_bytes == feedmod.TX_BYTES_UNKNOWN:
                if self.last_target[i] is None and i not in self.draining:
                    targets[i] = self.read[i]
                continue
            last = self.last_target[i]
            if last is not None and not bytecount.reached(s.tx_bytes, last):
                self.draining.add(i)
            self.last_target[i] = s.tx_bytes
            if i not in self.draining:
                targets[i] = s.tx_bytes
        return targets

    def ack(self, feed: feedmod.Feed) -> feedmod.FeedAck:
        """The ACK of `feed`, with every radio's written count as it stands now."""
        return feedmod.FeedAck(feed.time_usec, feed.seq,
                               tuple((i + 1, self.written[i]) for i in range(self.n)))
