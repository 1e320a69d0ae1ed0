"""Truncated and corrupted journals, tlogs and ground truth given to `swarm replay` and
`swarm report`: a clear line and a documented exit code, never a traceback.

`swarm replay` (swarm/commands/replay.py): a journal cut short (a torn tail) is replayed up to
its last complete block, exit 0 when that part is identical; a damaged one (readable data
after the damage) is replayed around the damage and exits 3; exit 2 when nothing of it is
usable.
`swarm report` reads scenario.yaml, truth.csv (malformed lines and an incomplete last sample
are skipped) and the JSON side files (ignored when unreadable); it does not read the tlogs or
journals, so damaged ones do not change what it writes.
"""

from __future__ import annotations

import json
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

import pytest
from pymavlink import mavutil
from replay_util import current_run

from obc import journal
from obc.journal import Channel, JournalWriter, Kind
from sim.tlog import TlogWriter
from swarm import cli
from swarm.rig import golden
from swarm.runs import replay
from wire import fastmav

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / golden.GOLDEN_NAME


def swj1_copy(path: Path) -> Path:
    """The journal at `path` in the first format (SWJ1: every record uncompressed with its own
    header and CRC), the layout old runs have; written once to a temporary file."""
    jr = journal.read(path)
    head = json.dumps(jr.header).encode()
    out = [b"SWJ1", struct.pack("<I", len(head)), head, struct.pack("<I", zlib.crc32(head))]
    for r in jr.records:
        out += [struct.pack("<IBBQI", len(r.payload), int(r.kind), int(r.channel), r.time_us,
                            zlib.crc32(r.payload)), r.payload]
    target = Path(tempfile.mkdtemp(prefix="swj1-")) / path.name
    target.write_bytes(b"".join(out))
    return target


# The golden run's first journal as an old run would have it (the reader reads both formats).
SOURCE = swj1_copy(GOLDEN / "journal" / "uav-1.journal")


