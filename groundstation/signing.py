"""The ground station's MAVLink codec: its identity, and MAVLink 2 signing of what it sends.

Every packet the ground station sends goes through one :class:`GcsCodec`, whatever the link,
so that its signing timestamps form one increasing sequence: the OBCs keep one stream per
(link id, system, component) and refuse a timestamp that is not newer than the last one. The
timestamp is the wall clock (10 us since 2015-01-01, as the MAVLink signing spec says), never
less than the previous one plus one, so two packets sent in the same 10 us still differ.

Incoming telemetry is not checked: the OBCs do not sign it (see :mod:`obc.core`), and nothing
the ground station receives changes a vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from obc.signing import load_key, now_timestamp
from wire.hil import mavlink

GCS_SYSID = 255
GCS_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER


class GcsCodec:
    """Packs messages as the ground station (signed when it has a key)."""

    def __init__(self, key: bytes | None = None, link_id: int = 1, *, sysid: int = GCS_SYSID,
                 compid: int = GCS_COMPID, clock: Callable[[], int] = now_timestamp) -> None:
        self._mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._clock = clock
        self.signed = key is not None
        if key is not None:
            if len(key) != 32:
                raise ValueError("a MAVLink signing key has 32 bytes")
            self._mav.signing.secret_key = key
            self._mav.signing.link_id = link_id
            self._mav.signing.sign_outgoing = True

    def __repr__(self) -> str:  # never show the key
        return f"GcsCodec(signed={self.signed})"

    @property
    def sysid(self) -> int:
        return int(self._mav.srcSystem)

    def pack(self, msg: Any) -> bytes:
        """One packet, advancing the sequence number (and the signing timestamp)."""
        if self.signed:
            signing = self._mav.signing
            signing.timestamp = max(signing.timestamp, self._clock())
        data = bytes(msg.pack(self._mav))
        self._mav.seq = (self._mav.seq + 1) & 0xFF
        return data


def key_from(path: str | Path | None) -> bytes | None:
    """The key of a key file (hex or passphrase, see :func:`obc.signing.load_key`), or None."""
    return None if path is None else load_key(path)
