"""A control law's broadcast payload on the radio: MAVLink TUNNEL, written once for both ends.

A law may give a few numbers to broadcast with the UAV's own state (:class:`obc.laws.base.
LawOutput.payload`: DCF's phase about the target, for example). They go out in the same radio
burst as GLOBAL_POSITION_INT, as one TUNNEL message (``common`` dialect, id 385): target system
and component 0 (everyone), ``payload_type`` :data:`PAYLOAD_TYPE` (in the range MAVLink leaves
to private use, 32768-65535), ``payload`` = the sender's sim time in ms (uint32, little-endian)
then each value as a little-endian IEEE 754 double; ``payload_length`` counts those bytes.
"""

from __future__ import annotations

import struct

from wire.hil import mavlink

PAYLOAD_TYPE = 32770  # swarm-hils control-law payload
MAX_VALUES = 15  # 4 + 15 * 8 = 124 of TUNNEL's 128 payload bytes
_STAMP = struct.Struct("<I")


def message(time_ms: int, values: tuple[float, ...]) -> mavlink.MAVLink_tunnel_message:
    """The TUNNEL message of `values` stamped with the sender's sim time `time_ms`."""
    if len(values) > MAX_VALUES:
        raise ValueError(f"a law payload holds at most {MAX_VALUES} values, not {len(values)}")
    body = _STAMP.pack(time_ms & 0xFFFFFFFF) + struct.pack(f"<{len(values)}d", *values)
    return mavlink.MAVLink_tunnel_message(0, 0, PAYLOAD_TYPE, len(body),
                                          list(body.ljust(128, b"\0")))


def decode(msg: mavlink.MAVLink_tunnel_message) -> tuple[float, tuple[float, ...]] | None:
    """(sender's sim time s, values) of a law payload, or None if it is not a well-formed one."""
    n = msg.payload_length
    if msg.payload_type != PAYLOAD_TYPE or n < _STAMP.size or (n - _STAMP.size) % 8:
        return None
    body = bytes(msg.payload[:n])
    (stamp_ms,) = _STAMP.unpack_from(body)
    count = (n - _STAMP.size) // 8
    return stamp_ms * 1e-3, struct.unpack_from(f"<{count}d", body, _STAMP.size)
