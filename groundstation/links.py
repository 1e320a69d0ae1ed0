"""How the ground station reaches the UAVs: UDP to every OBC, or its own XBee radio.

Both links do the same three things: :meth:`receive` what has arrived (never blocking),
:meth:`send` a message to one UAV (or every UAV), and expose :meth:`fileno` for select. They
pack with the one :class:`~groundstation.signing.GcsCodec` they are given, so every packet the
ground station sends is numbered and, with a key, signed in one sequence.

* :class:`UdpLink`: one socket; it sends to each OBC's ground-station port (the OBC takes every
  sender as a ground station and sends it all its telemetry). Which address is which UAV is
  known from the run directory, else learnt from who answers.
* :class:`RadioLink`: the ground station's node of the radio network (a serial port speaking
  XBee API frames: the emulated radio's pty, or a real XBee). Requests go unicast to the UAV's
  64-bit address once it has been heard (acknowledged, retried by the MAC), else broadcast;
  heartbeats are broadcast. What it sends is paced, one packet per ``RADIO_GAP_S``: requests
  to several UAVs sent at once make them all answer at once, and the answers collide on air or
  overflow the ground-station radio's 202-byte serial buffer (both modelled by the emulator,
  as on the real XBee). It also accounts the radio load (:class:`LinkLoad`).
"""

from __future__ import annotations

import socket
from collections import deque
from dataclasses import dataclass
from typing import Any

from groundstation.signing import GcsCodec
from groundstation.swarmstate import LinkLoad
from link.channel import RF_BITRATE_BPS
from link.firmware import personality
from link.node import MavlinkOverXBee, MavlinkPacket, RxPacket, TxStatus, XBeeRadio
from wire import hil
from wire.hil import mavlink

RADIO_GAP_S = 0.03  # wall time between two packets the ground station puts on the radio


@dataclass(frozen=True)
class Received:
    message: Any  # a pymavlink message
    link: str  # "udp" or "radio"
    rssi_dbm: float | None = None


class UdpLink:
    name = "udp"

    def __init__(self, codec: GcsCodec, addresses: list[tuple[str, int]],
                 known: dict[int, tuple[str, int]] | None = None) -> None:
        self.codec = codec
        self.addresses = list(addresses)
        self._by_sysid = dict(known or {})
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("0.0.0.0", 0))
        self._sock.setblocking(False)
        self._parser = hil.new_mavlink(codec.sysid, 0)
        self.bytes_in = 0
        self.bytes_out = 0
        self.errors = 0
        self.send_errors = 0  # datagrams the system refused (an OBC not listening, yet or now)

    def fileno(self) -> int:
        return self._sock.fileno()

    def receive(self, now_s: float) -> list[Received]:
        out: list[Received] = []
        while True:
            try:
                data, addr = self._sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:  # e.g. ICMP port unreachable from an OBC that is not there yet
                self.errors += 1
                continue
            self.bytes_in += len(data)
            try:
                msgs = self._parser.parse_buffer(data) or []
            except mavlink.MAVError:
                self.errors += 1
                continue
            for msg in msgs:
                if msg.get_type() == "BAD_DATA":
                    self.errors += 1
                    continue
                if msg.get_srcComponent() == hil.OBC_COMPID:
                    self._by_sysid.setdefault(msg.get_srcSystem(), (addr[0], addr[1]))
                out.append(Received(msg, self.name))

    def send(self, msg: Any, sysid: int | None, now_s: float) -> None:
        data = self.codec.pack(msg)
        targets = [self._by_sysid[sysid]] if sysid in self._by_sysid else self.addresses
        for addr in targets:
            try:
                self._sock.sendto(data, addr)
            except OSError:
                # An OBC that is not listening (yet) refuses; the next send tries again, and
                # the screen shows the count (a UAV that never comes up is seen there).
                self.send_errors += 1
                continue
            self.bytes_out += len(data)

    def flush(self, now_s: float) -> None:
        """Nothing waits on UDP."""

    @property
    def queued(self) -> int:
        return 0  # every datagram goes when it is sent

    def close(self) -> None:
        self._sock.close()


class RadioLink:
    name = "radio"

    def __init__(self, codec: GcsCodec, url: str, *, firmware: str = "802.15.4",
                 api_mode: int = 1, baud: int = 115200) -> None:
        self.codec = codec
        self.url = url
        self.radio = XBeeRadio(url, firmware=firmware, api_mode=api_mode, baud=baud)
        self._mox = MavlinkOverXBee(self.radio.stream,
                                    lambda: hil.new_mavlink(codec.sysid, 0))
        self._by_sysid: dict[int, int] = {}
        self.load = LinkLoad(personality(firmware).air_overhead_bytes, RF_BITRATE_BPS)
        self.tx_failures = 0
        self._queue: deque[tuple[bytes, int | None]] = deque()
        self._next_send_s = 0.0

    @property
    def bytes_in(self) -> int:
        return self.radio.bytes_read

    @property
    def errors(self) -> dict[str, int]:
        return {**self.radio.stream.errors, **self._mox.errors}

    def fileno(self) -> int:
        return self.radio.fileno()

    def receive(self, now_s: float) -> list[Received]:
        data = self.radio.read()
        if not data:
            return []
        self.load.serial_in(now_s, len(data))
        events = self.radio.stream.feed(data)
        for ev in events:
            if isinstance(ev, RxPacket):
                self.load.frame_on_air(now_s, len(ev.data))
        out: list[Received] = []
        for ev in self._mox.feed_events(events):
            if isinstance(ev, MavlinkPacket):
                msg = ev.message
                if msg.get_srcComponent() == hil.OBC_COMPID and ev.source64 is not None:
                    self._by_sysid[msg.get_srcSystem()] = ev.source64
                out.append(Received(msg, self.name, ev.rssi_dbm))
            elif isinstance(ev, TxStatus) and not ev.ok:
                self.tx_failures += 1
        return out

    def knows(self, sysid: int) -> bool:
        return sysid in self._by_sysid

    def send(self, msg: Any, sysid: int | None, now_s: float) -> None:
        """Queue one message (packed now, so its signature timestamp is in send order)."""
        dest = self._by_sysid.get(sysid) if sysid is not None else None
        self._queue.append((self.codec.pack(msg), dest))
        self.flush(now_s)

    def flush(self, now_s: float) -> None:
        """Put the next queued packet on the radio when its turn has come."""
        if not self._queue or now_s < self._next_send_s:
            return
        packet, dest = self._queue.popleft()
        step = self.radio.stream.max_payload
        for k in range(0, len(packet), step):
            self.load.frame_on_air(now_s, min(step, len(packet) - k))
        self.radio.write(self._mox.send(packet, dest, want_status=dest is not None))
        self._next_send_s = now_s + RADIO_GAP_S

    @property
    def queued(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        self.radio.close()


Link = UdpLink | RadioLink  # what a GroundStation pumps
