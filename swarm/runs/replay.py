"""Replaying OBC journals: feed a run's recorded inputs to fresh cores, compare the outputs.

This is the end-to-end replay test of the on-board code. For each journal (``RUN/journal/
uav-N.journal``, and ``uav-N.rK.journal`` for the K-th restart) a fresh
:class:`obc.core.ObcCore` is built with the *current* code from the journal's header (the
OBC configuration and the parameter values persisted when it started) and, when that
configuration requires MAVLink signing, the key named by the run's ``scenario.yaml``. The
INPUT records are fed in order through the entry point of their channel (SIM -> ``on_sim``,
RADIO -> ``on_radio``, GCS -> ``on_gcs``).

The contract, i.e. what must be identical:

* every OUTPUT record: its channel, its journal time (the core's sim time after the input)
  and its bytes, in order;
* every EVENT record the core produced (mode changes, parameter changes and refusals,
  signature refusals), compared as JSON values, in order;
* the core's drop counters at the end (``ObcCore.dropped``), against the ``dropped`` of the
  process wrapper's ``exit`` event when the journal has one.

The wrapper's own ``exit`` event (its I/O statistics) is not a core output and is not
compared otherwise; nor are the wrapper's lockstep sync packets (RADIO_TX), which are never
journaled as outputs. Outputs are compared input by input: the records that follow an INPUT
record up to the next one are what the core returned for it.

A journal with a torn tail (SIGKILL, truncation: the last record incomplete, nothing readable
after it) is replayed as far as it is readable. For its last input only, replayed records
beyond what was recorded are not a divergence (they were never written); they are counted as
*unverified*.

A *damaged* journal (an unreadable stretch with readable records after it, see
:class:`obc.journal.Gap`) is replayed up to the damage as usual, then on from where the reader
resynchronised, with the same core: records after a gap that still match are verified. The
core has not seen what the gap held, so the first difference after a gap is not the code's
fault as far as anyone can tell: it ends the check there, and the records from it on are
reported *not checked* (with that first difference, for whoever investigates). The outputs of
the input just before a gap and the records after it before the next input (the two ends of
the gap) are *skipped*. A damaged journal never passes: its outcome is ``damaged``.

Outcomes per journal: ``identical`` (also when cut short), ``diverged`` (the first divergence
before any damage: sim time, channel, message, field, recorded and replayed value, found by
decoding both packets with pymavlink, and XBee API frames first for radio outputs),
``damaged``, ``unusable`` (no journal, unreadable header, a configuration the current code
rejects, no complete record at all, a signing key that cannot be loaded).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from link import frames as xbee
from obc import journal, provenance
from obc.config import ObcConfig
from obc.core import ObcCore
from obc.journal import HEADER_FORMAT, Channel, Kind, Record
from wire.hil import mavlink

_JOURNAL_NAME = re.compile(r"^uav-(\d+)(?:\.r(\d+))?\.journal$")
IDENTICAL, DIVERGED, DAMAGED, UNUSABLE = "identical", "diverged", "damaged", "unusable"
# Exit status of `swarm replay` (and of `swarm report` for DAMAGED_EXIT)
DIVERGED_EXIT, UNUSABLE_EXIT, DAMAGED_EXIT = 1, 2, 3
_INPUT_NAMES = {Channel.SIM: "sim", Channel.RADIO: "radio", Channel.GCS: "gcs"}


class ReplayError(ValueError):
    """A run directory or journal that cannot be replayed at all; the message says why."""


@dataclass(frozen=True)
class Divergence:
    """The first place where the replayed core did something else than the recorded one."""

    time_s: float  # sim time (journal time of the record)
    record: int  # index of the recorded record (or where it would have been)
    after_input: int  # 0-based index of the input whose outputs differ (-1: before any)
    input_channel: str
    channel: str  # the output's channel, or "EVENT"
    message: str  # MAVLink message type, event name, or what kind of record
    field: str
    recorded: str
    replayed: str

    def describe(self) -> str:
        where = (f"record {self.record}, after input {self.after_input} ({self.input_channel})"
                 if self.after_input >= 0 else f"record {self.record}, before any input")
        return (f"at sim time {self.time_s:.3f} s ({where}): {self.channel} {self.message}"
                f" {self.field}: recorded {self.recorded}, replayed {self.replayed}")


@dataclass
class JournalReplay:
    """What replaying one journal found."""

    path: Path
    records: int = 0  # complete records read
    inputs: dict[str, int] = field(default_factory=lambda: {"sim": 0, "radio": 0, "gcs": 0})
    outputs: int = 0
    events: int = 0
    frames: int = 0  # HIL_SENSOR frames the replayed core processed
    first_frame_s: float | None = None
    last_frame_s: float | None = None
    stopped: str | None = None  # torn tail: why the reader stopped before the end of the file
    gaps: list[journal.Gap] = field(default_factory=list)  # damage the reader skipped
    verified_after_damage: int = 0  # records after the first gap that matched
    skipped: int = 0  # records at the ends of gaps, not compared
    not_checked: int = 0  # records from the first difference after a gap on
    not_checked_from_s: float | None = None
    after_damage: Divergence | None = None  # that first difference
    complete: bool = False  # the journal ends with the wrapper's exit record
    unverified: int = 0  # replayed records of the cut-off last input, never recorded
    divergence: Divergence | None = None
    unusable: str | None = None
    recorded_by: str | None = None  # the version that wrote the journal, once its header is read
    replayed_by: str = ""  # the version of this process

    @property
    def name(self) -> str:
        return self.path.name.removesuffix(".journal")

    @property
    def status(self) -> str:
        if self.unusable is not None:
            return UNUSABLE
        if self.divergence is not None:
            return DIVERGED
        return DAMAGED if self.gaps else IDENTICAL

    def line(self) -> str:
        if self.unusable is not None:
            return f"{self.name}: UNUSABLE: {self.unusable}" + self._versions()
        span = ("no frame" if self.first_frame_s is None else
                f"sim time {self.first_frame_s:.3f}-{self.last_frame_s:.3f} s")
        i = self.inputs
        counts = (f"{self.records} records (inputs: sim {i['sim']}, radio {i['radio']}, "
                  f"gcs {i['gcs']}; {_plural(self.outputs, 'output')}, "
                  f"{_plural(self.events, 'event')})")
        if self.divergence is not None:
            text = (f"{self.name}: DIVERGED {self.divergence.describe()}; journal of "
                    f"{counts}, {self.frames} frames replayed up to there")
        elif self.gaps:
            text = (f"{self.name}: DAMAGED: " + "; ".join(g.describe() for g in self.gaps)
                    + f"; read {counts}, {self.frames} frames, {span}; identical up to the "
                    f"damage, resynchronised after it: {self.verified_after_damage} records "
                    "after it verified")
            if self.not_checked:
                text += (f", {self.not_checked} not checked (from sim time "
                         f"{self.not_checked_from_s:.3f} s, where the replayed core, which "
                         "missed what the damage held, first differs: "
                         f"{self.after_damage.describe() if self.after_damage else '?'})")
            if self.skipped:
                text += f", {self.skipped} at the ends of the damage skipped"
        else:
            text = f"{self.name}: identical: {counts}, {self.frames} frames, {span}"
        text += self._versions()
        if self.stopped is not None:
            text += f"; the journal stops early ({self.stopped}): replayed up to there"
        elif not self.complete:
            text += "; no exit record (the OBC was killed?)"
        if self.unverified:
            text += f"; {self.unverified} replayed records of the last input never recorded"
        return text


    def _versions(self) -> str:
        """The version that recorded the journal beside this one (once its header is read)."""
        if self.recorded_by is None:
            return ""
        return (f"; recorded by swarm-hils {self.recorded_by}, replayed by swarm-hils "
                f"{self.replayed_by}")


def _plural(count: int, word: str) -> str:
    return f"{count} {word}" + ("" if count == 1 else "s")


# -- finding journals and keys ---------------------------------------------------------------

def journal_paths(run_dir: Path, uav: int | None = None) -> list[Path]:
    """The journals of a run directory, by UAV then restart; a journal file stands for itself."""
    run_dir = Path(run_dir)
    if run_dir.is_file():
        return [run_dir]
    if not run_dir.is_dir():
        raise ReplayError(f"{run_dir}: no such run directory")
    found: list[tuple[int, int, Path]] = []
    folder = run_dir / "journal"
    for p in folder.iterdir() if folder.is_dir() else ():
        m = _JOURNAL_NAME.match(p.name)
        if m and p.is_file() and (uav is None or int(m.group(1)) == uav):
            found.append((int(m.group(1)), int(m.group(2) or 0), p))
    if not found:
        which = "" if uav is None else f" of UAV {uav}"
        raise ReplayError(f"{run_dir}: no journal{which} (expected journal/uav-N.journal)")
    return [p for _, _, p in sorted(found)]


def run_dir_of(path: Path) -> Path:
    """The run directory a journal belongs to (RUN/journal/uav-N.journal -> RUN)."""
    path = Path(path)
    if path.is_file():
        return path.parent.parent if path.parent.name == "journal" else path.parent
    return path


def signing_key(run_dir: Path, key_file: Path | None = None) -> bytes:
    """The signing key: `key_file`, else the one the run's scenario names (ReplayError)."""
    from obc.signing import SigningKeyError, load_key

    if key_file is None:
        from swarm.scenario import model as scenario
        from swarm.scenario.schema import ConfigError

        scn_path = Path(run_dir) / "scenario.yaml"
        try:
            scn = scenario.load(scn_path)
        except ConfigError as exc:
            raise ReplayError(f"the journal needs the signing key and the scenario that names "
                              f"it cannot be read: {exc}") from None
        if scn.signing.key_file is None:
            raise ReplayError(f"the journal needs the signing key but {scn_path} names no "
                              "signing.key_file (give --key)")
        key_file = Path(scn.signing.key_file)
    try:
        return load_key(key_file)
    except SigningKeyError as exc:
        raise ReplayError(str(exc)) from None


