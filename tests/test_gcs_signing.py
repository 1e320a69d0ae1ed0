"""MAVLink 2 signing of ground-station writes: the OBC's check, its core, and a signed swarm.

The check is compared with pymavlink's own signing (an implementation nobody here wrote):
packets pymavlink signs with the key pass, anything else is refused and counted.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from gcs_rig import Client, Rig, gcs, param_events
from sitl_util import scenario_copy

from groundstation.signing import GcsCodec
from obc import signing
from obc.config import ObcConfig
from obc.core import ObcCore
from wire import fastmav
from wire.hil import mavlink, new_mavlink

PASSPHRASE = "correct horse battery staple"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()  # what MAVProxy's `signing setup` uses
OTHER = hashlib.sha256(b"another key").digest()
T0 = signing.timestamp_from_unix(1_800_000_000.0)


def pymavlink_signer(key: bytes, timestamp: int, link_id: int = 1, sysid: int = 255) -> object:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=190)
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = timestamp
    return mav


def param_set(mav: object, value: float = 0.3, name: bytes = b"PUR_RHO") -> bytes:
    return fastmav.pack(mavlink.MAVLink_param_set_message(1, 1, name, value, 9), mav)


# -- the check -----------------------------------------------------------------------------------

def test_pymavlink_signed_packets_pass_and_replays_do_not() -> None:
    check = signing.SignatureCheck(KEY, T0)
    mav = pymavlink_signer(KEY, T0 + 5)
    first = param_set(mav)
    second = param_set(mav)  # pymavlink advances the timestamp by one per packet
    assert check.check(first) is None
    assert check.check(first) == signing.REPLAY
    assert check.check(second) is None
    older = param_set(pymavlink_signer(KEY, T0 + 1))  # same stream, an earlier timestamp
    assert check.check(older) == signing.REPLAY


def test_unsigned_wrong_key_and_tampered_packets_are_refused() -> None:
    check = signing.SignatureCheck(KEY, T0)
    plain = param_set(new_mavlink(255, 190))
    assert check.check(plain) == signing.UNSIGNED
    assert check.check(param_set(pymavlink_signer(OTHER, T0 + 5))) == signing.BAD_SIGNATURE
    good = bytearray(param_set(pymavlink_signer(KEY, T0 + 5)))
    good[12] ^= 0x01  # one payload bit
    assert check.check(bytes(good)) == signing.BAD_SIGNATURE
    assert check.streams == {}  # nothing refused changed the state


def test_a_forged_future_timestamp_cannot_lock_the_ground_station_out() -> None:
    check = signing.SignatureCheck(KEY, T0)
    forged = param_set(pymavlink_signer(OTHER, (1 << 48) - 10))
    assert check.check(forged) == signing.BAD_SIGNATURE
    assert check.check(param_set(pymavlink_signer(KEY, T0 + 5))) is None


def test_a_new_stream_older_than_a_minute_is_stale() -> None:
    check = signing.SignatureCheck(KEY, T0)
    assert check.check(param_set(pymavlink_signer(KEY, T0 - 61 * 100_000))) == signing.STALE
    assert check.check(param_set(pymavlink_signer(KEY, T0 - 59 * 100_000))) is None
    # another stream (link id 2) is checked on its own
    assert check.check(param_set(pymavlink_signer(KEY, T0 - 30 * 100_000, link_id=2))) is None


def test_the_key_is_never_in_a_repr() -> None:
    check = signing.SignatureCheck(KEY, T0)
    codec = GcsCodec(KEY, 1)
    for text in (repr(check), repr(codec), str(check.__dict__.keys())):
        assert KEY.hex() not in text and repr(KEY) not in text


def test_ground_station_timestamps_increase_and_pymavlink_accepts_them() -> None:
    clock = iter([T0, T0, T0 - 100, T0 + 50]).__next__
    codec = GcsCodec(KEY, 3, clock=clock)
    packets = [codec.pack(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)) for _ in range(4)]
    stamps = [signing.signature_fields(p) for p in packets]
    assert [s[0] for s in stamps] == [3] * 4
    assert [s[1] for s in stamps] == [T0, T0 + 1, T0 + 2, T0 + 50]  # never backwards
    receiver = mavlink.MAVLink(None)
    receiver.signing.secret_key = KEY
    for p in packets:
        msg = receiver.decode(bytearray(p))  # raises on a bad signature
        assert msg.get_signed()


# -- the OBC core --------------------------------------------------------------------------------

def signed_core() -> ObcCore:
    return ObcCore(ObcConfig(sysid=1, n_uavs=3, signing=True, signing_epoch_us=T0 * 10), None, KEY)


def replies(core: ObcCore, datagram: bytes) -> list[object]:
    parser = new_mavlink(255, 190)
    return [m for _, data in core.on_gcs(datagram) for m in parser.parse_buffer(data) or []]


def test_core_accepts_only_signed_fresh_writes_and_counts_the_rest() -> None:
    core = signed_core()
    good = pymavlink_signer(KEY, T0 + 10)
    cases = [
        (param_set(new_mavlink(255, 190)), "unsigned", 0.5),
        (param_set(pymavlink_signer(OTHER, T0 + 10)), "bad-signature", 0.5),
    ]
    accepted = param_set(good, 0.3)
    cases += [(accepted, None, 0.3), (accepted, "replay", 0.3)]
    for datagram, refusal, value in cases:
        msgs = replies(core, datagram)
        echo = next(m for m in msgs if m.get_type() == "PARAM_VALUE")
        assert echo.param_value == pytest.approx(value)
        texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
        if refusal is None:
            assert texts == []
        else:
            assert len(texts) == 1 and f"PARAM_SET refused: {refusal}" in texts[0]
    assert core.params["PUR_RHO"] == pytest.approx(0.3)
    assert core.dropped == {"sign-unsigned": 1, "sign-bad-signature": 1, "sign-replay": 1}
    events = core.take_events()
    assert [e["reason"] for e in events if e["event"] == "sign-refused"] == [
        "unsigned", "bad-signature", "replay"]
    assert [e["new"] for e in events if e["event"] == "param"] == [pytest.approx(0.3)]


def test_core_reads_stay_open_and_commands_need_a_signature() -> None:
    core = signed_core()
    plain = new_mavlink(255, 190)
    read = fastmav.pack(mavlink.MAVLink_param_request_read_message(1, 1, b"PUR_K", -1), plain)
    (value,) = replies(core, read)
    assert value.param_id == "PUR_K"
    cmd = mavlink.MAVLink_command_long_message(1, 1, 520, 0, 0, 0, 0, 0, 0, 0, 0)
    denied = replies(core, fastmav.pack(cmd, plain))
    assert denied[0].get_type() == "COMMAND_ACK"
    assert denied[0].result == mavlink.MAV_RESULT_DENIED
    (ack,) = replies(core, fastmav.pack(cmd, pymavlink_signer(KEY, T0 + 1)))
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED


def test_core_without_its_required_key_refuses_every_write() -> None:
    core = ObcCore(ObcConfig(sysid=1, n_uavs=3, signing=True), None, None)
    msgs = replies(core, param_set(pymavlink_signer(KEY, T0)))
    assert any("refused: no-key" in m.text for m in msgs if m.get_type() == "STATUSTEXT")
    assert core.params["PUR_RHO"] == 0.5


def test_core_verdicts_are_deterministic_for_replay() -> None:
    """No wall clock: the same inputs give the same outputs, whenever they are fed."""
    inputs = [param_set(new_mavlink(255, 190)), param_set(pymavlink_signer(KEY, T0 + 3), 0.2),
              param_set(pymavlink_signer(KEY, T0 + 2), 0.9),
              param_set(pymavlink_signer(OTHER, T0 + 9), 0.8)]
    runs = []
    for _ in range(2):
        core = signed_core()
        runs.append(([core.on_gcs(d) for d in inputs], dict(core.dropped)))
    assert runs[0] == runs[1]
    assert runs[0][1] == {"sign-unsigned": 1, "sign-replay": 1, "sign-bad-signature": 1}


# -- a signed swarm ------------------------------------------------------------------------------

@pytest.mark.slow
def test_signed_swarm_refuses_unsigned_foreign_and_replayed_writes(tmp_path: Path) -> None:
    """About 15 s: a 3-UAV lockstep run whose scenario names a key file."""
    key_file = tmp_path / "swarm.key"
    key_file.write_text(PASSPHRASE + "\n")
    other_file = tmp_path / "other.key"
    other_file.write_text("another passphrase\n")
    scn = scenario_copy(tmp_path, "paper-fig6-three", duration=2000,
                        **{"signing.key_file": str(key_file), "signing.link_id": 7})
    rig = Rig(scn, tmp_path / "run", "--lockstep")
    run = str(rig.out)
    try:
        ends = rig.wait_started()
        rig.wait_sim_time(2.0)
        ok = gcs("set", run, "--uav", "1", "PUR_K", "0.21")  # signed with the scenario's key
        assert ok.returncode == 0, ok.stderr
        foreign = gcs("set", run, "--uav", "1", "PUR_K", "0.22", "--key", str(other_file))
        assert foreign.returncode == 1 and "PARAM_SET refused: bad-signature" in foreign.stderr
        address = ends["uavs"][0]["gcs_udp"]
        plain = Client(address)
        signed = Client(address, key=KEY, link_id=9)
        try:
            plain.hello()
            plain.set("PUR_RHO", 0.31)
            echo, text = plain.answer_to_set("PUR_RHO")
            assert echo.param_value == pytest.approx(0.9) and "PARAM_SET refused: unsigned" in text
            wrong = Client(address, key=OTHER)
            wrong.set("PUR_RHO", 0.32)
            echo, text = wrong.answer_to_set("PUR_RHO")
            wrong.close()
            assert echo.param_value == pytest.approx(0.9) and "bad-signature" in text
            packet = signed.set("PUR_RHO", 0.33)
            echo, text = signed.answer_to_set("PUR_RHO")
            assert echo.param_value == pytest.approx(0.33) and text is None
            signed.send_bytes(packet)  # the same signed bytes again
            echo, text = signed.answer_to_set("PUR_RHO")
            assert echo.param_value == pytest.approx(0.33) and "refused: replay" in text
            # reads need no key
            plain.send(mavlink.MAVLink_param_request_read_message(1, 1, b"PUR_K", -1))
            got = plain.wait_for(lambda m: m.get_type() == "PARAM_VALUE"
                                 and m.param_id == "PUR_K", 3.0)
            assert got.param_value == pytest.approx(0.21)
        finally:
            plain.close()
            signed.close()
    finally:
        rig.stop()
    events = param_events(rig.out / "journal" / "uav-1.journal")
    refused = [e["reason"] for e in events if e["event"] == "sign-refused"]
    assert refused.count("unsigned") == 1 and refused.count("replay") == 1
    assert refused.count("bad-signature") == 2  # swarm gcs --key other, and the raw client
    (exit_event,) = [e for e in events if e["event"] == "exit"]
    assert exit_event["dropped"]["sign-bad-signature"] == 2
    assert exit_event["dropped"]["sign-unsigned"] == 1
    assert exit_event["dropped"]["sign-replay"] == 1
    # the key is nowhere in what the run wrote, nor in what the processes printed
    secrets = [KEY, KEY.hex().encode(), PASSPHRASE.encode()]
    for path in rig.out.rglob("*"):
        if path.is_file():
            data = path.read_bytes()
            assert not any(s in data for s in secrets), path
    assert not any(s.decode(errors="replace") in rig.output for s in secrets)
    head = (rig.out / "journal" / "uav-1.journal").read_bytes()[:4096]
    config = json.loads(head[8:8 + int.from_bytes(head[4:8], "little")])["config"]
    assert config["signing"] is True and config["signing_epoch_us"] > 0
