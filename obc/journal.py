"""The OBC journal: every input the core processed and every output it produced, in order.

File layout (all integers little-endian)::

    b"SWJ2"  u32 header_len  header (UTF-8 JSON: the core's config and initial parameters,
                                     and the provenance of the software that wrote it)
    u32 crc32(header)
    blocks: b"SWJb" u32 body_len u32 first_record u32 records u8 flags u32 crc  body

One block per flush. Its body is raw deflate (zlib level 1) of its records, ended with a sync
flush so that the block decodes completely; ``crc`` is the CRC-32 of the block's fields after
the sync word and of its body. Blocks share one deflate stream (its 32 KiB window is where the
compression comes from) for a *segment* of about :data:`SEGMENT_RAW_BYTES` of records; a block
with flag :data:`NEW_SEGMENT` starts a fresh stream, so damage costs at most the rest of its
segment. ``first_record`` numbers records from the start of the journal: a reader knows how
many it lost. Inside a body each record is a tag (``kind << 2 | channel``), its sim time
(since the previous record's, or absolute for the first of a segment), its payload length and
its payload (see ``_SHORT`` and ``_LONG``).

The first format, b"SWJ1", stored every record uncompressed with its own header and CRC
(``u32 payload_len, u8 kind, u8 channel, u64 sim_time_us, u32 crc32(payload), payload``); the
reader still reads it, so old runs replay.

Durability: the writer hands each block to the kernel with one ``os.write`` (no user-space
buffer to lose) and never waits for the disk, so a run killed with SIGKILL leaves a journal
readable up to its last whole block. The reader tells that *torn tail* (an incomplete last
block or record, nothing readable after it) from *damage* (a bad block or record with more
data after it): it resynchronises on the next valid one (the sync word or record header and
the CRC make that possible), reads on, and lists each unreadable stretch as a :class:`Gap`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Any

MAGIC_V1 = b"SWJ1"
MAGIC = b"SWJ2"
HEADER_FORMAT = 1  # the header's "format": what a reader of this code understands
# Who wrote the journal (obc/provenance.py): stored in the header, read apart from it, so that
# what a core is built from and what replay compares stay the same for journals without it.
PROVENANCE_KEY = "provenance"
BLOCK_SYNC = b"SWJb"
NEW_SEGMENT = 0x01
SEGMENT_RAW_BYTES = 1 << 16  # records per deflate stream: damage loses at most this much
COMPRESS_LEVEL = 1  # level 6 saves 4 % more for three times the CPU (docs/storage.md)
_U32 = struct.Struct("<I")
_RECORD_V1 = struct.Struct("<IBBQI")
_BLOCK = struct.Struct("<4sIIIBI")  # sync, body_len, first_record, records, flags, crc
_BLOCK_FIELDS = slice(4, 17)  # what the CRC covers besides the body
# Records inside a block: a tag (kind << 2 | channel), then either the sim time since the
# previous record (u32) and the payload length (u16), or, with _LONG_FORM in the tag (the first
# record of a segment, a time step back or beyond 71 minutes, a payload of 64 KiB or more),
# the sim time (i64) and the length (u32). Fixed widths cost zlib nothing (they repeat) and
# pack in one call.
_SHORT = struct.Struct("<BIH")
_LONG = struct.Struct("<BqI")
_LONG_FORM = 0x10
MAX_PAYLOAD = 1 << 20
MAX_BLOCK = 64 << 20


class Kind(IntEnum):
    INPUT = 0
    OUTPUT = 1
    EVENT = 2  # JSON: parameter changes, mode changes, notes


class Channel(IntEnum):
    SIM = 0  # UDP datagrams from/to the flight-dynamics process
    RADIO = 1  # bytes read from/written to the XBee serial port
    GCS = 2  # UDP datagrams from/to ground stations
    NONE = 3  # events


# Members by value: indexing is ten times faster than calling the enum, which reading a
# journal (millions of records) does twice a record.
_KINDS = tuple(Kind)
_CHANNELS = tuple(Channel)


@dataclass(frozen=True)
class Record:
    kind: Kind
    channel: Channel
    time_us: int
    payload: bytes


class JournalError(ValueError):
    """A journal that cannot be read at all (missing, not a journal, bad header)."""


class JournalWriter:
    """Appends records; :meth:`flush` compresses the pending ones into one block and writes it
    with one system call. A failed write (a full disk) raises OSError; what was written before
    stays readable, and the next block starts a new segment (the lost block's deflate output
    cannot be part of the stream a reader decodes)."""

    def __init__(self, path: Path, header: dict[str, Any],
                 provenance: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        stored = header if provenance is None else {**header, PROVENANCE_KEY: provenance}
        head = json.dumps(stored, sort_keys=True).encode()
        self._write(MAGIC + _U32.pack(len(head)) + head + _U32.pack(zlib.crc32(head)))
        self._raw = bytearray()
        self._pending = 0
        self._deflate: Any = None
        self._last_us: int | None = None
        self._segment_raw = 0
        self._fresh = True
        self.records = 0  # added so far

    def add(self, kind: Kind, channel: Channel, time_us: int, payload: bytes) -> None:
        if self._fresh:  # the first record of a new segment: its time absolute
            self._last_us = None
            self._fresh = False
        last = self._last_us
        self._last_us = time_us
        size = len(payload)
        if last is not None and 0 <= time_us - last <= 0xFFFFFFFF and size <= 0xFFFF:
            self._raw += _SHORT.pack(kind << 2 | channel, time_us - last, size)
        else:
            self._raw += _LONG.pack(kind << 2 | channel | _LONG_FORM, time_us, size)
        self._raw += payload
        self._pending += 1

    @property
    def pending(self) -> bool:
        """Records added since the last flush."""
        return self._pending > 0

    def event(self, time_us: int, what: dict[str, Any]) -> None:
        self.add(Kind.EVENT, Channel.NONE, time_us, json.dumps(what, sort_keys=True).encode())

    def flush(self) -> None:
        if not self._pending:
            return
        flags = 0
        if self._deflate is None:
            self._deflate = zlib.compressobj(COMPRESS_LEVEL, zlib.DEFLATED, -15)
            flags = NEW_SEGMENT
            self._segment_raw = 0
        body = self._deflate.compress(self._raw) + self._deflate.flush(zlib.Z_SYNC_FLUSH)
        self._segment_raw += len(self._raw)
        first, count = self.records, self._pending
        self.records += count
        self._raw.clear()
        self._pending = 0
        fields = _BLOCK.pack(BLOCK_SYNC, len(body), first, count, flags, 0)[_BLOCK_FIELDS]
        block = _BLOCK.pack(BLOCK_SYNC, len(body), first, count, flags,
                            zlib.crc32(body, zlib.crc32(fields))) + body
        if self._segment_raw >= SEGMENT_RAW_BYTES:
            self._deflate = None
            self._fresh = True
        try:
            self._write(block)
        except OSError:
            self._deflate = None
            self._fresh = True
            raise

    def _write(self, data: bytes) -> None:
        with memoryview(data) as view:
            done = 0
            while done < len(view):
                done += os.write(self._fd, view[done:])

    def close(self) -> None:
        if self._fd >= 0:
            try:
                self.flush()
            finally:
                os.close(self._fd)
                self._fd = -1

    def close_quietly(self) -> None:
        """Close without writing the pending records (after a failed write)."""
        self._raw.clear()
        self._pending = 0
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass(frozen=True)
class Gap:
    """An unreadable stretch of a journal with readable data after it (damage, not a tear)."""

    at_record: int  # index in Journal.records of the first record after the gap
    start_byte: int
    end_byte: int  # where reading resumed (the file's size if nothing was readable after it)
    lost_records: int | None  # records that were there (None: the format cannot tell)
    reason: str
    after_us: int | None  # sim time of the last record before the gap (None: none before)
    resumed_us: int | None  # sim time of the first record after it (None: none after)

    def describe(self) -> str:
        what = f"bytes {self.start_byte}-{self.end_byte} unreadable ({self.reason})"
        if self.lost_records is not None:
            what += f", {self.lost_records} record{'' if self.lost_records == 1 else 's'} lost"
        if self.after_us is not None or self.resumed_us is not None:
            a = "start" if self.after_us is None else f"{self.after_us * 1e-6:.3f}"
            b = "end" if self.resumed_us is None else f"{self.resumed_us * 1e-6:.3f} s"
            what += f", sim time {a}-{b}"
        return what


@dataclass
class Journal:
    header: dict[str, Any]
    records: list[Record]
    stopped: str | None  # torn tail: why reading stopped before the end of the file, or None
    gaps: list[Gap] = dataclasses.field(default_factory=list)  # damage: unreadable stretches
    version: int = 2
    count: int = -1  # records read (the same as len(records) unless read without them)
    provenance: dict[str, Any] | None = None  # who wrote it; None before journals said

    def __post_init__(self) -> None:
        if self.count < 0:
            self.count = len(self.records)

    @property
    def damaged(self) -> bool:
        return bool(self.gaps)

    def inputs(self) -> Iterator[Record]:
        return (r for r in self.records if r.kind == Kind.INPUT)

    def outputs(self) -> Iterator[Record]:
        return (r for r in self.records if r.kind == Kind.OUTPUT)

    def events(self) -> Iterator[tuple[Record, dict[str, Any]]]:
        """Each event record with its JSON object; a payload that is no object is skipped
        (a reader of a damaged journal keeps what it can read)."""
        for r in self.records:
            if r.kind != Kind.EVENT:
                continue
            try:
                ev = json.loads(r.payload)
            except ValueError:
                continue
            if isinstance(ev, dict):
                yield r, ev

    def integrity(self) -> str:
        """One line: intact, cut short (a torn tail), or damaged (with each gap)."""
        if self.gaps:
            return (f"damaged: {len(self.gaps)} unreadable stretch"
                    f"{'es' if len(self.gaps) > 1 else ''} ("
                    + "; ".join(g.describe() for g in self.gaps) + "); "
                    f"{self.count} records read")
        if self.stopped is not None:
            return f"cut short ({self.stopped}); {self.count} records read"
        return f"intact; {self.count} records"

    @property
    def status(self) -> str:
        return "damaged" if self.gaps else "cut short" if self.stopped else "intact"


def read(path: Path, records: bool = True) -> Journal:
    """Every readable record of a journal (SWJ2 or SWJ1); a torn tail ends the list with a
    reason, damage in between is skipped and listed as gaps. With ``records=False`` only the
    integrity is checked (CRCs, no decompression) and ``Journal.records`` stays empty."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise JournalError(f"{path}: cannot read ({exc.strerror})") from None
    if len(data) < 8 or data[:4] not in (MAGIC, MAGIC_V1):
        raise JournalError(f"{path}: not an OBC journal (no {MAGIC!r} or {MAGIC_V1!r} magic)")
    (head_len,) = _U32.unpack_from(data, 4)
    end = 8 + head_len
    if end + 4 > len(data):
        raise JournalError(f"{path}: truncated header")
    head = data[8:end]
    if _U32.unpack_from(data, end)[0] != zlib.crc32(head):
        raise JournalError(f"{path}: header checksum mismatch")
    try:
        header = json.loads(head)
    except ValueError:
        raise JournalError(f"{path}: header is not JSON") from None
    provenance = header.pop(PROVENANCE_KEY, None) if isinstance(header, dict) else None
    if data[:4] == MAGIC_V1:
        jr = _V1Reader(data, end + 4, header).read()
    else:
        jr = _V2Reader(data, end + 4, header, records).read()
    jr.provenance = provenance if isinstance(provenance, dict) else None
    return jr


