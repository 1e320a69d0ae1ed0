"""XBee API frame codec: framing, checksum, API mode 2 escaping, an incremental parser, builders.

Wire format (Digi, "API frame format" in every XBee user guide, e.g. XBee/XBee-PRO S2C 802.15.4
RF Module User Guide 90001500, and XBee/XBee-PRO RF Modules 802.15.4 v1.xEx product manual
90000982, "API Operation")::

    0x7E | length (2 bytes, MSB first, counts frame data only) | frame data | checksum

``checksum = 0xFF - (sum(frame data) & 0xFF)``, so a frame is valid when the sum of its frame data
and checksum is 0xFF. In API mode 2 (AP=2) every byte after the start delimiter that is 0x7E,
0x7D, 0x11 (XON) or 0x13 (XOFF) is sent as 0x7D followed by the byte XOR 0x20; length and
checksum are computed on the unescaped bytes.

Pure code, no I/O: the emulator, the node library and the tests share it.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

START = 0x7E
ESCAPE = 0x7D
XON = 0x11
XOFF = 0x13

# Frame types (Digi API frame identifiers).
TX64 = 0x00  # 802.15.4 TX request, 64-bit destination
TX16 = 0x01  # 802.15.4 TX request, 16-bit destination
AT_COMMAND = 0x08
AT_COMMAND_QUEUE = 0x09
TX_REQUEST = 0x10  # DigiMesh/Zigbee transmit request
EXPLICIT_TX = 0x11
REMOTE_AT = 0x17
RX64 = 0x80
RX16 = 0x81
AT_RESPONSE = 0x88
TX_STATUS_802 = 0x89
MODEM_STATUS = 0x8A
TX_STATUS = 0x8B
RX_PACKET = 0x90
REMOTE_AT_RESPONSE = 0x97

BROADCAST64 = 0x000000000000FFFF
BROADCAST16 = 0xFFFF
UNKNOWN16 = 0xFFFE

# Longest frame data the parser accepts. Larger than any frame either personality accepts or
# emits (at most 14 header bytes + 100 payload bytes), so an oversize request still reaches the
# firmware and gets its "payload too large" status, while a corrupt length field (up to 65535)
# cannot swallow the frames that follow it.
MAX_FRAME_DATA = 512
FRAME_OVERHEAD_BYTES = 4  # around the frame data: start delimiter, 2 length bytes, checksum

# Causes under which the parser counts what it drops.
GARBAGE = "garbage"  # bytes outside any frame while in sync
CHECKSUM = "checksum"
TRUNCATED = "truncated"  # API 2: a start delimiter arrived before the frame was complete
BAD_ESCAPE = "bad_escape"  # API 2: escape byte followed by a start delimiter
OVERSIZE_FRAME = "oversize_frame"  # length field above MAX_FRAME_DATA
EMPTY_FRAME = "empty_frame"  # length field 0 (no frame type)
PARSER_CAUSES = (GARBAGE, CHECKSUM, TRUNCATED, BAD_ESCAPE, OVERSIZE_FRAME, EMPTY_FRAME)


def checksum(frame_data: bytes) -> int:
    return 0xFF - (sum(frame_data) & 0xFF)


def escape(data: bytes) -> bytes:
    """API mode 2 escaping of `data` (0x7D first, so inserted escapes are not escaped again)."""
    if ESCAPE in data:
        data = data.replace(b"\x7d", b"\x7d\x5d")
    if START in data:
        data = data.replace(b"\x7e", b"\x7d\x5e")
    if XON in data:
        data = data.replace(b"\x11", b"\x7d\x31")
    if XOFF in data:
        data = data.replace(b"\x13", b"\x7d\x33")
    return data


def _unescape(data: bytes) -> tuple[bytes, bool]:
    """Unescaped bytes, and whether `data` ends in an escape byte still waiting for its byte."""
    i = data.find(ESCAPE)
    if i < 0:
        return bytes(data), False
    out = bytearray(data[:i])
    n = len(data)
    while i >= 0:
        if i + 1 >= n:
            return bytes(out), True
        out.append(data[i + 1] ^ 0x20)  # the escape applies to the next byte, whatever it is
        j = data.find(ESCAPE, i + 2)
        out += data[i + 2 : n if j < 0 else j]
        i = j
    return bytes(out), False


def unescape(data: bytes) -> bytes:
    """Inverse of :func:`escape`; raises ValueError on a trailing escape byte."""
    out, dangling = _unescape(data)
    if dangling:
        raise ValueError("escape byte 0x7D not followed by an escaped byte")
    return out


def encode_frame(frame_data: bytes, api_mode: int = 1) -> bytes:
    """The bytes on the wire for one frame in API mode 1 or 2."""
    n = len(frame_data)
    if not 0 < n <= 0xFFFF:
        raise ValueError(f"frame data length {n} outside 1..65535")
    body = bytes((n >> 8, n & 0xFF)) + frame_data + bytes((0xFF - (sum(frame_data) & 0xFF),))
    if api_mode == 2:
        body = escape(body)
    elif api_mode != 1:
        raise ValueError(f"api_mode {api_mode} is not 1 or 2")
    return b"\x7e" + body


class ParsedFrame(NamedTuple):
    data: bytes  # frame data: frame type byte first, checksum removed
    end: int  # stream offset just past the frame's last byte (for serial timing)


class FrameParser:
    """Incremental parser: feed it the bytes read from a port, get complete valid frames.

    Whatever cannot be a valid frame is dropped and counted in :attr:`errors` by cause (see
    ``PARSER_CAUSES``). After a bad frame the parser resynchronises on the next start delimiter
    after the bad frame's own delimiter, so a valid frame hidden behind a truncated one is found.
    Bytes skipped while resynchronising belong to the bad frame and are not counted again as
    garbage.
    """

    __slots__ = ("api_mode", "max_frame_data", "errors", "frames", "_buf", "_pos", "_resync")

    def __init__(self, api_mode: int = 1, max_frame_data: int = MAX_FRAME_DATA) -> None:
        if api_mode not in (1, 2):
            raise ValueError(f"api_mode {api_mode} is not 1 or 2")
        self.api_mode = api_mode
        self.max_frame_data = max_frame_data
        self.errors: dict[str, int] = {}
        self.frames = 0  # valid frames returned so far
        self._buf = bytearray()
        self._pos = 0  # stream offset of _buf[0]
        self._resync = False

    @property
    def position(self) -> int:
        """Stream offset just past the last byte fed."""
        return self._pos + len(self._buf)

    @property
    def pending(self) -> int:
        """Bytes held waiting for the rest of a frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget a partial frame (the port was closed and reopened)."""
        self._pos += len(self._buf)
        self._buf.clear()
        self._resync = False

    def _count(self, cause: str) -> None:
        self.errors[cause] = self.errors.get(cause, 0) + 1

    def _skip(self, i: int, s: int) -> None:
        # bytes in buf[i:s] are not part of any frame
        if s > i and not self._resync:
            self._count(GARBAGE)

    def feed(self, data: bytes) -> list[ParsedFrame]:
        buf = self._buf
        buf += data
        if self.api_mode == 1:
            out, i = self._feed_api1(buf)
        else:
            out, i = self._feed_api2(buf)
        if i:
            del buf[:i]
            self._pos += i
        self.frames += len(out)
        return out

    def _feed_api1(self, buf: bytearray) -> tuple[list[ParsedFrame], int]:
        out: list[ParsedFrame] = []
        n = len(buf)
        i = 0
        maxlen = self.max_frame_data
        while i < n:
            s = buf.find(0x7E, i)
            if s < 0:
                self._skip(i, n)
                return out, n
            self._skip(i, s)
            if n - s < 3:
                return out, s
            length = (buf[s + 1] << 8) | buf[s + 2]
            if length == 0 or length > maxlen:
                self._count(EMPTY_FRAME if length == 0 else OVERSIZE_FRAME)
                self._resync = True
                i = s + 1
                continue
            end = s + 4 + length
            if n < end:
                return out, s
            frame = bytes(buf[s + 3 : end - 1])
            if (sum(frame) + buf[end - 1]) & 0xFF != 0xFF:
                self._count(CHECKSUM)
                self._resync = True
                i = s + 1
                continue
            out.append(ParsedFrame(frame, self._pos + end))
            self._resync = False
            i = end
        return out, i

    def _feed_api2(self, buf: bytearray) -> tuple[list[ParsedFrame], int]:
        # In API 2 an unescaped 0x7E is always a start delimiter, so each frame is the segment
        # between two delimiters.
        out: list[ParsedFrame] = []
        n = len(buf)
        i = 0
        maxlen = self.max_frame_data
        while i < n:
            s = buf.find(0x7E, i)
            if s < 0:
                self._skip(i, n)
                return out, n
            self._skip(i, s)
            e = buf.find(0x7E, s + 1)
            closed = e >= 0
            if not closed:
                e = n
            u, broken = _unescape(bytes(buf[s + 1 : e]))
            if len(u) >= 2:
                length = (u[0] << 8) | u[1]
                if length == 0 or length > maxlen:
                    self._count(EMPTY_FRAME if length == 0 else OVERSIZE_FRAME)
                    self._resync = True
                    i = e
                    continue
                if len(u) >= length + 3:
                    frame = u[2 : 2 + length]
                    if (sum(frame) + u[2 + length]) & 0xFF != 0xFF:
                        self._count(CHECKSUM)
                        self._resync = True
                    else:
                        out.append(ParsedFrame(frame, self._pos + e))
                        self._resync = False
                        if len(u) > length + 3:
                            self._count(GARBAGE)
                    i = e
                    continue
            if not closed:
                return out, s
            self._count(BAD_ESCAPE if broken else TRUNCATED)
            self._resync = True
            i = e
        return out, i


# -- frame data builders (frame type byte first; wrap with encode_frame) ---------------------------

_TX64 = struct.Struct(">BBQB")
_TX16 = struct.Struct(">BBHB")
_TXREQ = struct.Struct(">BBQHBB")
_RX64 = struct.Struct(">BQBB")
_RX16 = struct.Struct(">BHBB")
_RXPKT = struct.Struct(">BQHB")
_TXST = struct.Struct(">BBHBBB")
_ATHDR = struct.Struct(">BB2s")


def build_tx64(frame_id: int, dest64: int, options: int, data: bytes) -> bytes:
    return _TX64.pack(TX64, frame_id, dest64, options) + data


def build_tx16(frame_id: int, dest16: int, options: int, data: bytes) -> bytes:
    return _TX16.pack(TX16, frame_id, dest16, options) + data


def build_tx_request(
    frame_id: int, dest64: int, data: bytes, *, dest16: int = UNKNOWN16, radius: int = 0,
    options: int = 0,
) -> bytes:
    return _TXREQ.pack(TX_REQUEST, frame_id, dest64, dest16, radius, options) + data


def build_rx64(source64: int, rssi_byte: int, options: int, data: bytes) -> bytes:
    return _RX64.pack(RX64, source64, rssi_byte, options) + data


def build_rx16(source16: int, rssi_byte: int, options: int, data: bytes) -> bytes:
    return _RX16.pack(RX16, source16, rssi_byte, options) + data


def build_rx_packet(source64: int, options: int, data: bytes, source16: int = UNKNOWN16) -> bytes:
    return _RXPKT.pack(RX_PACKET, source64, source16, options) + data


def build_tx_status_802(frame_id: int, status: int) -> bytes:
    return bytes((TX_STATUS_802, frame_id, status))


def build_tx_status(
    frame_id: int, delivery: int, *, retries: int = 0, dest16: int = UNKNOWN16, discovery: int = 0,
) -> bytes:
    return _TXST.pack(TX_STATUS, frame_id, dest16, min(retries, 255), delivery, discovery)


def build_at_command(frame_id: int, command: str, parameter: bytes = b"", *, queue: bool = False,
                     ) -> bytes:
    kind = AT_COMMAND_QUEUE if queue else AT_COMMAND
    return _ATHDR.pack(kind, frame_id, command.encode("ascii")) + parameter


def build_at_response(frame_id: int, command: bytes, status: int, value: bytes = b"") -> bytes:
    return bytes((AT_RESPONSE, frame_id)) + command[:2] + bytes((status,)) + value


def build_modem_status(status: int) -> bytes:
    return bytes((MODEM_STATUS, status))
