"""What the OBC core says to standard ground stations (in-process, about 5 s): the MAVLink FTP
NAK for every request, and pursuit modes that pymavlink (hence MAVProxy) names as documented."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from pymavlink import mavutil

from obc import journal
from obc.config import ObcConfig
from obc.core import ObcCore
from obc.journal import Channel, Kind
from swarm.rig import golden
from wire import fastmav, modes
from wire.hil import mavlink, new_mavlink

GOLDEN = Path(__file__).resolve().parent / "golden" / golden.GOLDEN_NAME
FTP_HEADER = struct.Struct("<HBBBBBBI")  # mavlink.io/en/services/ftp.html, "Payload Format"
FTP_ACK, FTP_NAK, FTP_ERR_UNKNOWN_COMMAND = 128, 129, 7
# The spec's request opcodes: TerminateSession .. BurstReadFile, and MAVProxy's
# ListDirectoryWithTime (16), which servers that do not know it must NAK.
FTP_REQUESTS = range(0, 17)
# docs/wire.md, "Pursuit modes": what MAVProxy shows for each (ArduPlane's names for these numbers)
SHOWN = {"init": "INITIALISING", "pursuit": "AUTO", "blind": "GUIDED", "target-only": "LOITER",
         "hold": "CIRCLE"}


def core(uav: int = 1) -> ObcCore:
    j = journal.read(GOLDEN / "journal" / f"uav-{uav}.journal")
    return ObcCore(ObcConfig.from_dict(j.header["config"]))


def ftp_request(gcs: object, opcode: int, seq: int, *, target: int = 1,
                session: int = 3) -> bytes:
    body = FTP_HEADER.pack(seq, session, opcode, 5, 0, 0, 0, 0) + b"@PARAM"
    return fastmav.pack(mavlink.MAVLink_file_transfer_protocol_message(
        0, target, 1, list(body.ljust(251, b"\0"))), gcs)


def answers(obc: ObcCore, datagram: bytes) -> list[object]:
    parser = new_mavlink(255, 190)
    return [m for ch, data in obc.on_gcs(datagram) if ch == Channel.GCS
            for m in parser.parse_buffer(data) or []]


@pytest.mark.parametrize("opcode", FTP_REQUESTS)
def test_every_ftp_request_gets_a_nak_unknown_command(opcode: int) -> None:
    obc, gcs = core(), new_mavlink(255, 190)
    for seq in (0, 41, 65535):
        (reply,) = answers(obc, ftp_request(gcs, opcode, seq))
        assert reply.get_type() == "FILE_TRANSFER_PROTOCOL"
        assert (reply.get_srcSystem(), reply.get_srcComponent()) == (1, 1)
        assert (reply.target_system, reply.target_component) == (255, 190)
        payload = bytes(reply.payload)
        assert FTP_HEADER.unpack(payload[:12]) == \
            ((seq + 1) % 65536, 3, FTP_NAK, 1, opcode, 0, 0, 0)
        assert payload[12] == FTP_ERR_UNKNOWN_COMMAND
    assert obc.events == [] and obc.dropped == {}


def test_ftp_replies_and_requests_for_others_are_not_answered() -> None:
    obc, gcs = core(), new_mavlink(255, 190)
    for opcode in (FTP_ACK, FTP_NAK):
        assert answers(obc, ftp_request(gcs, opcode, 5)) == []
    assert answers(obc, ftp_request(gcs, 4, 5, target=2)) == []  # UAV 2's


@pytest.mark.parametrize(("mode", "shown"), SHOWN.items())
def test_pymavlink_names_each_pursuit_mode_as_documented(mode: str, shown: str) -> None:
    """mavutil.mode_string_v10 is what MAVProxy's prompt and `Mode` announcements show."""
    hb = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC,
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes.CUSTOM_MODE[mode], 4, 3)
    assert mavutil.mode_string_v10(hb) == shown
    assert len(set(modes.CUSTOM_MODE.values())) == len(SHOWN) == len(modes.CUSTOM_MODE)


def test_heartbeats_of_the_golden_run_show_the_modes_it_flew() -> None:
    """The golden inputs through a fresh core: every heartbeat to the ground stations, as
    pymavlink names it, follows the pursuit law's mode (init, then pursuit; blind for UAV 3,
    which cannot see the target)."""
    for uav, flown in ((1, "pursuit"), (3, "blind")):
        obc = core(uav)
        parser = new_mavlink(255, 190)
        shown: list[str] = []
        records = journal.read(GOLDEN / "journal" / f"uav-{uav}.journal").records
        for r in records:
            if r.kind != Kind.INPUT:
                continue
            feed = {Channel.SIM: obc.on_sim, Channel.RADIO: obc.on_radio,
                    Channel.GCS: obc.on_gcs}[r.channel]
            for ch, data in feed(r.payload):
                if ch == Channel.GCS:
                    shown += [mavutil.mode_string_v10(m) for m in parser.parse_buffer(data)
                              if m.get_type() == "HEARTBEAT"]
        assert shown[0] == "INITIALISING"
        assert set(shown) == {"INITIALISING", SHOWN[flown]}
        assert shown.index(SHOWN[flown]) == shown.count("INITIALISING")  # then stays
