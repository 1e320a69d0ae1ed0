"""The sim -> link feed: node positions, sim time and lockstep byte counts, over UDP.

The simulator sends one FEED datagram per step to the link emulator's feed port; in lockstep
the emulator answers each with an ACK datagram to the sender's address. All fields are
little-endian.

Header (24 bytes, both kinds)::

    offset size  field
    0      4     magic      b"SWLF"
    4      1     version    1
    5      1     kind       1 = FEED, 2 = ACK
    6      2     flags      uint16, bit 0 LOCKSTEP (FEED); 0 in an ACK
    8      4     seq        uint32, the sim's step counter; an ACK echoes its FEED's
    12     8     time_usec  uint64, sim time of the step (an ACK echoes it)
    20     2     count      uint16, number of node records that follow
    22     2     reserved   0

FEED node record (30 bytes)::

    0  2  node      uint16, radio number (1..N)
    2  8  east_m    float64, local frame, metres
    10 8  north_m   float64
    18 8  up_m      float64
    26 4  tx_bytes  uint32, cumulative bytes the node's OBC has written to its radio so far
                    (wrapping); 0xFFFFFFFF = unknown, do not wait

ACK node record (6 bytes), one per radio of the network::

    0  2  node      uint16
    2  4  rx_bytes  uint32, cumulative bytes the emulator has written to that radio's port

Semantics (decided by :mod:`link.lockstep` and :mod:`link.feedclock`, served by
:mod:`link.emulator`):

* Without a feed every node sits at its static position (the origin unless the ``link:``
  section says otherwise) and link time is the wall clock. Once a feed arrives, link time is the
  feed's sim time.
* FEED with LOCKSTEP: the emulator (1) reads every radio's port until it has read at least
  ``tx_bytes`` from that node (up to ``sync_timeout_s`` of wall time, then it counts a
  ``sync_timeouts`` and goes on), (2) handles the complete frames read as written at the
  *previous* feed's sim time, (3) advances the network to this feed's time and writes to the
  ports everything due by then, (4) sends the ACK with every radio's ``rx_bytes``. An OBC that
  has read ``rx_bytes`` from its port has seen everything the radio emitted up to that time.
  A node whose ``tx_bytes`` goes backwards (a restarted OBC counts from its own start), and
  every node when the first FEED an emulator sees has ``seq`` > 0 (it was restarted mid-run),
  is from then on drained at each FEED instead of read to its count: after such a fault the
  run goes on, no longer bit-exact.
* FEED without LOCKSTEP (realtime): positions and clock only; the emulator runs the network on
  its own timer between feeds, extrapolating sim time at the rate observed between feeds.

Positions in a feed apply from that feed's time on (the channel re-evaluates geometry at most
every 20 ms of sim time, see ``link.channel.GEOMETRY_PERIOD_S``).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

MAGIC = b"SWLF"
VERSION = 1
KIND_FEED = 1
KIND_ACK = 2
FLAG_LOCKSTEP = 0x0001
TX_BYTES_UNKNOWN = 0xFFFFFFFF

_HEADER = struct.Struct("<4sBBHIQHH")
_FEED_NODE = struct.Struct("<HdddI")
_FEED_NODE_DTYPE = np.dtype([("node", "<u2"), ("east_m", "<f8"), ("north_m", "<f8"),
                             ("up_m", "<f8"), ("tx_bytes", "<u4")])  # packed, as _FEED_NODE
_ACK_NODE = struct.Struct("<HI")
HEADER_BYTES = _HEADER.size
MAX_DATAGRAM_BYTES = 65507
MAX_FEED_NODES = (MAX_DATAGRAM_BYTES - HEADER_BYTES) // _FEED_NODE.size


class FeedError(ValueError):
    """A datagram that is not a valid feed/ack datagram."""


@dataclass(frozen=True)
class NodeState:
    node: int
    east_m: float
    north_m: float
    up_m: float
    tx_bytes: int = TX_BYTES_UNKNOWN


@dataclass(frozen=True)
class Feed:
    time_usec: int
    seq: int
    nodes: tuple[NodeState, ...]
    lockstep: bool = False

    @property
    def time_s(self) -> float:
        return self.time_usec * 1e-6


@dataclass(frozen=True)
class FeedAck:
    time_usec: int
    seq: int
    rx_bytes: tuple[tuple[int, int], ...]  # (node, cumulative bytes written to its port)


def encode_feed(feed: Feed) -> bytes:
    s = feed.nodes
    return encode_feed_arrays(feed.time_usec, feed.seq, [n.node for n in s],
                              [n.east_m for n in s], [n.north_m for n in s],
                              [n.up_m for n in s], [n.tx_bytes for n in s], feed.lockstep)


def encode_feed_arrays(time_usec: int, seq: int, node: Sequence[int] | NDArray[np.integer],
                       east_m: Sequence[float] | NDArray[np.float64],
                       north_m: Sequence[float] | NDArray[np.float64],
                       up_m: Sequence[float] | NDArray[np.float64],
                       tx_bytes: Sequence[int] | NDArray[np.integer], lockstep: bool) -> bytes:
    """A FEED from one array per field (the sim's per-frame path: one numpy pass, no objects)."""
    count = len(node)
    if count > MAX_FEED_NODES:
        raise ValueError(f"{count} nodes do not fit in one datagram")
    rec = np.empty(count, dtype=_FEED_NODE_DTYPE)
    rec["node"] = node
    rec["east_m"] = east_m
    rec["north_m"] = north_m
    rec["up_m"] = up_m
    rec["tx_bytes"] = np.asarray(tx_bytes, dtype=np.int64) & 0xFFFFFFFF
    flags = FLAG_LOCKSTEP if lockstep else 0
    return _HEADER.pack(MAGIC, VERSION, KIND_FEED, flags, seq & 0xFFFFFFFF, time_usec, count,
                        0) + rec.tobytes()


def encode_ack(ack: FeedAck) -> bytes:
    parts = [_HEADER.pack(MAGIC, VERSION, KIND_ACK, 0, ack.seq & 0xFFFFFFFF, ack.time_usec,
                          len(ack.rx_bytes), 0)]
    parts.extend(_ACK_NODE.pack(node, count & 0xFFFFFFFF) for node, count in ack.rx_bytes)
    return b"".join(parts)


def _header(data: bytes) -> tuple[int, int, int, int, int]:
    if len(data) < HEADER_BYTES:
        raise FeedError(f"datagram of {len(data)} bytes is shorter than the header")
    magic, version, kind, flags, seq, time_usec, count, _ = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise FeedError(f"bad magic {magic!r}")
    if version != VERSION:
        raise FeedError(f"unsupported feed version {version}")
    return kind, flags, seq, time_usec, count


def decode(data: bytes) -> Feed | FeedAck:
    kind, flags, seq, time_usec, count = _header(data)
    if kind == KIND_FEED:
        size = _FEED_NODE.size
        if len(data) != HEADER_BYTES + count * size:
            raise FeedError(f"FEED with {count} nodes must be {HEADER_BYTES + count * size} bytes")
        nodes = tuple(NodeState(*v) for v in _FEED_NODE.iter_unpack(data[HEADER_BYTES:]))
        return Feed(time_usec, seq, nodes, bool(flags & FLAG_LOCKSTEP))
    if kind == KIND_ACK:
        size = _ACK_NODE.size
        if len(data) != HEADER_BYTES + count * size:
            raise FeedError(f"ACK with {count} nodes must be {HEADER_BYTES + count * size} bytes")
        pairs = tuple(_ACK_NODE.iter_unpack(data[HEADER_BYTES:]))
        return FeedAck(time_usec, seq, pairs)
    raise FeedError(f"unknown datagram kind {kind}")


def decode_feed(data: bytes) -> Feed:
    msg = decode(data)
    if not isinstance(msg, Feed):
        raise FeedError("expected a FEED datagram, got an ACK")
    return msg


def decode_ack(data: bytes) -> FeedAck:
    msg = decode(data)
    if not isinstance(msg, FeedAck):
        raise FeedError("expected an ACK datagram, got a FEED")
    return msg
