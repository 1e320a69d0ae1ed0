"""Replay of journals recorded in-process the way the OBC process writes them (tests/replay_util),
from the golden run's inputs with ground-station datagrams in between: an OBC that required
signed writes (the key comes
from the file the run's scenario names, never from the journal, and without the right key the
replay cannot be identical), and restart journals that start from persisted parameters."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import yaml
from replay_util import golden_inputs, record

from obc import journal, signing
from obc.journal import JournalWriter, Kind
from swarm import cli
from swarm.rig import golden
from swarm.runs import replay
from wire import fastmav
from wire.hil import mavlink, new_mavlink

PASSPHRASE = "replay signing test"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()
T0 = signing.timestamp_from_unix(1_800_000_000.0)


def signer(key: bytes, timestamp: int) -> object:
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.signing.secret_key = key
    mav.signing.link_id = 1
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = timestamp
    return mav


def param_set(mav: object, value: float) -> bytes:
    return fastmav.pack(mavlink.MAVLink_param_set_message(1, 1, b"PUR_RHO", value, 9), mav)


def record_signed_run(run: Path, key_file_text: str = PASSPHRASE) -> Path:
    """RUN/journal/uav-1.journal of a signed OBC, RUN/scenario.yaml naming RUN/swarm.key."""
    good = param_set(signer(KEY, T0 + 100), 0.42)
    gcs = {100: good, 120: param_set(new_mavlink(255, 190), 0.33),
           140: param_set(signer(hashlib.sha256(b"other").digest(), T0 + 200), 0.31),
           160: good}  # the same signed bytes again: a replay
    config, inputs = golden_inputs(1, 0, 300, gcs)
    config = dataclasses.replace(config, signing=True, signing_epoch_us=T0 * 10)
    record(run / "journal" / "uav-1.journal", config, {}, KEY, inputs)
    key_file = run / "swarm.key"
    key_file.write_text(key_file_text + "\n")
    data = yaml.safe_load(golden.scenario_text(golden.golden_scenario()))
    data["signing"] = {"key_file": str(key_file), "link_id": 1}
    (run / "scenario.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return run


def test_signed_writes_replay_identically_with_the_scenarios_key(tmp_path: Path) -> None:
    run = record_signed_run(tmp_path / "run")
    events = [json.loads(r.payload) for r in journal.read(run / "journal" / "uav-1.journal")
              .records if r.kind == Kind.EVENT]
    assert [e["new"] for e in events if e["event"] == "param"] == [0.41999998688697815]
    assert [e["reason"] for e in events if e["event"] == "sign-refused"] == [
        "unsigned", "bad-signature", "replay"]
    (result,) = replay.replay_run(run)
    assert result.status == replay.IDENTICAL, result.line()
    assert result.inputs["gcs"] == 4 and result.frames == 300


def test_another_key_makes_the_replay_diverge_at_the_signed_write(tmp_path: Path,
                                                                  capsys) -> None:
    run = record_signed_run(tmp_path / "run")
    other = tmp_path / "other.key"
    other.write_text("not the key\n")
    assert cli.main(["replay", str(run), "--key", str(other)]) == 1
    line = capsys.readouterr().out.strip()
    # the first signed PARAM_SET (after frame 100) is now refused: its echo says the old value
    assert line.startswith("uav-1: DIVERGED at sim time 2.000 s")
    assert "GCS PARAM_VALUE param_value: recorded 0.419999987, replayed 0.899999976;" in line
    assert KEY.hex() not in line and PASSPHRASE not in line


def test_a_missing_or_unusable_key_is_a_one_line_reason_and_exit_2(tmp_path: Path,
                                                                  capsys) -> None:
    run = record_signed_run(tmp_path / "run")
    (run / "swarm.key").unlink()
    assert cli.main(["replay", str(run)]) == 2
    out = capsys.readouterr().out.strip()
    assert out.startswith("uav-1: UNUSABLE: the journal needs the signing key and the scenario")
    assert "signing.key_file" in out and "\n" not in out
    empty = record_signed_run(tmp_path / "empty", key_file_text="")
    assert cli.main(["replay", str(empty)]) == 2
    assert "the signing key file is empty" in capsys.readouterr().out
    (run / "scenario.yaml").unlink()
    assert cli.main(["replay", str(run)]) == 2
    assert "an existing scenario file" in capsys.readouterr().out
    # --key overrides whatever the scenario says
    key = tmp_path / "right.key"
    key.write_text(PASSPHRASE)
    assert cli.main(["replay", str(run), "--key", str(key)]) == 0


def test_restart_journals_replay_from_their_persisted_parameters(tmp_path: Path,
                                                                 capsys) -> None:
    """uav-2.journal tunes PUR_K; uav-2.r1.journal, the restarted OBC, starts from the value
    persisted then (its header's params) and must replay with it, not with the default."""
    tune = fastmav.pack(mavlink.MAVLink_param_set_message(2, 1, b"PUR_K", 0.35, 9),
                        new_mavlink(255, 190))
    run = tmp_path / "run"
    config, first = golden_inputs(2, 0, 200, {150: tune})
    record(run / "journal" / "uav-2.journal", config, {}, None, first)
    _, second = golden_inputs(2, 400, 300)
    record(run / "journal" / "uav-2.r1.journal", config, {"PUR_K": 0.35}, None, second)
    config1, other = golden_inputs(1, 0, 100)
    record(run / "journal" / "uav-1.journal", config1, {}, None, other)
    assert cli.main(["replay", str(run)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split(":")[0] for line in lines] == ["uav-1", "uav-2", "uav-2.r1"]
    assert "300 frames, sim time 8.000-13.980 s" in lines[2]
    assert cli.main(["replay", str(run), "--uav", "2"]) == 0
    assert capsys.readouterr().out.count("identical") == 2
    assert cli.main(["replay", str(run / "journal" / "uav-2.r1.journal")]) == 0
    assert capsys.readouterr().out.startswith("uav-2.r1: identical: ")
    # the same restart journal claiming the default gain cannot replay identically
    j = journal.read(run / "journal" / "uav-2.r1.journal")
    (tmp_path / "lie" / "journal").mkdir(parents=True)
    w = JournalWriter(tmp_path / "lie" / "journal" / "uav-2.r1.journal",
                      {**j.header, "params": {}})
    for r in j.records:
        w.add(r.kind, r.channel, r.time_us, r.payload)
    w.close()
    (result,) = replay.replay_run(tmp_path / "lie")
    assert result.status == replay.DIVERGED and result.divergence is not None