# -- replaying ---------------------------------------------------------------------------------

def _is_exit(rec: Record) -> bool:
    if rec.kind != Kind.EVENT:
        return False
    try:
        return json.loads(rec.payload).get("event") == "exit"
    except (ValueError, AttributeError):
        return False


KeySource = Callable[[], bytes]  # the signing key, or ReplayError saying why there is none


def _core_from_header(header: object, key_source: KeySource | None) -> ObcCore:
    """A fresh core as the journal's header describes it (ReplayError when it cannot be)."""
    if not isinstance(header, dict) or not isinstance(header.get("config"), dict):
        raise ReplayError("the header has no OBC configuration")
    if header.get("format") != HEADER_FORMAT:
        raise ReplayError(f"journal format {header.get('format')!r} is not "
                          f"{HEADER_FORMAT} (written by another version)")
    config, params = header["config"], header.get("params", {})
    if not isinstance(params, dict):
        raise ReplayError("the header's parameters are not a mapping")
    key = None
    if config.get("signing"):
        if key_source is None:
            raise ReplayError("the journal needs the signing key (give --key)")
        key = key_source()
    try:
        return ObcCore(ObcConfig.from_dict(config, "the header", "config"), params, key)
    except Exception as exc:  # whatever the current code cannot build from this header
        # (a journal of another version, a damaged but well-formed header, or a bug)
        raise ReplayError(f"the current code rejects the journal's configuration: {exc}"
                          ) from None


