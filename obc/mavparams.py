"""The MAVLink parameter protocol, served from a :class:`~obc.params.ParamTable`.

Per the MAVLink parameter protocol: PARAM_REQUEST_LIST is answered with every parameter
(PARAM_VALUE with param_count and param_index), PARAM_REQUEST_READ by name or index with that
one, and PARAM_SET with PARAM_VALUE carrying the value now in force: the new one when it was
accepted, the unchanged one when it was refused, together with a STATUSTEXT saying why. All
parameters are MAV_PARAM_TYPE_REAL32.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from obc.params import ParamRejected, ParamTable
from wire.hil import mavlink

PARAM_TYPE = mavlink.MAV_PARAM_TYPE_REAL32
STATUS_CHARS = 50  # STATUSTEXT.text


@dataclass(frozen=True)
class ParamChange:
    name: str
    old: float
    new: float


@dataclass
class ParamReply:
    messages: list[mavlink.MAVLink_message]  # to send back
    change: ParamChange | None = None
    refused: str | None = None


def _param_id(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0]


def _as_float32(value: float) -> float:
    # What a REAL32 carries on the wire, so the echo compares equal to what a client sent.
    wire: float = struct.unpack("<f", struct.pack("<f", value))[0]
    return wire


class ParamService:
    def __init__(self, table: ParamTable, sysid: int, compid: int) -> None:
        self.table = table
        self.sysid = sysid
        self.compid = compid
        self._status_id = 0  # id of the last chunked STATUSTEXT

    def value_message(self, name: str) -> mavlink.MAVLink_param_value_message:
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), _as_float32(self.table[name]), PARAM_TYPE, len(self.table),
            self.table.index(name))

    def _for_us(self, msg: mavlink.MAVLink_message) -> bool:
        return msg.target_system in (self.sysid, 0) and msg.target_component in (self.compid, 0)

    def handle(self, msg: mavlink.MAVLink_message) -> ParamReply | None:
        """Reply to a parameter-protocol message, or None when it is not one for us."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            if not self._for_us(msg):
                return None
            return ParamReply([self.value_message(n) for n in self.table])
        if kind == "PARAM_REQUEST_READ":
            if not self._for_us(msg):
                return None
            name = _param_id(msg.param_id)
            if msg.param_index >= 0:
                if msg.param_index >= len(self.table):
                    return self._refuse(None, f"param index {msg.param_index} out of range")
                name = self.table.name_at(msg.param_index)
            if name not in self.table:
                return self._refuse(None, f"{name}: unknown parameter")
            return ParamReply([self.value_message(name)])
        if kind == "PARAM_SET":
            if not self._for_us(msg):
                return None
            return self._set(_param_id(msg.param_id), float(msg.param_value), msg.param_type)
        return None

    def _set(self, name: str, value: float, param_type: int) -> ParamReply:
        if name not in self.table:
            return self._refuse(None, f"{name}: unknown parameter")
        if param_type != PARAM_TYPE:
            return self._refuse(name, f"{name}: param_type {param_type}, expected "
                                      f"{PARAM_TYPE} (REAL32)")
        old = self.table[name]
        try:
            new = self.table.set(name, value)
        except ParamRejected as exc:
            return self._refuse(name, str(exc))
        reply = ParamReply([self.value_message(name)])
        if new != old or math.copysign(1.0, new) != math.copysign(1.0, old):
            reply.change = ParamChange(name, old, new)
        return reply

    def status_text(self, text: str) -> list[mavlink.MAVLink_message]:
        """A warning STATUSTEXT; longer than 50 characters, MAVLink 2 chunks of one id.

        The MAVLink spec's chunking: chunk_seq 0, 1, ... of one non-zero id; a chunk shorter
        than 50 characters (or an empty one) ends the text.
        """
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= STATUS_CHARS:
            return [mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING, raw)]
        self._status_id = self._status_id % 0xFFFF + 1
        chunks = [raw[k:k + STATUS_CHARS] for k in range(0, len(raw), STATUS_CHARS)]
        if len(chunks[-1]) == STATUS_CHARS:
            chunks.append(b"")
        return [mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING, c,
                                                   self._status_id, i)
                for i, c in enumerate(chunks)]

    def refuse_set(self, msg: mavlink.MAVLink_message, text: str) -> list[mavlink.MAVLink_message]:
        """A PARAM_SET refused before it reached the table: the value in force and why."""
        name = _param_id(msg.param_id)
        messages = [self.value_message(name)] if name in self.table else []
        return messages + self.status_text(text)

    def _refuse(self, name: str | None, reason: str) -> ParamReply:
        messages = [self.value_message(name)] if name is not None else []
        return ParamReply(messages + self.status_text(f"PARAM refused: {reason}"),
                          refused=reason)