def _journal(header: dict[str, Any], records: list[Record], stopped: str | None,
             gaps: list[Gap], version: int, count: int) -> Journal:
    gaps = [dataclasses.replace(g, resumed_us=records[g.at_record].time_us)
            if g.at_record < len(records) else g for g in gaps]
    return Journal(header, records, stopped, gaps, version, count)


def _torn(rest: bytes | memoryview, sync: bytes, complete: bool) -> bool:
    """Whether what is left at a bad spot with nothing valid after it is a torn tail: an
    incomplete block or record (what a short write leaves), or zeros (what a crashed file
    system leaves), as opposed to a complete one that is wrong or foreign bytes."""
    if not any(rest):
        return True
    if complete:
        return False
    return bytes(rest[:len(sync)]) == sync[:len(rest)] if sync else True


class _V2Reader:
    def __init__(self, data: bytes, pos: int, header: dict[str, Any], decode: bool) -> None:
        self.data = data
        self.pos = pos
        self.header = header
        self.decode = decode
        self.count = 0
        self.records: list[Record] = []
        self.gaps: list[Gap] = []
        self.stopped: str | None = None

    def _block_at(self, pos: int) -> tuple[int, int, int, int] | str:
        """(body_len, first_record, records, flags) of a valid block at `pos`, or what is
        wrong with it."""
        data = self.data
        if pos + _BLOCK.size > len(data):
            return f"truncated block header at byte {pos}"
        sync, length, first, count, flags, crc = _BLOCK.unpack_from(data, pos)
        if sync != BLOCK_SYNC or length > MAX_BLOCK or flags & ~NEW_SEGMENT:
            return f"corrupt block header at byte {pos}"
        body_at = pos + _BLOCK.size
        if body_at + length > len(data):
            return f"truncated block at byte {pos} ({len(data) - body_at} of {length} bytes)"
        body = memoryview(data)[body_at:body_at + length]
        if zlib.crc32(body, zlib.crc32(data[pos + 4:pos + 17])) != crc:
            return f"checksum mismatch in the block at byte {pos}"
        return length, first, count, flags

    def _next_valid(self, start: int) -> tuple[int, tuple[int, int, int, int]] | None:
        at = self.data.find(BLOCK_SYNC, start)
        while at >= 0:
            found = self._block_at(at)
            if not isinstance(found, str):
                return at, found
            at = self.data.find(BLOCK_SYNC, at + 1)
        return None

    def read(self) -> Journal:
        data = self.data
        pos = self.pos
        inflate: Any = None
        expected = 0  # the next record number
        last_us = 0
        while pos < len(data):
            found = self._block_at(pos)
            if isinstance(found, str):
                resume = self._next_valid(pos + 1)
                if resume is None:
                    complete = "truncated" not in found
                    if _torn(data[pos:], BLOCK_SYNC, complete):
                        self.stopped = found
                    else:
                        self._gap(pos, len(data), None, found)
                    break
                # blocks of the broken segment cannot be decoded without its start
                skipped_to, (length, first, count, flags) = resume
                while not flags & NEW_SEGMENT:
                    skip_end = skipped_to + _BLOCK.size + length
                    valid = self._next_valid(skip_end)
                    if valid is None:
                        break
                    skipped_to, (length, first, count, flags) = valid
                if not flags & NEW_SEGMENT:  # nothing decodable after the damage
                    self._gap(pos, len(data), first + count - expected, found)
                    break
                self._gap(pos, skipped_to, first - expected, found)
                pos = skipped_to
                inflate = None
                expected = first
                continue
            length, first, count, flags = found
            body_at = pos + _BLOCK.size
            if flags & NEW_SEGMENT:
                inflate = zlib.decompressobj(-15)
                last_us = 0
            if inflate is None or first != expected:
                # a valid block that does not follow on (a writer that lost a block to a
                # failed write starts a new segment; anything else is damage)
                if inflate is None:
                    nxt = self._next_segment(pos)
                    self._gap(pos, nxt, None, f"block at byte {pos} outside its segment")
                    pos = nxt
                    continue
                self._gap(pos, pos, first - expected, f"records {expected}-{first - 1} missing")
                expected = first
            try:
                if self.decode:
                    raw = inflate.decompress(data[body_at:body_at + length])
                    last_us = self._records(raw, count, last_us)
                self.count += count
            except (zlib.error, ValueError, IndexError, struct.error) as exc:
                nxt = self._next_segment(pos + 1)
                self._gap(pos, nxt, None, f"block at byte {pos} does not decode ({exc})")
                pos = nxt
                inflate = None
                continue
            expected = first + count
            pos = body_at + length
        return _journal(self.header, self.records, self.stopped, self.gaps, 2, self.count)

    def _next_segment(self, start: int) -> int:
        at = start
        while (nxt := self._next_valid(at)) is not None:
            if nxt[1][3] & NEW_SEGMENT:
                return nxt[0]
            at = nxt[0] + 1
        return len(self.data)

    def _records(self, raw: bytes, count: int, last_us: int) -> int:
        records = self.records
        pos = 0
        end = len(raw)
        for _ in range(count):
            tag = raw[pos]
            if tag & _LONG_FORM:
                _, last_us, length = _LONG.unpack_from(raw, pos)
                pos += _LONG.size
            else:
                _, delta, length = _SHORT.unpack_from(raw, pos)
                last_us += delta
                pos += _SHORT.size
            kind = (tag & 0x0F) >> 2
            if pos + length > end or kind >= len(_KINDS) or tag & 0xE0:
                raise ValueError("a record runs past its block")
            records.append(Record(_KINDS[kind], _CHANNELS[tag & 3], last_us,
                                  raw[pos:pos + length]))
            pos += length
        if pos != end:
            raise ValueError("bytes after the block's last record")
        return last_us

    def _gap(self, start: int, end: int, lost: int | None, reason: str) -> None:
        before = self.records[-1].time_us if self.records else None
        self.gaps.append(Gap(self.count, start, end, lost, reason, before, None))


