"""Fast MAVLink 2 packing and unpacking of the few messages sent every frame.

pymavlink builds a message object, then packs it through several layers (about 15 us), and
its parser walks a state machine per call (about 25 us per packet). At a lockstep frame rate
of 1000 frames/s for every UAV that is most of the budget, so the hot messages (HIL_SENSOR,
HIL_ACTUATOR_CONTROLS) go through these codecs instead. They are derived from pymavlink's own
generated definitions (struct format, CRC extra, message id, field order), so the bytes are
identical to pymavlink's and any MAVLink tool reads them; a test checks that.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

from wire import bytecount
from wire.hil import MAVLINK2_MAGIC, mavlink

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_x25crc = mavlink.x25crc
_mcrf4xx: Callable[[bytes, int], int] | None
try:  # pymavlink's own CRC backend, called once per packet instead of through its object
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx
except ImportError:  # pragma: no cover - pymavlink falls back to pure Python too
    _mcrf4xx = None


def _crc(data: bytes) -> int:
    """CRC-16/MCRF4XX (MAVLink's X.25) of `data`, crc_extra included by the caller."""
    if _mcrf4xx is not None:
        return _mcrf4xx(data, 0xFFFF)
    crc: int = _x25crc(data).crc  # pymavlink is untyped
    return crc


class MessageClass(Protocol):
    """What a codec reads of one of pymavlink's generated ``MAVLink_*_message`` classes."""

    id: int
    crc_extra: int
    unpacker: struct.Struct
    ordered_fieldnames: list[str]


class Sender(Protocol):
    """What a codec uses of a pymavlink ``MAVLink`` object: its addresses and sequence."""

    seq: int
    srcSystem: int
    srcComponent: int


class FastCodec:
    """Pack/unpack one unsigned MAVLink 2 message type."""

    def __init__(self, msgclass: MessageClass) -> None:
        self.msgclass = msgclass
        self.msgid: int = msgclass.id
        self.crc_extra = bytes([msgclass.crc_extra])
        self.payload = msgclass.unpacker
        self.names: list[str] = list(msgclass.ordered_fieldnames)

    def pack(self, codec: Sender, *wire_values: Any) -> bytes:
        """A packet from `codec`'s system/component, values in wire order (arrays flattened).

        Advances ``codec.seq`` as pymavlink's ``send`` does."""
        payload = self.payload.pack(*wire_values).rstrip(b"\0") or b"\0"
        head = _HEADER.pack(MAVLINK2_MAGIC, len(payload), 0, 0, codec.seq, codec.srcSystem,
                            codec.srcComponent, self.msgid & 0xFFFF, self.msgid >> 16)
        codec.seq = (codec.seq + 1) & 0xFF
        return head + payload + _CRC.pack(_crc(head[1:] + payload + self.crc_extra))

    def unpack(self, packet: bytes | memoryview) -> tuple[Any, ...] | None:
        """Wire-order values of a packet of this type; None if it is not one or is corrupt."""
        if len(packet) < 12 or packet[0] != MAVLINK2_MAGIC or packet[2] & 0x01:
            return None
        length = packet[1]
        if len(packet) != 12 + length:
            return None
        if (packet[7] | (packet[8] << 8) | (packet[9] << 16)) != self.msgid:
            return None
        if _crc(bytes(packet[1:10 + length]) + self.crc_extra) != \
                _CRC.unpack_from(packet, 10 + length)[0]:
            return None
        body = bytes(packet[10:10 + length])
        size = self.payload.size
        if length < size:
            body += b"\0" * (size - length)
        elif length > size:
            body = body[:size]
        return self.payload.unpack(body)


def packets(datagram: bytes) -> list[memoryview]:
    """The unsigned-or-signed MAVLink 2 packets of a datagram, split by their lengths."""
    out = []
    view = memoryview(datagram)
    pos = 0
    end = len(datagram)
    while pos + 12 <= end and view[pos] == MAVLINK2_MAGIC:
        length = 12 + view[pos + 1] + (13 if view[pos + 2] & 0x01 else 0)
        if pos + length > end:
            break
        out.append(view[pos:pos + length])
        pos += length
    return out


def message_id(packet: bytes | memoryview) -> int:
    return packet[7] | (packet[8] << 8) | (packet[9] << 16)


class HilSensor(NamedTuple):
    """HIL_SENSOR's fields (pymavlink's attribute names), from :data:`HIL_SENSOR`."""

    time_usec: int
    xacc: float
    yacc: float
    zacc: float
    xgyro: float
    ygyro: float
    zgyro: float
    xmag: float
    ymag: float
    zmag: float
    abs_pressure: float
    diff_pressure: float
    pressure_alt: float
    temperature: float
    fields_updated: int
    id: int


HIL_SENSOR = FastCodec(mavlink.MAVLink_hil_sensor_message)
HIL_ACTUATOR_CONTROLS = FastCodec(mavlink.MAVLink_hil_actuator_controls_message)
NAMED_VALUE_INT = FastCodec(mavlink.MAVLink_named_value_int_message)
assert tuple(HIL_SENSOR.names) == HilSensor._fields


def pack_actuators(codec: Sender, time_usec: int, controls: list[float], mode: int,
                   flags: int) -> bytes:
    return HIL_ACTUATOR_CONTROLS.pack(codec, time_usec, flags, *controls, mode)


def unpack_actuators(packet: bytes | memoryview) -> tuple[int, int, tuple[float, ...]] | None:
    """(time_usec, flags, controls[16]) of a HIL_ACTUATOR_CONTROLS packet."""
    v = HIL_ACTUATOR_CONTROLS.unpack(packet)
    if v is None:
        return None
    return v[0], v[1], v[2:18]


def pack_hil_sensor(codec: Sender, *values: Any) -> bytes:
    return HIL_SENSOR.pack(codec, *values)


def unpack_hil_sensor(packet: bytes | memoryview) -> HilSensor | None:
    v = HIL_SENSOR.unpack(packet)
    return None if v is None else HilSensor(*v)


def pack(msg: Any, codec: Sender) -> bytes:
    """Any pymavlink message packed by `codec`, advancing its sequence number like ``send``."""
    data: bytes = msg.pack(codec)
    codec.seq = (codec.seq + 1) & 0xFF
    return data


def pack_named_int(codec: Any, time_boot_ms: int, name: bytes, count: int) -> bytes:
    """NAMED_VALUE_INT (the lockstep byte counts of :mod:`wire.hil`): `count` modulo 2^32,
    sent as the int32 of the same bits (read it back with :func:`wire.bytecount.from_int32`)."""
    return NAMED_VALUE_INT.pack(codec, time_boot_ms & 0xFFFFFFFF, bytecount.to_int32(count),
                                name)


def unpack_named_int(packet: bytes | memoryview) -> tuple[bytes, int] | None:
    """(name without its padding, int32 value) of a NAMED_VALUE_INT packet."""
    v = NAMED_VALUE_INT.unpack(packet)
    return None if v is None else (v[2].rstrip(b"\0"), v[1])
