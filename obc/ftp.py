"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) from a server that offers no file service.

Ground stations download the parameters over MAVLink FTP first and fall back to
PARAM_REQUEST_LIST only when FTP fails: MAVProxy's `param fetch` and QGroundControl both do. An
OBC that stayed silent cost them their time-outs (MAVProxy: eleven tries, then `FTP: request
timed out`; its list came 11.6 s after it detected the vehicle, 1.6 s with the NAK). The MAVLink
FTP specification (https://mavlink.io/en/services/ftp.html) has the answer for a server that
does not support an operation: a NAK with error UnknownCommand. Every request gets it, so the
fallback comes at once.

Payload (the spec's "Payload Format"): seq_number uint16, session uint8, opcode uint8, size
uint8, req_opcode uint8, burst_complete uint8, padding uint8, offset uint32, then data. A reply
carries the request's seq_number + 1, its session, and its opcode in req_opcode; a NAK carries
the error code in data[0] with size 1. ACK and NAK are replies and are never answered (two
servers must not answer each other forever). Stateless: a request sent again (same sequence
number) gets the same NAK again, as the spec asks of a re-sent request.
"""

from __future__ import annotations

import struct

from wire.hil import mavlink

_HEADER = struct.Struct("<HBBBBBBI")
_PAYLOAD_LEN = 251  # FILE_TRANSFER_PROTOCOL.payload
_REPLIES = frozenset({mavlink.MAV_FTP_OPCODE_ACK, mavlink.MAV_FTP_OPCODE_NAK})


def reply(request: mavlink.MAVLink_file_transfer_protocol_message
          ) -> mavlink.MAVLink_file_transfer_protocol_message | None:
    """The NAK answering one FILE_TRANSFER_PROTOCOL request, or None for a reply (ACK/NAK)."""
    payload = bytes(request.payload)[:_HEADER.size].ljust(_HEADER.size, b"\0")
    seq, session, opcode, _size, _req, _burst, _pad, _offset = _HEADER.unpack(payload)
    if opcode in _REPLIES:
        return None
    nak = _HEADER.pack((seq + 1) & 0xFFFF, session, mavlink.MAV_FTP_OPCODE_NAK, 1, opcode, 0, 0,
                       0) + bytes([mavlink.MAV_FTP_ERR_UNKNOWNCOMMAND])
    return mavlink.MAVLink_file_transfer_protocol_message(
        0, request.get_srcSystem(), request.get_srcComponent(),
        list(nak.ljust(_PAYLOAD_LEN, b"\0")))