def replay_journal(path: Path, key_source: KeySource | None = None) -> JournalReplay:
    """Replay one journal into a fresh core with the current code; never raises for bad data.

    `key_source` is asked for the signing key only when the journal's OBC required one.
    """
    result = JournalReplay(Path(path), replayed_by=provenance.current().version)
    try:
        jr = journal.read(path)
    except journal.JournalError as exc:
        result.unusable = str(exc)
        return result
    result.recorded_by = provenance.version_of(jr.provenance)
    result.records = len(jr.records)
    result.stopped = jr.stopped
    result.gaps = list(jr.gaps)
    result.complete = bool(jr.records) and _is_exit(jr.records[-1])
    try:
        core = _core_from_header(jr.header, key_source)
    except ReplayError as exc:
        result.unusable = str(exc)
        return result
    if not jr.records:
        result.unusable = ("no record to replay" if jr.stopped is None
                           else f"no complete record ({jr.stopped})")
        return result
    _Replayer(core, jr, result).run()
    return result


Produced = tuple[Kind, Channel, int, Any]  # what the replayed core did: like a Record


class _Replayer:
    def __init__(self, core: ObcCore, jr: journal.Journal, result: JournalReplay) -> None:
        self.core = core
        self.jr = jr
        self.result = result
        self.api_mode = core.config.radio_api_mode
        self.exit_dropped: dict[str, Any] | None = None

    def run(self) -> None:
        records = self.jr.records
        res = self.result
        if res.complete:
            try:
                exit_event = json.loads(records[-1].payload)
            except ValueError:
                exit_event = {}
            dropped = exit_event.get("dropped") if isinstance(exit_event, dict) else None
            self.exit_dropped = dropped if isinstance(dropped, dict) else None
            records = records[:-1]
        for r in records:
            if r.kind == Kind.INPUT:
                res.inputs[_INPUT_NAMES.get(r.channel, "gcs")] += 1
            res.outputs += r.kind == Kind.OUTPUT
            res.events += r.kind == Kind.EVENT
        # Sections between gaps; in each, what precedes its first input, then each input
        # with the records that followed it.
        gap_ends = {min(g.at_record, len(records)) for g in self.jr.gaps}
        edges = [0, *sorted(x for x in gap_ends if x < len(records)), len(records)]
        cut = not res.complete
        n = -1
        last_input: Record | None = None
        leftover: list[Produced] = []  # what the input before a gap produced beyond its records
        for section, (lo, hi) in enumerate(zip(edges, edges[1:], strict=False)):
            starts = [k for k in range(lo, hi) if records[k].kind == Kind.INPUT]
            first = starts[0] if starts else hi
            gap_after = hi in gap_ends
            if section == 0:
                if not self._compare(-1, None, records[:first], 0, self._take(),
                                     (cut and not starts) or (gap_after and not starts)):
                    return
            else:  # records of the input before the gap: the end of what it produced?
                orphans = records[lo:first]
                tail = leftover[len(leftover) - len(orphans):] if orphans else []
                if len(tail) == len(orphans) and all(
                        _same_record(r, [p]) for r, p in zip(orphans, tail, strict=True)):
                    res.verified_after_damage += len(orphans)
                    res.skipped += len(leftover) - len(orphans)
                else:
                    res.skipped += len(orphans) + len(leftover)
                leftover = []
            for k, start in enumerate(starts):
                n += 1
                end = starts[k + 1] if k + 1 < len(starts) else hi
                rec = last_input = records[start]
                try:
                    produced = self._feed(rec)
                except Exception as exc:  # a bug of the current code: report it, do not crash
                    self._diverge(n, rec, start, rec.time_us, rec.channel.name, "input",
                                  "(exception)", "the outputs as recorded",
                                  f"raised {type(exc).__name__}: {exc}")
                    self._after_gap(section, records, start)
                    return
                last_here = k + 1 == len(starts)
                unverified = res.unverified
                if not self._compare(n, rec, records[start + 1:end], start + 1, produced,
                                     last_here and (gap_after or cut)):
                    self._after_gap(section, records, start)
                    return
                if last_here and gap_after:  # its last outputs may be in the gap
                    leftover = produced[end - start - 1:]
                    res.unverified = unverified
                if section > 0:
                    res.verified_after_damage += end - start
        self._compare_dropped(n, last_input)
        if self.jr.gaps and res.divergence is not None:
            res.divergence = None  # the core missed inputs: its counters cannot be checked
            res.not_checked += 1

    def _after_gap(self, section: int, records: list[Record], start: int) -> None:
        """After a gap a difference is what the lost records did to the core: not checked."""
        res = self.result
        if section == 0 or res.divergence is None:
            return
        res.after_damage, res.divergence = res.divergence, None
        res.not_checked = len(records) - start
        res.not_checked_from_s = records[start].time_us * 1e-6

    def _feed(self, rec: Record) -> list[Produced]:
        core = self.core
        res = self.result
        frames = core.frames
        outputs = core.on_input(rec.channel, rec.payload)
        if core.frames != frames:
            res.frames = core.frames
            if res.first_frame_s is None:
                res.first_frame_s = core.time_s
            res.last_frame_s = core.time_s
        return [(Kind.OUTPUT, ch, core.time_us, bytes(p)) for ch, p in outputs] + self._take()

    def _take(self) -> list[Produced]:
        return [(Kind.EVENT, Channel.NONE, self.core.time_us,
                 json.loads(json.dumps(ev, sort_keys=True))) for ev in self.core.take_events()]

    def _compare(self, n: int, inp: Record | None, recorded: list[Record], first_index: int,
                 produced: list[Produced], may_be_cut: bool) -> bool:
        """False (and the divergence noted) at the first difference."""
        for k, rec in enumerate(recorded):
            index = first_index + k
            where = _channel_name(rec.kind, rec.channel)
            if k >= len(produced):
                self._diverge(n, inp, index, rec.time_us, where, self._summary(rec),
                              "(missing)", _kind_text(rec.kind, rec.channel), "nothing")
                return False
            kind, channel, time_us, payload = produced[k]
            if (kind, channel) != (rec.kind, rec.channel) and _same_record(
                    rec, produced[k + 1:k + 2]):
                self._diverge(n, inp, index, time_us, _channel_name(kind, channel),
                              self._summary(_as_record(produced[k])), "(extra)", "nothing",
                              _kind_text(kind, channel))
                return False
            if (kind, channel) != (rec.kind, rec.channel) and k + 1 < len(recorded) and \
                    _same_record(recorded[k + 1], produced[k:k + 1]):
                self._diverge(n, inp, index, rec.time_us, where, self._summary(rec),
                              "(missing)", _kind_text(rec.kind, rec.channel), "nothing")
                return False
            if (kind, channel) != (rec.kind, rec.channel):
                self._diverge(n, inp, index, rec.time_us, where, self._summary(rec),
                              "(record)", _kind_text(rec.kind, rec.channel),
                              _kind_text(kind, channel))
                return False
            if kind == Kind.EVENT:
                if not self._same_event(n, inp, index, rec, payload):
                    return False
            elif payload != rec.payload:
                message, fld, was, now = explain_difference(rec.channel, rec.payload, payload,
                                                            self.api_mode)
                self._diverge(n, inp, index, rec.time_us, where, message, fld, was, now)
                return False
            if time_us != rec.time_us:
                self._diverge(n, inp, index, rec.time_us, where, self._summary(rec),
                              "(journal time)", f"{rec.time_us} us", f"{time_us} us")
                return False
        extra = produced[len(recorded):]
        if extra and may_be_cut:
            self.result.unverified += len(extra)
        elif extra:
            kind, channel, time_us, payload = extra[0]
            what = self._summary(_as_record(extra[0]))
            self._diverge(n, inp, first_index + len(recorded), time_us,
                          _channel_name(kind, channel), what, "(extra)", "nothing",
                          _kind_text(kind, channel))
            return False
        return True

    def _same_event(self, n: int, inp: Record | None, index: int, rec: Record,
                    replayed: dict[str, Any]) -> bool:
        try:
            recorded = json.loads(rec.payload)
        except ValueError:
            recorded = None
        if recorded == replayed:
            return True
        if not isinstance(recorded, dict):
            self._diverge(n, inp, index, rec.time_us, "EVENT", "event", "(payload)",
                          repr(rec.payload[:60]), json.dumps(replayed, sort_keys=True))
            return False
        name = str(replayed.get("event", recorded.get("event", "event")))
        key = next(k for k in sorted(set(recorded) | set(replayed))
                   if recorded.get(k, _ABSENT) != replayed.get(k, _ABSENT))
        self._diverge(n, inp, index, rec.time_us, "EVENT", name, key,
                      _value(recorded.get(key, _ABSENT)), _value(replayed.get(key, _ABSENT)))
        return False

    def _compare_dropped(self, n: int, inp: Record | None) -> None:
        if self.exit_dropped is None:
            return
        replayed = json.loads(json.dumps(self.core.dropped, sort_keys=True))
        key = next((k for k in sorted(set(self.exit_dropped) | set(replayed))
                    if self.exit_dropped.get(k, 0) != replayed.get(k, 0)), None)
        if key is not None:
            self._diverge(n, inp, len(self.jr.records) - 1, self.core.time_us, "EVENT", "exit",
                          f"dropped[{key!r}]", _value(self.exit_dropped.get(key, 0)),
                          _value(replayed.get(key, 0)))

    def _summary(self, rec: Record) -> str:
        """What a record holds, in a word: its first MAVLink message type, or the event."""
        if rec.kind == Kind.EVENT:
            try:
                return str(json.loads(rec.payload).get("event", "event"))
            except (ValueError, AttributeError):
                return "event"
        data = rec.payload
        if rec.channel == Channel.RADIO:
            data = _radio_mavlink(data, self.api_mode)[1]
        msgs = _mavlink_messages(data)
        return msgs[0].get_type() if msgs else "output"

    def _diverge(self, n: int, inp: Record | None, index: int, time_us: int, channel: str,
                 message: str, fld: str, recorded: str, replayed: str) -> None:
        in_channel = "-" if inp is None else _INPUT_NAMES.get(inp.channel, "?")
        self.result.divergence = Divergence(time_us * 1e-6, index, n, in_channel, channel,
                                            message, fld, recorded, replayed)


