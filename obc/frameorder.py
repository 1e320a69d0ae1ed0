"""Lockstep sim frames put back in the sim's order when the network between hosts reorders them.

In lockstep the sim has at most two frames on their way to an OBC: frame k, and frame k + 1, sent
ahead once the radio network has acknowledged frame k (:mod:`sim.core`); frame k + 2 waits for
every answer to frame k. On one host they arrive in order. A network that reorders datagrams
within a flow (per-packet load balancing, a Wi-Fi retry) can deliver k + 1 first, and an OBC
that took it first would integrate its IMU out of order, sync its radio to the wrong count and
answer the frames in the wrong order: the run would no longer be the one-host run.

So the OBC process holds a frame that is exactly one period ahead of the frame it expects until
that frame arrives, then hands both on in sim-time order. A held frame also goes on when
anything else arrives (a restarted sim, a frame that is neither) or after ``wait_s`` of wall time
(the expected frame was lost: the sim's lockstep timeout deals with the OBC's silence on it).
Everything else goes on at once, as it came.

No sockets and no clock: the wall time is an argument.
"""

from __future__ import annotations

from dataclasses import dataclass

from wire import fastmav

WAIT_S = 0.5  # wall time a frame waits for the one before it; only a lost frame costs it


def frame_time_us(datagram: bytes) -> int | None:
    """The sim time of a sim datagram's frame (its last packet, HIL_SENSOR); None otherwise."""
    pkts = fastmav.packets(datagram)
    if not pkts or fastmav.message_id(pkts[-1]) != fastmav.HIL_SENSOR.msgid:
        return None
    values = fastmav.HIL_SENSOR.unpack(pkts[-1])  # wire order: time_usec first
    return None if values is None else int(values[0])


@dataclass
class Held:
    time_us: int
    datagram: bytes
    since_s: float  # wall time it arrived


@dataclass
class FrameOrder:
    """The sim's datagrams to one OBC, in lockstep, handed on in the sim's frame order."""

    period_us: int  # the sim's frame period (its IMU period)
    wait_s: float = WAIT_S
    expected_us: int = 0  # the frame due next: a run starts at t = 0
    held: Held | None = None
    reordered: int = 0  # frames that came before the one ahead of them, put back in order
    released_alone: int = 0  # held frames handed on without the frame before them

    def __post_init__(self) -> None:
        if self.period_us <= 0:
            raise ValueError(f"period_us must be positive, got {self.period_us}")

    @property
    def deadline_s(self) -> float | None:
        """Wall time by which :meth:`on_time` must be called (None: nothing held)."""
        return None if self.held is None else self.held.since_s + self.wait_s

    def on_datagram(self, datagram: bytes, now_s: float) -> list[bytes]:
        """A datagram from the sim's port at wall time `now_s`: what to take now, in order."""
        t_us = frame_time_us(datagram)
        held = self.held
        if held is None:
            if t_us is not None and t_us == self.expected_us + self.period_us:
                self.held = Held(t_us, datagram, now_s)
                return []
            self._took(t_us)
            return [datagram]
        self.held = None
        if t_us == self.expected_us:  # the frame the held one waited for
            self.reordered += 1
            self._took(t_us)
            self._took(held.time_us)
            return [datagram, held.datagram]
        self.released_alone += 1  # something else came: both go on, in sim-time order
        pair = [(held.time_us, held.datagram), (t_us, datagram)]
        if t_us is not None and t_us < held.time_us:
            pair.reverse()
        for t, _ in pair:
            self._took(t)
        return [d for _, d in pair]

    def on_time(self, now_s: float) -> list[bytes]:
        """The wall clock reached `now_s`: a frame held past its wait goes on alone."""
        held = self.held
        if held is None or now_s < held.since_s + self.wait_s:
            return []
        self.held = None
        self.released_alone += 1
        self._took(held.time_us)
        return [held.datagram]

    def _took(self, t_us: int | None) -> None:
        if t_us is not None:  # the sim's clock is the one clock: a jump back is followed
            self.expected_us = t_us + self.period_us
