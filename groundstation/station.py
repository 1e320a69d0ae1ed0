"""A live ground station: its links, its model of the swarm and its parameter operations.

:meth:`GroundStation.pump` is the one I/O step: wait (select) for the links, hand what arrived
to the :class:`~groundstation.swarmstate.SwarmState` and the
:class:`~groundstation.paramclient.ParamClient`, send the requests that are due, and send the
ground station's own HEARTBEAT once a second (MAVLink's convention; it is also what makes each
OBC count us as a ground station on UDP). The interactive terminal and the one-shot commands
are both loops around it.
"""

from __future__ import annotations

import selectors
import time
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from groundstation.links import Link
from groundstation.paramclient import ParamClient, ParamOp
from groundstation.swarmstate import SwarmState
from wire.hil import mavlink

L = TypeVar("L", bound=Link)

HEARTBEAT_PERIOD_S = 1.0
PACED_WAKE_S = 0.01


def gcs_heartbeat() -> Any:
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, mavlink.MAV_STATE_ACTIVE, 3)


class GroundStation:
    def __init__(self, links: list[Link], state: SwarmState, *, command_link: Link | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not links:
            raise ValueError("a ground station needs at least one link")
        self.links = links
        self.command_link = command_link or links[0]  # where parameter requests go
        self.state = state
        self.params = ParamClient()
        self.clock = clock
        self._sel = selectors.DefaultSelector()
        for link in links:
            self._sel.register(link.fileno(), selectors.EVENT_READ, link)
        self._next_heartbeat = 0.0

    def now(self) -> float:
        return self.clock()

    def link_of(self, kind: type[L]) -> L | None:
        """The first link of class `kind` (a RadioLink, a UdpLink), if it has one."""
        return next((ln for ln in self.links if isinstance(ln, kind)), None)

    def pump(self, timeout_s: float, extra: Iterable[Any] = ()) -> list[Any]:
        """Wait up to `timeout_s` for traffic, then handle everything that is due.

        `extra` are other files to wait on (the terminal); those that are readable are
        returned."""
        now = self.now()
        if now >= self._next_heartbeat:
            hb = gcs_heartbeat()
            for link in self.links:
                link.send(hb, None, now)
            self._next_heartbeat = now + HEARTBEAT_PERIOD_S
        wait = max(0.0, min(timeout_s, self._next_heartbeat - now))
        if any(link.queued for link in self.links):
            wait = min(wait, PACED_WAKE_S)  # a paced radio has packets waiting
        extra = list(extra)
        for f in extra:
            self._sel.register(f, selectors.EVENT_READ, None)
        try:
            events = self._sel.select(wait)
        finally:
            for f in extra:
                self._sel.unregister(f)
        ready = []
        for key, _ in events:
            link = key.data
            if link is None:
                ready.append(key.fileobj)
                continue
            t = self.now()
            for rec in link.receive(t):
                self.state.update(rec.message, rec.link, t, rec.rssi_dbm)
                self.params.on_message(rec.message, t)
        t = self.now()
        for sysid, msg in self.params.poll(t):
            self.command_link.send(msg, sysid, t)
        for link in self.links:
            link.flush(t)
        return ready

    def run(self, ops: Iterable[ParamOp], timeout_s: float) -> list[ParamOp]:
        """Start `ops` and pump until every one is done (or `timeout_s` passes)."""
        ops = [self.params.add(op) for op in ops]
        deadline = self.now() + timeout_s
        while any(not op.done for op in ops) and self.now() < deadline:
            self.pump(0.05)
        return ops

    def wait_for(self, ready: Callable[[], bool], timeout_s: float) -> bool:
        """Pump until `ready()` (True) or `timeout_s` passes (False)."""
        deadline = self.now() + timeout_s
        while not ready():
            if self.now() >= deadline:
                return False
            self.pump(0.05)
        return True

    def close(self) -> None:
        self._sel.close()
        for link in self.links:
            link.close()