def _as_record(item: Produced) -> Record:
    kind, channel, time_us, payload = item
    if kind == Kind.EVENT:
        payload = json.dumps(payload, sort_keys=True).encode()
    return Record(kind, channel, time_us, payload)


def _same_record(rec: Record, produced: list[Produced]) -> bool:
    """Whether `produced` is one item equal to the recorded `rec`."""
    if len(produced) != 1:
        return False
    kind, channel, time_us, payload = produced[0]
    if (kind, channel, time_us) != (rec.kind, rec.channel, rec.time_us):
        return False
    if kind == Kind.EVENT:
        try:
            return bool(json.loads(rec.payload) == payload)
        except ValueError:
            return False
    return bool(payload == rec.payload)


def _channel_name(kind: Kind, channel: Channel) -> str:
    return "EVENT" if kind == Kind.EVENT else channel.name


_ABSENT = object()


def _value(v: object) -> str:
    if v is _ABSENT:
        return "(absent)"
    if isinstance(v, float):
        return repr(v)
    return json.dumps(v, sort_keys=True) if isinstance(v, dict | list) else repr(v)


def _pair(a: object, b: object) -> tuple[str, str]:
    """Two differing field values as text: floats with 9 significant digits (enough for
    MAVLink's float32 fields), all digits when 9 would not show the difference."""
    if isinstance(a, float) and isinstance(b, float):
        short = (f"{a:.9g}", f"{b:.9g}")
        return short if short[0] != short[1] else (repr(a), repr(b))
    return _value(a), _value(b)