class _V1Reader:
    def __init__(self, data: bytes, pos: int, header: dict[str, Any]) -> None:
        self.data = data
        self.pos = pos
        self.header = header

    def _record_at(self, pos: int) -> tuple[int, int, int, int] | str:
        data = self.data
        if pos + _RECORD_V1.size > len(data):
            return f"truncated record header at byte {pos}"
        length, kind, channel, time_us, crc = _RECORD_V1.unpack_from(data, pos)
        body_at = pos + _RECORD_V1.size
        if length > MAX_PAYLOAD or kind > Kind.EVENT or channel > Channel.NONE:
            return f"corrupt record header at byte {pos}"
        if body_at + length > len(data):
            return f"truncated record at byte {pos} ({len(data) - body_at} of {length} bytes)"
        if zlib.crc32(memoryview(data)[body_at:body_at + length]) != crc:
            return "checksum mismatch"
        return length, kind, channel, time_us

    def _resync(self, pos: int, after_us: int) -> int | None:
        """The next position after `pos` where a valid record starts (and is followed by the
        end of the file or another valid one), or None."""
        data = self.data
        length = _U32.unpack_from(data, pos)[0] if pos + 4 <= len(data) else -1
        candidates: Iterator[int] = iter(range(pos + 1, len(data) - _RECORD_V1.size + 1))
        if 0 <= length <= MAX_PAYLOAD and pos + _RECORD_V1.size + length < len(data):
            first = pos + _RECORD_V1.size + length  # only the payload was hit: right after it
            candidates = iter([first, *range(pos + 1, len(data) - _RECORD_V1.size + 1)])
        for at in candidates:
            got = self._record_at(at)
            if isinstance(got, str) or got[3] < after_us or not any(
                    data[at:at + _RECORD_V1.size]):
                continue
            nxt = at + _RECORD_V1.size + got[0]
            after = self._record_at(nxt) if nxt < len(data) else None
            if not isinstance(after, str) or after.startswith("truncated"):
                return at
        return None

    def read(self) -> Journal:
        data = self.data
        pos = self.pos
        records: list[Record] = []
        gaps: list[Gap] = []
        stopped = None
        while pos < len(data):
            got = self._record_at(pos)
            if isinstance(got, str):
                if got == "checksum mismatch":
                    got = f"checksum mismatch in record {len(records)} at byte {pos}"
                last_us = records[-1].time_us if records else 0
                resume = self._resync(pos, last_us)
                before = records[-1].time_us if records else None
                if resume is None:
                    if _torn(data[pos:], b"", "truncated" not in got):
                        stopped = got
                    else:
                        gaps.append(Gap(len(records), pos, len(data), None, got, before, None))
                    break
                length = _U32.unpack_from(data, pos)[0]
                lost = 1 if resume == pos + _RECORD_V1.size + length else None
                resumed = _RECORD_V1.unpack_from(data, resume)[3]
                gaps.append(Gap(len(records), pos, resume, lost, got, before, resumed))
                pos = resume
                continue
            length, kind, channel, time_us = got
            body_at = pos + _RECORD_V1.size
            records.append(Record(Kind(kind), Channel(channel), time_us,
                                  data[body_at:body_at + length]))
            pos = body_at + length
        return _journal(self.header, records, stopped, gaps, 1, len(records))
