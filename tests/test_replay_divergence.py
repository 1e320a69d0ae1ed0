"""`swarm replay` finds and explains the first divergence: each test edits one record of UAV 1's
journal of the golden inputs as the current code writes it (tests/replay_util; re-encoded
properly: MAVLink CRC, XBee checksum, journal CRC) and checks the report names that record's
sim time, channel, message, field and both values."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from replay_util import current_run

from link import frames as xbee
from obc import journal
from obc.journal import Channel, JournalWriter, Kind, Record
from swarm import cli
from swarm.runs import replay
from wire.hil import mavlink

Edit = Callable[[int, Record], list[Record]]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return current_run(tmp_path_factory.mktemp("current") / "run")


@pytest.fixture(scope="module")
def source(run: Path) -> Path:
    return run / "journal" / "uav-1.journal"


def rewrite(src: Path, dst: Path, edit: Edit) -> Path:
    """A copy of journal `src` with each record replaced by edit(index, record)."""
    j = journal.read(src)
    dst.parent.mkdir(parents=True, exist_ok=True)
    w = JournalWriter(dst, j.header)
    for k, rec in enumerate(j.records):
        for r in edit(k, rec):
            w.add(r.kind, r.channel, r.time_us, r.payload)
    w.close()
    return dst


def nth(source: Path, kind: Kind, channel: Channel, n: int) -> int:
    """Index of the n-th record of a kind and channel in journal `source`."""
    hits = [k for k, r in enumerate(journal.read(source).records)
            if r.kind == kind and r.channel == channel]
    return hits[n]


def messages(data: bytes) -> list[object]:
    parser = mavlink.MAVLink(None)
    return parser.parse_buffer(data) or []


def repack(data: bytes, change: Callable[[object], None], which: str | None = None) -> bytes:
    """MAVLink packets `data` with `change` applied to the first message of type `which`."""
    out = b""
    done = False
    for msg in messages(data):
        if not done and (which is None or msg.get_type() == which):
            change(msg)
            done = True
        codec = mavlink.MAVLink(None, srcSystem=msg.get_srcSystem(),
                                srcComponent=msg.get_srcComponent())
        codec.seq = msg.get_seq()
        out += msg.pack(codec)
    assert done
    return out


def replay_one(path: Path) -> replay.JournalReplay:
    (result,) = [replay.replay_journal(path)]
    return result


def test_a_changed_actuator_value_is_named(tmp_path: Path, source: Path) -> None:
    at = nth(source, Kind.OUTPUT, Channel.SIM, 700)
    original = journal.read(source).records[at]

    def bump(msg: object) -> None:
        msg.controls[1] += 0.01  # type: ignore[attr-defined]

    changed = repack(original.payload, bump)
    path = rewrite(source, tmp_path / "uav-1.journal", lambda k, r: [
        Record(r.kind, r.channel, r.time_us, changed) if k == at else r])
    result = replay_one(path)
    d = result.divergence
    assert result.status == replay.DIVERGED and d is not None
    assert d.record == at and d.time_s == pytest.approx(original.time_us * 1e-6)
    assert (d.channel, d.message, d.field) == ("SIM", "HIL_ACTUATOR_CONTROLS", "controls[1]")
    assert float(d.recorded) == pytest.approx(messages(changed)[0].controls[1], rel=1e-8)
    assert float(d.replayed) == pytest.approx(messages(original.payload)[0].controls[1],
                                              rel=1e-8)
    assert d.input_channel == "sim" and result.frames == 701  # stopped at the first divergence


def test_a_changed_position_in_a_radio_broadcast_is_named_through_the_xbee_frames(
        tmp_path: Path, source: Path) -> None:
    at = nth(source, Kind.OUTPUT, Channel.RADIO, 20)
    original = journal.read(source).records[at]
    frames = xbee.FrameParser(1).feed(original.payload)
    tx = [(f.data[:11], f.data[11:]) for f in frames]  # TX64 header, payload chunk

    def north(msg: object) -> None:
        msg.lat += 1  # type: ignore[attr-defined]

    mav = repack(b"".join(chunk for _, chunk in tx), north, "GLOBAL_POSITION_INT")
    out, pos = b"", 0
    for head, chunk in tx:  # same fragmentation as the original
        out += xbee.encode_frame(head + mav[pos:pos + len(chunk)], 1)
        pos += len(chunk)
    path = rewrite(source, tmp_path / "uav-1.journal", lambda k, r: [
        Record(r.kind, r.channel, r.time_us, out) if k == at else r])
    d = replay_one(path).divergence
    assert d is not None and d.record == at
    assert (d.channel, d.message, d.field) == ("RADIO", "GLOBAL_POSITION_INT", "lat")
    assert int(d.recorded) == int(d.replayed) + 1


def test_a_changed_xbee_frame_header_is_named(tmp_path: Path, source: Path) -> None:
    at = nth(source, Kind.OUTPUT, Channel.RADIO, 3)
    original = journal.read(source).records[at]
    (frame,) = xbee.FrameParser(1).feed(original.payload)
    data = bytearray(frame.data)
    data[1] = 7  # frame id: the OBC asks for no transmit status on broadcasts (0)
    changed = xbee.encode_frame(bytes(data), 1)
    path = rewrite(source, tmp_path / "uav-1.journal", lambda k, r: [
        Record(r.kind, r.channel, r.time_us, changed) if k == at else r])
    d = replay_one(path).divergence
    assert d is not None and (d.channel, d.message, d.field) == ("RADIO", "XBee frame 0",
                                                                 "frame_id")
    assert (d.recorded, d.replayed) == ("7", "0")


def test_a_changed_telemetry_value_is_named(tmp_path: Path, source: Path) -> None:
    at = nth(source, Kind.OUTPUT, Channel.GCS, 30)
    original = journal.read(source).records[at]
    assert "VFR_HUD" in [m.get_type() for m in messages(original.payload)]

    def faster(msg: object) -> None:
        msg.airspeed += 1.0  # type: ignore[attr-defined]

    changed = repack(original.payload, faster, "VFR_HUD")
    path = rewrite(source, tmp_path / "uav-1.journal", lambda k, r: [
        Record(r.kind, r.channel, r.time_us, changed) if k == at else r])
    d = replay_one(path).divergence
    assert d is not None and (d.channel, d.message, d.field) == ("GCS", "VFR_HUD", "airspeed")
    assert float(d.recorded) == pytest.approx(float(d.replayed) + 1.0)


def test_changed_sensor_input_makes_the_replayed_outputs_differ(tmp_path: Path,
                                                                source: Path) -> None:
    """The use case: the same journal, another behaviour (here: other inputs) -> exit 1."""
    at = nth(source, Kind.INPUT, Channel.SIM, 400)
    original = journal.read(source).records[at]

    def spin(msg: object) -> None:
        msg.xgyro += 0.5  # type: ignore[attr-defined]

    changed = repack(original.payload, spin, "HIL_SENSOR")
    path = rewrite(source, tmp_path / "uav-1.journal", lambda k, r: [
        Record(r.kind, r.channel, r.time_us, changed) if k == at else r])
    d = replay_one(path).divergence
    assert d is not None and d.record > at and d.after_input >= 400
    assert d.channel == "SIM" and d.message == "HIL_ACTUATOR_CONTROLS"
    assert d.field.startswith("controls[")


def test_missing_extra_retimed_outputs_and_events(tmp_path: Path, source: Path) -> None:
    records = journal.read(source).records
    out_at = nth(source, Kind.OUTPUT, Channel.GCS, 10)
    mode_at = next(k for k, r in enumerate(records) if r.kind == Kind.EVENT)
    cases: list[tuple[str, Edit, str, str]] = [
        # the replay produces an output that the journal does not have
        ("dropped", lambda k, r: [] if k == out_at else [r], "(extra)", "GCS"),
        # the journal has an output the replay does not produce
        ("doubled", lambda k, r: [r, r] if k == out_at else [r], "(missing)", "GCS"),
        ("retimed", lambda k, r: [Record(r.kind, r.channel, r.time_us + 20000, r.payload)
                                  if k == out_at else r], "(journal time)", "GCS"),
        ("mode", lambda k, r: [Record(r.kind, r.channel, r.time_us, r.payload.replace(
            b'"pursuit"', b'"hold"')) if k == mode_at else r], "mode", "EVENT"),
    ]
    for name, edit, field, channel in cases:
        d = replay_one(rewrite(source, tmp_path / name / "uav-1.journal", edit)).divergence
        assert d is not None, name
        assert (d.field, d.channel) == (field, channel), (name, d)
    d = replay_one(rewrite(source, tmp_path / "mode2" / "uav-1.journal", cases[3][1])).divergence
    assert d is not None and (d.message, d.recorded, d.replayed) == ("mode", "'hold'",
                                                                     "'pursuit'")


def test_drop_counters_of_the_exit_record_are_compared(tmp_path: Path, source: Path) -> None:
    def fake_drops(k: int, r: Record) -> list[Record]:
        if r.kind == Kind.EVENT and json.loads(r.payload)["event"] == "exit":
            ev = json.loads(r.payload)
            ev["dropped"] = {"sim-bad-packet": 3}
            return [Record(r.kind, r.channel, r.time_us, json.dumps(ev).encode())]
        return [r]

    d = replay_one(rewrite(source, tmp_path / "uav-1.journal", fake_drops)).divergence
    assert d is not None and (d.message, d.field) == ("exit", "dropped['sim-bad-packet']")
    assert (d.recorded, d.replayed) == ("3", "0")


def test_the_command_prints_the_divergence_per_uav_and_exits_1(tmp_path: Path, run: Path,
                                                               source: Path, capsys) -> None:
    run = shutil.copytree(run, tmp_path / "run")
    at = nth(source, Kind.OUTPUT, Channel.SIM, 100)

    def bump(msg: object) -> None:
        msg.controls[0] = 0.75  # type: ignore[attr-defined]

    changed = repack(journal.read(source).records[at].payload, bump)
    rewrite(source, run / "journal" / "uav-1.journal", lambda k, r: [
        Record(r.kind, r.channel, r.time_us, changed) if k == at else r])
    assert cli.main(["replay", str(run)]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("uav-1: DIVERGED at sim time 2.000 s (record 222, after input "
                               "108 (sim)): ")
    assert "SIM HIL_ACTUATOR_CONTROLS controls[0]: recorded 0.75, replayed " in lines[0]
    assert lines[1].startswith("uav-2: identical") and lines[2].startswith("uav-3: identical")
    assert cli.main(["replay", str(run), "--uav", "2"]) == 0
    assert capsys.readouterr().out.count("\n") == 1