def _kind_text(kind: Kind, channel: Channel) -> str:
    return "an event" if kind == Kind.EVENT else f"an output on {channel.name}"


# -- decoding both sides of a difference ---------------------------------------------------------

def explain_difference(channel: Channel, recorded: bytes, replayed: bytes,
                       api_mode: int = 1) -> tuple[str, str, str, str]:
    """(message, field, recorded value, replayed value) of the first difference of two
    outputs: XBee frame fields first for radio outputs, then the MAVLink messages inside."""
    if channel == Channel.RADIO:
        frames_a, mav_a = _radio_mavlink(recorded, api_mode)
        frames_b, mav_b = _radio_mavlink(replayed, api_mode)
        found = _first_frame_difference(frames_a, frames_b)
        if found is not None and mav_a == mav_b:
            return found
        recorded, replayed = mav_a, mav_b
    found = _first_message_difference(_mavlink_messages(recorded), _mavlink_messages(replayed))
    if found is not None:
        return found
    at = next((i for i, (x, y) in enumerate(zip(recorded, replayed, strict=False)) if x != y),
              min(len(recorded), len(replayed)))
    return ("output", f"(byte {at})", _bytes_at(recorded, at), _bytes_at(replayed, at))


def _bytes_at(data: bytes, at: int) -> str:
    chunk = data[at:at + 8]
    return f"{chunk.hex()} ({len(data)} bytes)" if chunk else f"end ({len(data)} bytes)"


