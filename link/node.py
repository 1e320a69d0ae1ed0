"""Node side of the radio link: what an OBC or the ground station uses to talk to its XBee.

Three layers, from pure to I/O:

* :class:`XBeeStream`: the API-mode codec for one local radio. ``feed(bytes)`` returns events
  (:class:`RxPacket`, :class:`TxStatus`, :class:`AtResponse`, :class:`ModemStatus`);
  ``transmit(data, dest64)`` and ``at_command(...)`` return the bytes to write. No I/O, no clock:
  the deterministic OBC core embeds it and its journal replays it.
* :class:`MavlinkOverXBee`: MAVLink packets over the radio, the way MAVLink runs over any
  packet radio: each sender's payloads form one byte stream. A packet larger than the firmware's
  payload limit (NP) is split into consecutive frames; the receiver concatenates payloads per
  source address and frames MAVLink per source, so a lost fragment costs the packets it touches
  (the MAVLink CRC rejects them) and nothing else. Also pure.
* :class:`XBeeRadio`: a thin wrapper that opens the port with pyserial's ``serial_for_url``
  (a pty path, ``/dev/ttyUSB0`` or ``socket://host:port``), reads without blocking, exposes
  ``fileno()`` for select, and counts ``bytes_read`` / ``bytes_written`` (what an OBC reports in
  the lockstep handshake of :mod:`wire.feed`).

This module must stay light (the OBC imports it): no numpy, pymavlink only when MAVLink is used.
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from link import frames as F
from link.firmware import FIRMWARE_802, STATUS_NAMES, personality

MAVLINK_V1 = 0xFE
MAVLINK_V2 = 0xFD
_MAVLINK_SIGNED = 0x01
_MAVLINK_SIGNATURE_BYTES = 13
MAX_SOURCE_BUFFER = 4096  # bytes held per source while waiting for the rest of a packet


@dataclass(frozen=True, slots=True)
class RxPacket:
    source64: int | None  # None when the sender used a 16-bit address (802.15.4 RX16)
    source16: int | None
    rssi_dbm: float | None  # 802.15.4 only
    broadcast: bool
    data: bytes

    @property
    def source(self) -> int:
        """Key identifying the sender (64-bit address, else 16-bit address)."""
        return self.source64 if self.source64 is not None else (self.source16 or 0)


@dataclass(frozen=True, slots=True)
class TxStatus:
    frame_id: int
    status: int
    retries: int | None  # DigiMesh reports retries; 802.15.4 does not
    firmware: str

    @property
    def ok(self) -> bool:
        return self.status == 0

    @property
    def description(self) -> str:
        return STATUS_NAMES[self.firmware].get(self.status, f"status 0x{self.status:02X}")


@dataclass(frozen=True, slots=True)
class AtResponse:
    frame_id: int
    command: str
    status: int  # 0 OK, 1 ERROR, 2 invalid command, 3 invalid parameter
    value: bytes

    @property
    def ok(self) -> bool:
        return self.status == 0

    def as_int(self) -> int:
        return int.from_bytes(self.value, "big")


@dataclass(frozen=True, slots=True)
class ModemStatus:
    status: int


Event = RxPacket | TxStatus | AtResponse | ModemStatus


class XBeeStream:
    """API-frame codec of one local radio (firmware personality and AP mode as given)."""

    def __init__(self, firmware: str = FIRMWARE_802, api_mode: int = 1) -> None:
        self.personality = personality(firmware)
        self.firmware = firmware
        self.api_mode = api_mode
        self._parser = F.FrameParser(api_mode)
        self._unknown = 0
        self._malformed = 0
        self._frame_id = 0

    @property
    def max_payload(self) -> int:
        """Bytes of data one frame carries (the firmware's NP)."""
        return self.personality.max_payload

    @property
    def errors(self) -> dict[str, int]:
        """Dropped input by cause (parser causes, unknown_frame_type, malformed_frame)."""
        errors = dict(self._parser.errors)
        if self._unknown:
            errors["unknown_frame_type"] = self._unknown
        if self._malformed:
            errors["malformed_frame"] = self._malformed
        return errors

    def next_frame_id(self) -> int:
        """Frame ids cycle 1..255 (0 means "no status wanted")."""
        self._frame_id = self._frame_id % 255 + 1
        return self._frame_id

    @property
    def last_frame_id(self) -> int:
        return self._frame_id

    # -- to the radio --------------------------------------------------------------------------
    def transmit(self, data: bytes, dest64: int | None = None, *, want_status: bool = True,
                 ack: bool = True) -> bytes:
        """Bytes of one transmit request; `dest64` None = broadcast. Frame id: last_frame_id."""
        if len(data) > self.max_payload:
            raise ValueError(f"payload of {len(data)} bytes exceeds the {self.firmware} limit "
                             f"of {self.max_payload} (NP); split it (see MavlinkOverXBee)")
        fid = self.next_frame_id() if want_status else 0
        dest = F.BROADCAST64 if dest64 is None else dest64
        options = 0 if ack else 0x01
        if self.firmware == FIRMWARE_802:
            frame = F.build_tx64(fid, dest, options, data)
        else:
            # Broadcast radius 1: every radio of a swarm hears the others directly, and a
            # radius of 0 (NH hops) would have every radio repeat every broadcast MT + 1 times.
            frame = F.build_tx_request(fid, dest, data, radius=1 if dest64 is None else 0,
                                       options=options)
        return F.encode_frame(frame, self.api_mode)

    def at_command(self, command: str, parameter: bytes = b"") -> bytes:
        """Bytes of a local AT command (query when `parameter` is empty)."""
        if len(command) != 2 or not command.isascii():
            raise ValueError(f"AT command {command!r} must be two ASCII characters")
        return F.encode_frame(F.build_at_command(self.next_frame_id(), command.upper(),
                                                 parameter), self.api_mode)

    # -- from the radio ------------------------------------------------------------------------
    def feed(self, data: bytes) -> list[Event]:
        events: list[Event] = []
        for frame in self._parser.feed(data):
            event = self._decode(frame.data)
            if event is not None:
                events.append(event)
        return events

    def _decode(self, d: bytes) -> Event | None:
        kind = d[0]
        n = len(d)
        if kind == F.RX64 and n >= 11:
            src, rssi, opts = struct.unpack_from(">QBB", d, 1)
            return RxPacket(src, None, -float(rssi), bool(opts & 0x02), d[11:])
        if kind == F.RX16 and n >= 5:
            src16, rssi, opts = struct.unpack_from(">HBB", d, 1)
            return RxPacket(None, src16, -float(rssi), bool(opts & 0x02), d[5:])
        if kind == F.RX_PACKET and n >= 12:
            src, src16, opts = struct.unpack_from(">QHB", d, 1)
            return RxPacket(src, None if src16 == F.UNKNOWN16 else src16, None,
                            bool(opts & 0x02), d[12:])
        if kind == F.TX_STATUS_802 and n >= 3:
            return TxStatus(d[1], d[2], None, self.firmware)
        if kind == F.TX_STATUS and n >= 7:
            return TxStatus(d[1], d[5], d[4], self.firmware)
        if kind == F.AT_RESPONSE and n >= 5:
            return AtResponse(d[1], d[2:4].decode("ascii", "replace"), d[4], d[5:])
        if kind == F.MODEM_STATUS and n >= 2:
            return ModemStatus(d[1])
        if kind in (F.RX64, F.RX16, F.RX_PACKET, F.TX_STATUS_802, F.TX_STATUS, F.AT_RESPONSE,
                    F.MODEM_STATUS):
            self._malformed += 1
        else:
            self._unknown += 1
        return None


# -- MAVLink over the radio ---------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class MavlinkPacket:
    """A MAVLink message received over the radio, with who sent it."""

    source64: int | None
    source16: int | None
    rssi_dbm: float | None
    broadcast: bool
    message: Any  # pymavlink MAVLink_message


def _default_mavlink() -> Any:
    from pymavlink.dialects.v20 import common

    return common.MAVLink(None)


def mavlink_packet_length(head: bytes | bytearray) -> int | None:
    """Total length of the MAVLink packet starting `head` (None until enough header bytes)."""
    if not head:
        return None
    if head[0] == MAVLINK_V2:
        if len(head) < 3:
            return None
        signed = head[2] & _MAVLINK_SIGNED
        return 12 + head[1] + (_MAVLINK_SIGNATURE_BYTES if signed else 0)
    if head[0] == MAVLINK_V1:
        if len(head) < 2:
            return None
        return 8 + head[1]
    return None


class _Source:
    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray()


class MavlinkOverXBee:
    """MAVLink packets over an :class:`XBeeStream`: fragmentation out, per-source framing in."""

    def __init__(self, stream: XBeeStream, mavlink_factory: Callable[[], Any] | None = None,
                 ignore: Callable[[int, int], bool] | None = None) -> None:
        """`ignore(sysid, msgid)`: unsigned MAVLink 2 packets it is true for are checked (CRC)
        and counted in ``ignored`` but not decoded: a UAV among N hears N - 1 broadcasts for
        every one it uses, and decoding them all is most of its radio cost at large N."""
        self.stream = stream
        self._mav = (mavlink_factory or _default_mavlink)()
        self._ignore = ignore
        self.ignored = 0
        # what the dialect's decoder raises on a bad packet (each dialect has its own MAVError)
        dialect = sys.modules[type(self._mav).__module__]
        self._dialect = dialect
        self._decode_errors: tuple[type[BaseException], ...] = (
            dialect.MAVError, struct.error, IndexError, ValueError)
        self._sources: dict[int, _Source] = {}
        self.errors: dict[str, int] = {}
        self.last_frame_ids: list[int] = []

    def _count(self, cause: str, k: int = 1) -> None:
        self.errors[cause] = self.errors.get(cause, 0) + k

    def send(self, packet: bytes, dest64: int | None = None, *, want_status: bool = True,
             ) -> bytes:
        """Bytes to write for one MAVLink packet (several frames if it exceeds NP)."""
        if not packet:
            raise ValueError("empty MAVLink packet")
        step = self.stream.max_payload
        out = []
        self.last_frame_ids = []
        for k in range(0, len(packet), step):
            out.append(self.stream.transmit(packet[k:k + step], dest64, want_status=want_status))
            self.last_frame_ids.append(self.stream.last_frame_id if want_status else 0)
        return b"".join(out)

    def feed(self, data: bytes) -> list[Any]:
        """Radio bytes in; MavlinkPacket for each message, other events passed through."""
        return self.feed_events(self.stream.feed(data))

    def feed_events(self, events: Iterable[Event]) -> list[Any]:
        out: list[Any] = []
        for ev in events:
            if isinstance(ev, RxPacket):
                for msg in self._receive(ev):
                    out.append(MavlinkPacket(ev.source64, ev.source16, ev.rssi_dbm,
                                             ev.broadcast, msg))
            else:
                out.append(ev)
        return out

    def _receive(self, ev: RxPacket) -> list[Any]:
        src = self._sources.get(ev.source)
        if src is None:
            src = self._sources[ev.source] = _Source()
        data = ev.data
        if src.buf and data and data[0] in (MAVLINK_V1, MAVLINK_V2):
            # A partial packet is pending but this frame starts a complete valid packet: the
            # fragment that should have finished the pending one was lost.
            total = mavlink_packet_length(data)
            if total is not None and total <= len(data) and self._decode(data[:total]):
                self._count("mavlink_truncated")
                src.buf.clear()
        src.buf += data
        msgs = self._extract(src.buf)
        if len(src.buf) > MAX_SOURCE_BUFFER:
            self._count("mavlink_overflow")
            src.buf.clear()
        return msgs

    def _decode(self, packet: bytes | bytearray) -> Any | None:
        try:
            msg = self._mav.decode(bytearray(packet))
        except self._decode_errors:
            return None
        if msg.get_type() == "UNKNOWN" or msg.get_type().startswith("UNKNOWN_"):
            return None  # unknown message id: its CRC cannot be checked
        return msg

    def _crc_ok(self, buf: bytearray, j: int, total: int) -> bool:
        """Whether the unsigned MAVLink 2 packet at ``buf[j:j + total]`` has a valid CRC."""
        cls = self._dialect.mavlink_map.get(buf[j + 7] | buf[j + 8] << 8 | buf[j + 9] << 16)
        if cls is None:
            return False
        crc = self._dialect.x25crc(bytes(buf[j + 1:j + total - 2]))
        crc.accumulate(bytes([cls.crc_extra]))
        value: int = crc.crc  # pymavlink is untyped
        return value == buf[j + total - 2] | buf[j + total - 1] << 8

    def _extract(self, buf: bytearray) -> list[Any]:
        msgs: list[Any] = []
        i = 0
        n = len(buf)
        while i < n:
            j2 = buf.find(MAVLINK_V2, i)
            j1 = buf.find(MAVLINK_V1, i)
            j = j2 if j1 < 0 else j1 if j2 < 0 else min(j1, j2)
            if j < 0:
                self._count("mavlink_garbage_bytes", n - i)
                i = n
                break
            if j > i:
                self._count("mavlink_garbage_bytes", j - i)
            total = mavlink_packet_length(buf[j:j + 3])
            if total is None or n - j < total:
                i = j
                break
            if self._ignore is not None and buf[j] == MAVLINK_V2 and \
                    not buf[j + 2] & _MAVLINK_SIGNED and \
                    self._ignore(buf[j + 5], buf[j + 7] | buf[j + 8] << 8 | buf[j + 9] << 16):
                if self._crc_ok(buf, j, total):
                    self.ignored += 1
                    i = j + total
                else:
                    self._count("mavlink_bad_packet")
                    i = j + 1
                continue
            msg = self._decode(buf[j:j + total])
            if msg is None:
                self._count("mavlink_bad_packet")
                i = j + 1
                continue
            msgs.append(msg)
            i = j + total
        del buf[:i]
        return msgs


# -- I/O ----------------------------------------------------------------------------------------

class XBeeRadio:
    """A local XBee on a serial port (emulated or real), read without blocking."""

    def __init__(self, url: str, *, firmware: str = FIRMWARE_802, api_mode: int = 1,
                 baud: int = 115200) -> None:
        import serial  # pyserial; imported here so the pure parts above need nothing

        self.url = url
        self.stream = XBeeStream(firmware, api_mode)
        self._port = serial.serial_for_url(url, baudrate=baud, timeout=0)
        self.bytes_read = 0  # cumulative; the lockstep handshake uses them modulo 2**32
        self.bytes_written = 0

    def fileno(self) -> int:
        return self._port.fileno()

    def read(self) -> bytes:
        """Whatever has arrived (possibly b"")."""
        data = self._port.read(65536)
        self.bytes_read += len(data)
        return bytes(data)

    def write(self, data: bytes) -> None:
        self._port.write(data)
        self.bytes_written += len(data)

    def poll(self) -> list[Event]:
        return self.stream.feed(self.read())

    def send(self, data: bytes, dest64: int | None = None, *, want_status: bool = True) -> int:
        """Transmit one payload; returns its frame id (0 when no status was asked for)."""
        self.write(self.stream.transmit(data, dest64, want_status=want_status))
        return self.stream.last_frame_id if want_status else 0

    def at(self, command: str, parameter: bytes = b"") -> int:
        """Send a local AT command; returns its frame id (the answer is an AtResponse)."""
        self.write(self.stream.at_command(command, parameter))
        return self.stream.last_frame_id

    def close(self) -> None:
        self._port.close()

    def __enter__(self) -> XBeeRadio:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