@pytest.fixture(scope="module")
def current(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A golden-like run directory whose journals the current code wrote (tests/replay_util)."""
    return current_run(tmp_path_factory.mktemp("current") / "run")


def head_size(data: bytes) -> int:
    """Bytes of a journal's magic, header and header checksum."""
    return 8 + int.from_bytes(data[4:8], "little") + 4


def block_offsets(data: bytes) -> list[tuple[int, int]]:
    """(byte offset, records before it) of each block of an SWJ2 journal, by its layout."""
    offsets, pos = [], head_size(data)
    while pos < len(data):
        assert data[pos:pos + 4] == b"SWJb"
        offsets.append((pos, int.from_bytes(data[pos + 8:pos + 12], "little")))
        pos += 21 + int.from_bytes(data[pos + 4:pos + 8], "little")
    return offsets


def record_offsets(data: bytes) -> list[int]:
    """Byte offset of each record of an SWJ1 journal (the golden run's), by its layout."""
    offsets, pos = [], head_size(data)
    while pos < len(data):
        offsets.append(pos)
        pos += 18 + int.from_bytes(data[pos:pos + 4], "little")
    return offsets


def one_journal(tmp: Path, data: bytes, name: str = "uav-1.journal") -> Path:
    path = tmp / "run" / "journal" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


# -- journals -----------------------------------------------------------------------------------

def test_a_journal_cut_anywhere_replays_up_to_its_last_complete_block(tmp_path: Path,
                                                                     current: Path) -> None:
    """A torn tail (what SIGKILL or a short write leaves): identical, cut short, exit 0."""
    data = (current / "journal" / "uav-1.journal").read_bytes()
    blocks = block_offsets(data)
    assert len(blocks) > 20
    rng = random.Random(7)
    cuts = [blocks[1][0] + 3, blocks[5][0] + 25, blocks[-3][0] + 1, len(data) - 1] + \
        [rng.randrange(blocks[0][0] + 1, len(data)) for _ in range(8)]
    for cut in cuts:
        path = one_journal(tmp_path / str(cut), data[:cut])
        result = replay.replay_journal(path)
        at, whole = max(b for b in blocks if b[0] < cut)
        assert result.status == replay.IDENTICAL, (cut, result.line())
        assert result.records == whole and result.gaps == []
        assert result.stopped is not None and f"at byte {at}" in result.stopped
        assert "the journal stops early" in result.line() and "replayed up to there" in \
            result.line()
        assert replay.exit_code([result]) == 0


def test_a_journal_cut_between_blocks_is_a_killed_run(tmp_path: Path, current: Path) -> None:
    data = (current / "journal" / "uav-1.journal").read_bytes()
    at, whole = block_offsets(data)[10]
    result = replay.replay_journal(one_journal(tmp_path, data[:at]))
    assert result.status == replay.IDENTICAL and result.stopped is None
    assert not result.complete and result.records == whole
    assert result.line().endswith("; no exit record (the OBC was killed?)") or \
        "replayed records of the last input never recorded" in result.line()


def flip(data: bytes, at: int, count: int = 4) -> bytes:
    return data[:at] + bytes(b ^ 0xFF for b in data[at:at + count]) + data[at + count:]


def test_mid_file_damage_is_skipped_the_rest_read_and_the_replay_exits_3(
        tmp_path: Path, current: Path, capsys) -> None:
    """Four bytes flipped in the middle (the issue's case): DAMAGED, exit 3, not identical;
    the reader resynchronises at the next segment and reads the rest."""
    data = (current / "journal" / "uav-1.journal").read_bytes()
    whole = journal.read(current / "journal" / "uav-1.journal")
    blocks = block_offsets(data)
    at, before = blocks[len(blocks) // 2]
    damaged = journal.read(one_journal(tmp_path / "r", flip(data, at + 30)))
    assert damaged.stopped is None and len(damaged.gaps) == 1
    gap = damaged.gaps[0]
    assert gap.start_byte == at and gap.at_record == before and "checksum mismatch" in gap.reason
    # what comes after the gap is exactly the intact journal's records from a segment start
    assert gap.lost_records == len(whole.records) - len(damaged.records) > 0
    assert damaged.records[:before] == whole.records[:before]
    assert damaged.records[before:] == whole.records[before + gap.lost_records:]
    assert gap.end_byte in [b[0] for b in blocks] and gap.end_byte > at
    assert data[gap.end_byte + 16] & 1  # it starts a segment (NEW_SEGMENT)
    assert cli.main(["replay", str(tmp_path / "r" / "run")]) == replay.DAMAGED_EXIT == 3
    out = capsys.readouterr().out
    assert out.startswith("uav-1: DAMAGED: ") and f"bytes {at}-{gap.end_byte} unreadable" in out
    assert f"{gap.lost_records} records lost" in out and "identical:" not in out
    result = replay.replay_journal(tmp_path / "r" / "run" / "journal" / "uav-1.journal")
    assert result.status == replay.DAMAGED and result.divergence is None
    # the core missed the inputs of the lost records: the rest is read but not checkable,
    # and the line says from where and what differs first
    assert result.not_checked > 0 and result.after_damage is not None
    assert result.verified_after_damage + result.not_checked + result.skipped == \
        len(damaged.records) - before - 1  # less the exit record
    assert f"{result.not_checked} not checked" in result.line()


def test_a_damaged_output_record_of_an_old_journal_is_skipped_and_the_rest_verified(
        tmp_path: Path, capsys) -> None:
    """SWJ1 (the golden run's format): one record's payload damaged. The reader resumes at
    the next record; an OUTPUT lost leaves the core's inputs whole, so the replay verifies
    every record after it, and still exits 3. The same file cut there (a torn tail) is
    identical, exit 0."""
    data = SOURCE.read_bytes()
    offsets = record_offsets(data)
    records = journal.read(SOURCE).records
    k = next(i for i in range(len(records) // 2, len(records))
             if records[i].kind == Kind.OUTPUT and records[i].channel == Channel.SIM)
    path = one_journal(tmp_path / "a", flip(data, offsets[k] + 30))
    result = replay.replay_journal(path)
    assert result.status == replay.DAMAGED and len(result.gaps) == 1
    gap = result.gaps[0]
    assert (gap.start_byte, gap.end_byte, gap.lost_records) == (offsets[k], offsets[k + 1], 1)
    assert gap.reason == f"checksum mismatch in record {k} at byte {offsets[k]}"
    # every record after it verified (less the exit record); skipped: what the core replayed
    # in place of the lost record
    assert result.not_checked == 0 and result.skipped == 1
    assert result.verified_after_damage == len(records) - k - 2
    assert f"{result.verified_after_damage} records after it verified" in result.line()
    assert cli.main(["replay", str(path.parent.parent)]) == 3
    assert capsys.readouterr().out.startswith("uav-1: DAMAGED: ")
    torn = one_journal(tmp_path / "b", data[:offsets[k] + 30])
    assert cli.main(["replay", str(torn.parent.parent)]) == 0
    assert "uav-1: identical: " in capsys.readouterr().out
    huge = bytearray(data)
    huge[offsets[10]:offsets[10] + 4] = struct.pack("<I", 1 << 30)  # a length field
    result = replay.replay_journal(one_journal(tmp_path / "c", bytes(huge)))
    assert result.status == replay.DAMAGED and result.gaps[0].reason == \
        f"corrupt record header at byte {offsets[10]}"
    assert result.gaps[0].end_byte == offsets[11]  # found by scanning, not by its length


def test_a_bad_last_block_is_damage_not_a_tear(tmp_path: Path, current: Path) -> None:
    """A complete last block whose checksum fails is not what a kill leaves: damaged."""
    data = (current / "journal" / "uav-1.journal").read_bytes()
    result = replay.replay_journal(one_journal(tmp_path, flip(data, len(data) - 5, 1)))
    assert result.status == replay.DAMAGED and replay.exit_code([result]) == 3
    assert result.gaps[0].start_byte == block_offsets(data)[-1][0]


def header_journal(header: object) -> bytes:
    head = json.dumps(header).encode()
    return b"SWJ1" + struct.pack("<I", len(head)) + head + struct.pack("<I", zlib.crc32(head))


@pytest.mark.parametrize(("data", "reason"), [
    (b"", "not an OBC journal"),
    (b"SWJ", "not an OBC journal"),
    (b"PK\x03\x04 a zip file, not a journal", "not an OBC journal"),
    (SOURCE.read_bytes()[:40], "truncated header"),
    (SOURCE.read_bytes()[:8] + b"x" * head_size(SOURCE.read_bytes()), "header checksum mismatch"),
    (header_journal(["not", "a", "mapping"]), "no OBC configuration"),
    (header_journal({"format": 2, "config": {}, "params": {}}), "journal format 2 is not 1"),
    (header_journal({"format": 1, "config": {"sysid": 1, "n_uavs": 3, "wings": 2},
                     "params": {}}), "config.wings: unknown field"),
    (header_journal({"format": 1, "config": {"sysid": 9, "n_uavs": 3}, "params": {}}),
     "config.sysid: 9 is not allowed; expected 1..3"),
    (header_journal({"format": 1, "config": {"sysid": 1, "n_uavs": 3},
                     "params": {"PUR_RHO": 7.0}}), "PUR_RHO: 7 outside"),
    (header_journal({"format": 1, "config": {"sysid": 1, "n_uavs": 3}, "params": {}}),
     "no record to replay"),
    (SOURCE.read_bytes()[:head_size(SOURCE.read_bytes()) + 9], "no complete record ("),
], ids=["empty", "short", "zip", "cut-header", "bad-header-crc", "header-list", "format-2",
        "unknown-key", "bad-sysid", "bad-param", "no-record", "cut-first-record"])
def test_an_unusable_journal_is_one_line_and_exit_2(tmp_path: Path, capsys, data: bytes,
                                                   reason: str) -> None:
    run_dir = one_journal(tmp_path, data).parent.parent
    assert cli.main(["replay", str(run_dir)]) == 2
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and out.startswith("uav-1: UNUSABLE: ") and reason in out


def test_divergence_wins_over_an_unusable_journal_and_each_gets_its_line(
        tmp_path: Path, current: Path, capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(current, run)
    (run / "journal" / "uav-2.journal").write_bytes(b"garbage")
    src = journal.read(current / "journal" / "uav-1.journal")
    w = JournalWriter(run / "journal" / "uav-1.journal", src.header)
    for k, r in enumerate(src.records[:500]):
        payload = r.payload
        if r.kind == Kind.OUTPUT and r.channel == Channel.GCS and k > 300:
            payload = payload[:-1] + bytes([payload[-1] ^ 1])  # a CRC byte: BAD_DATA
        w.add(r.kind, r.channel, r.time_us, payload)
    w.close()
    assert cli.main(["replay", str(run)]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split(":")[1].split()[0] for line in lines] == ["DIVERGED", "UNUSABLE",
                                                                  "identical"]


def test_run_directory_problems_are_usage_errors(tmp_path: Path, capsys) -> None:
    assert cli.main(["replay", str(tmp_path / "nowhere")]) == 2
    assert "no such run directory" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert cli.main(["replay", str(tmp_path / "empty")]) == 2
    assert "no journal (expected journal/uav-N.journal)" in capsys.readouterr().err
    assert cli.main(["replay", str(GOLDEN), "--uav", "7"]) == 2
    assert "no journal of UAV 7" in capsys.readouterr().err


def test_fuzzed_journals_never_crash_the_replay(tmp_path: Path, current: Path) -> None:
    """Random byte edits anywhere (header included): each ends as a line and an exit code.

    0 (a cut), 3 (damage the reader skipped) or 2 (the header); 1 is possible only if a
    damaged block's CRC-32 still matched."""
    data = (current / "journal" / "uav-1.journal").read_bytes()[:40_000]
    rng = random.Random(3)
    for k in range(40):
        b = bytearray(data)
        for _ in range(rng.randrange(1, 6)):
            op = rng.randrange(3)
            at = rng.randrange(len(b))
            if op == 0:
                b[at] ^= 1 << rng.randrange(8)
            elif op == 1:
                b[at:at + rng.randrange(1, 40)] = rng.randbytes(rng.randrange(0, 40))
            else:
                del b[at:]
        results = replay.replay_run(one_journal(tmp_path / str(k), bytes(b)).parent.parent)
        assert replay.exit_code(results) in (0, 1, 2, 3)
        assert all(r.line().startswith("uav-1: ") for r in results)


def test_the_command_on_damaged_journals_prints_no_traceback(tmp_path: Path, current: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(current, run)
    data = (run / "journal" / "uav-1.journal").read_bytes()
    (run / "journal" / "uav-1.journal").write_bytes(data[:len(data) // 3])
    (run / "journal" / "uav-3.journal").write_bytes(b"\0" * 100)
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "replay", str(run)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2 and proc.stderr == ""
    lines = proc.stdout.strip().splitlines()
    assert "uav-1: identical" in lines[0] and "the journal stops early" in lines[0]
    assert lines[1].startswith("uav-2: identical") and "stops" not in lines[1]
    assert lines[2] == f"uav-3: UNUSABLE: {run / 'journal' / 'uav-3.journal'}: not an OBC " \
                       "journal (no b'SWJ2' or b'SWJ1' magic)"


# -- tlogs ----------------------------------------------------------------------------------------

def make_tlog(path: Path) -> int:
    """A tlog of what the sim sent UAV 1 (the golden journal's SIM inputs); packets written."""
    w = TlogWriter(path)
    count = 0
    epoch_us = 1_800_000_000_000_000
    for r in journal.read(SOURCE).records[:3000]:
        if r.kind == Kind.INPUT and r.channel == Channel.SIM:
            w.add_datagram(epoch_us + r.time_us, r.payload)
            count += len(fastmav.packets(r.payload))
    w.close()
    return count


def tlog_packets(path: Path) -> int:
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    count = 0
    while conn.recv_match() is not None:
        count += 1
    conn.close()
    return count


def test_damaged_tlogs_do_not_change_report_or_replay(tmp_path: Path, current: Path,
                                                     capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(current, run)
    (run / "tlog").mkdir()
    whole = make_tlog(run / "tlog" / "uav-1.tlog")
    data = (run / "tlog" / "uav-1.tlog").read_bytes()
    assert tlog_packets(run / "tlog" / "uav-1.tlog") == whole
    cut = run / "tlog" / "uav-2.tlog"
    cut.write_bytes(data[:len(data) // 2 + 13])  # mid-packet, as after a kill
    readable = tlog_packets(cut)
    assert 0.45 * whole < readable < 0.55 * whole  # pymavlink reads up to the cut, no error
    junk = bytearray(data)
    for k in range(0, len(junk), 997):
        junk[k] ^= 0xFF
    (run / "tlog" / "uav-3.tlog").write_bytes(bytes(junk))
    assert tlog_packets(run / "tlog" / "uav-3.tlog") < whole
    assert cli.main(["report", str(run)]) == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["duration_s"] == 30.0
    assert cli.main(["replay", str(run)]) == 0
    assert capsys.readouterr().out.count(": identical: ") == 3


# -- ground truth and side files for `swarm report` --------------------------------------------

def report(run: Path, capsys) -> tuple[int, str, dict | None]:
    code = cli.main(["report", str(run)])
    err = capsys.readouterr().err
    summary = run / "summary.json"
    return code, err, json.loads(summary.read_text()) if summary.exists() else None


def test_report_on_damaged_ground_truth(tmp_path: Path, capsys) -> None:
    lines = (GOLDEN / "truth.csv").read_text().splitlines(keepends=True)
    header, rows = lines[0], lines[1:]
    noisy = rows[:300] + ["garbage\n", "1,2,3\n", "nan,1,2,3,4,5,6\n", "\x00\xff\n"] + \
        rows[300:]
    cases = {
        "cut-mid-line": (header + "".join(rows)[:-25], 0, 29.8),
        "cut-mid-sample": (header + "".join(rows[:-1]), 0, 29.8),
        "noisy": (header + "".join(noisy), 0, 30.0),
        "binary-tail": (header + "".join(rows) + "\x00\x01\x02" * 50, 0, 30.0),
        "wrong-header": ("t,x,y\n" + "".join(rows), 1, None),
        "header-only": (header, 1, None),
        "one-sample": (header + "".join(rows[:3]), 1, None),
    }
    for name, (text, code, duration) in cases.items():
        run = tmp_path / name
        shutil.copytree(GOLDEN, run)
        (run / "truth.csv").write_bytes(text.encode("latin-1"))
        got, err, summary = report(run, capsys)
        assert got == code, (name, err)
        if code == 0:
            assert summary is not None and summary["duration_s"] == pytest.approx(duration)
        else:
            assert err.count("\n") == 1 and "truth" in err and not (run / "summary.json").exists()
    run = tmp_path / "missing"
    shutil.copytree(GOLDEN, run)
    (run / "truth.csv").unlink()
    got, err, _ = report(run, capsys)
    assert got == 1 and "cannot read" in err and err.count("\n") == 1


def test_report_ignores_unreadable_side_files(tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(GOLDEN, run)
    assert report(run, capsys)[0] == 0
    clean = json.loads((run / "summary.json").read_text())
    for name, text in (("events.json", "[{"), ("sim-result.json", "\x00"),
                       ("link-stats.json", '{"totals": '), ("run.json", "[1, 2]")):
        (run / name).write_text(text)
    (run / "params").mkdir()
    (run / "params" / "uav-1.json").write_text('{"values": ')
    (run / "params" / "uav-2.json").write_text('{"values": [1, 2]}')
    code, err, summary = report(run, capsys)
    assert code == 0, err
    assert summary is not None and summary["measured"] == clean["measured"]
    assert summary["interrupted"] is True  # no readable run.json: the launcher never finished


def test_report_on_a_non_numeric_persisted_parameter(tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(GOLDEN, run)
    (run / "params").mkdir()
    (run / "params" / "uav-1.json").write_text('{"values": {"PUR_RHO": "abc"}}')
    assert report(run, capsys)[0] == 0


def test_report_on_a_damaged_scenario(tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(GOLDEN, run)
    text = (run / "scenario.yaml").read_text()
    for damaged in (text[:len(text) // 2], text.replace("model: sixdof", "model: [")):
        (run / "scenario.yaml").write_text(damaged)
        code, err, _ = report(run, capsys)
        assert code == 2 and err.count("\n") == 1 and "scenario.yaml" in err
    (run / "scenario.yaml").unlink()
    code, err, _ = report(run, capsys)
    assert code == 1 and "not a run directory" in err


def test_report_says_which_journal_is_damaged_and_exits_3(tmp_path: Path, current: Path,
                                                         capsys) -> None:
    """`swarm report` checks each journal's CRCs: a damaged one is a line and exit 3 (as
    `swarm replay` would exit), with the summary written; a torn one is only noted."""
    run = tmp_path / "run"
    shutil.copytree(current, run)
    data = (run / "journal" / "uav-2.journal").read_bytes()
    at, _ = block_offsets(data)[len(block_offsets(data)) // 2]
    (run / "journal" / "uav-2.journal").write_bytes(flip(data, at + 30))
    cut = (run / "journal" / "uav-3.journal").read_bytes()
    (run / "journal" / "uav-3.journal").write_bytes(cut[:len(cut) // 2])
    code, err, summary = report(run, capsys)
    assert code == 3
    assert err.count("\n") == 1 and err.startswith("swarm report: journal uav-2: damaged: ")
    assert f"bytes {at}-" in err
    assert summary is not None and summary["measured"]  # written all the same
    journals = summary["journals"]
    assert [journals[f"uav-{u}"]["status"] for u in (1, 2, 3)] == ["intact", "damaged",
                                                                   "cut short"]
    assert journals["uav-1"]["records"] == journal.read(run / "journal" / "uav-1.journal").count
    assert cli.main(["replay", str(run)]) == 3
