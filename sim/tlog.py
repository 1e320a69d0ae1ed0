"""MAVLink telemetry logs (.tlog): each packet preceded by its time, 8 bytes big-endian us.

The format pymavlink's ``mavlogfile``, ``mavlogdump.py`` and MAVExplorer read. The writer
buffers in memory and hands the buffer to the kernel when flushed (the sim, writing live tlogs
with ``--tlog``, flushes every 0.2 s of wall time), so a killed process loses at most that much
and the file is always readable up to its last whole packet. ``swarm tlog`` writes them from
the journals (swarm/runs/tlogs.py).
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable
from pathlib import Path

from wire.fastmav import packets

_TS = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._buf = bytearray()

    def add_datagram(self, time_us: int, datagram: bytes) -> None:
        self.add_packets(time_us, packets(datagram))

    def add_packets(self, time_us: int, pkts: Iterable[bytes | memoryview]) -> None:
        stamp = _TS.pack(time_us)
        buf = self._buf
        for packet in pkts:
            buf += stamp
            buf += packet

    def flush(self) -> None:
        if self._buf and self._fd >= 0:
            with memoryview(self._buf) as view:
                done = 0
                while done < len(view):
                    done += os.write(self._fd, view[done:])
            self._buf.clear()

    def close(self) -> None:
        if self._fd >= 0:
            try:
                self.flush()
            finally:
                os.close(self._fd)
                self._fd = -1

    def close_quietly(self) -> None:
        """Close without writing what is buffered (after a failed write)."""
        self._buf.clear()
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