_TX_HEADERS = {xbee.TX64: (">BBQB", ("frame_id", "dest64", "options")),
               xbee.TX16: (">BBHB", ("frame_id", "dest16", "options")),
               xbee.TX_REQUEST: (">BBQHBB", ("frame_id", "dest64", "dest16", "radius",
                                            "options"))}


def _radio_mavlink(data: bytes, api_mode: int) -> tuple[list[dict[str, Any]], bytes]:
    """The API frames of a radio output (their fields) and the MAVLink bytes they carry."""
    import struct

    parser = xbee.FrameParser(api_mode if api_mode in (1, 2) else 1)
    frames: list[dict[str, Any]] = []
    payload = bytearray()
    for frame in parser.feed(bytes(data)):
        d = frame.data
        spec = _TX_HEADERS.get(d[0])
        info: dict[str, Any] = {"frame type": f"0x{d[0]:02X}"}
        if spec is not None and len(d) >= struct.calcsize(spec[0]):
            size = struct.calcsize(spec[0])
            info.update(zip(spec[1], struct.unpack_from(spec[0], d)[1:], strict=True))
            payload += d[size:]
        else:
            info["data"] = d[1:].hex()
        frames.append(info)
    if parser.errors or parser.pending:
        frames.append({"frame type": "undecodable", "errors": dict(parser.errors)})
    return frames, bytes(payload)


def _first_frame_difference(a: list[dict[str, Any]], b: list[dict[str, Any]]
                            ) -> tuple[str, str, str, str] | None:
    for k, (fa, fb) in enumerate(zip(a, b, strict=False)):
        for key in list(fa) + [x for x in fb if x not in fa]:
            if fa.get(key, _ABSENT) != fb.get(key, _ABSENT):
                return (f"XBee frame {k}", key, _value(fa.get(key, _ABSENT)),
                        _value(fb.get(key, _ABSENT)))
    if len(a) != len(b):
        return ("XBee frames", "(count)", str(len(a)), str(len(b)))
    return None


def _mavlink_messages(data: bytes) -> list[Any]:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    try:
        return parser.parse_buffer(bytes(data)) or []
    except mavlink.MAVError:
        return []


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def _first_message_difference(a: list[Any], b: list[Any]) -> tuple[str, str, str, str] | None:
    for ma, mb in zip(a, b, strict=False):
        ta, tb = ma.get_type(), mb.get_type()
        if ta != tb:
            return (ta, "(message type)", ta, tb)
        if ta == "BAD_DATA":
            continue
        for name in ma.get_fieldnames():
            va, vb = getattr(ma, name), getattr(mb, name)
            if isinstance(va, list) and isinstance(vb, list) and len(va) == len(vb):
                for i, (x, y) in enumerate(zip(va, vb, strict=True)):
                    if not _same(x, y):
                        return (ta, f"{name}[{i}]", *_pair(x, y))
            elif not _same(va, vb):
                return (ta, name, *_pair(va, vb))
        for name, va, vb in (("seq", ma.get_seq(), mb.get_seq()),
                             ("srcSystem", ma.get_srcSystem(), mb.get_srcSystem()),
                             ("srcComponent", ma.get_srcComponent(), mb.get_srcComponent())):
            if va != vb:
                return (ta, f"(header {name})", str(va), str(vb))
        if bytes(ma.get_msgbuf()) != bytes(mb.get_msgbuf()):
            return (ta, "(packet bytes)", bytes(ma.get_msgbuf()).hex(),
                    bytes(mb.get_msgbuf()).hex())
    if len(a) != len(b):
        longer = a if len(a) > len(b) else b
        extra = longer[min(len(a), len(b))].get_type()
        return (extra, "(message count)", str(len(a)), str(len(b)))
    return None


# -- a whole run ---------------------------------------------------------------------------------

def replay_run(run_dir: Path, uav: int | None = None,
               key_file: Path | None = None) -> list[JournalReplay]:
    """Replay every journal of a run (or one UAV's); ReplayError when there is none."""
    paths = journal_paths(run_dir, uav)
    cache: list[bytes | ReplayError] = []

    def key_source() -> bytes:
        if not cache:
            try:
                cache.append(signing_key(run_dir_of(Path(run_dir)), key_file))
            except ReplayError as exc:
                cache.append(exc)
        if isinstance(cache[0], ReplayError):
            raise cache[0]
        return cache[0]

    return [replay_journal(p, key_source) for p in paths]


def exit_code(results: list[JournalReplay]) -> int:
    """1 if any journal diverged, else 2 if any was unusable (or none was found), else 3 if
    any was damaged, else 0."""
    statuses = {r.status for r in results}
    if DIVERGED in statuses:
        return DIVERGED_EXIT
    if UNUSABLE in statuses or not results:
        return UNUSABLE_EXIT
    return DAMAGED_EXIT if DAMAGED in statuses else 0
