"""MavlinkOverXBee's `ignore`: skipped packets are CRC-checked, counted and not decoded."""

from pymavlink.dialects.v20 import common as mavlink

from link import frames as F
from link.node import MavlinkOverXBee, MavlinkPacket, XBeeStream

GPI = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT


def _broadcast(sysid: int) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return mavlink.MAVLink_global_position_int_message(
        1000, 10, 20, 30, 40, 1, 2, 3, 0).pack(mav)


def _rx_frames(packets: list[tuple[int, bytes]]) -> bytes:
    return b"".join(F.encode_frame(F.build_rx64(0x0013A20040000000 + s, 0x30, 0x02, p), 1)
                    for s, p in packets)


def _receiver() -> MavlinkOverXBee:
    return MavlinkOverXBee(XBeeStream("802.15.4", 1),
                           ignore=lambda sysid, msgid: msgid == GPI and sysid != 3)


def test_only_the_wanted_sender_is_decoded_and_the_rest_counted():
    rx = _receiver()
    events = rx.feed(_rx_frames([(2, _broadcast(2)), (3, _broadcast(3)), (4, _broadcast(4))]))
    got = [e.message.get_srcSystem() for e in events if isinstance(e, MavlinkPacket)]
    assert got == [3] and rx.ignored == 2 and rx.errors == {}


def test_a_corrupt_ignored_packet_is_still_a_bad_packet():
    rx = _receiver()
    bad = bytearray(_broadcast(2))
    bad[12] ^= 0xFF  # a payload byte: the CRC no longer matches
    rx.feed(_rx_frames([(2, bytes(bad))]))
    assert rx.ignored == 0 and rx.errors.get("mavlink_bad_packet", 0) >= 1


def test_an_obc_decodes_its_neighbour_and_ground_stations_only():
    """On the radio an OBC hears every UAV's broadcast (GLOBAL_POSITION_INT + HEARTBEAT): it
    decodes its neighbour's position and a ground station's heartbeat (where the GCS listens),
    and only checks the rest (docs/performance.md: a UAV among N hears N - 1 of them)."""
    from pathlib import Path

    from obc import journal
    from obc.config import ObcConfig
    from obc.core import ObcCore
    from obc.laws.base import LawContext
    from swarm.rig import golden

    j = journal.read(Path(__file__).resolve().parent / "golden" / golden.GOLDEN_NAME
                     / "journal" / "uav-1.journal")
    obc = ObcCore(ObcConfig.from_dict(j.header["config"]))
    (neighbour,) = obc.law.listens_to(LawContext(obc.config.sysid, obc.config.n_uavs), obc.params)
    assert neighbour == obc.config.sysid % obc.config.n_uavs + 1  # the paper's i + 1

    def heartbeat(sysid: int, kind: int) -> bytes:
        mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        return mavlink.MAVLink_heartbeat_message(kind, 0, 0, 0, 0, 3).pack(mav)

    uav = mavlink.MAV_TYPE_FIXED_WING
    others = [s for s in range(2, 8) if s != neighbour]
    obc.on_radio(_rx_frames([(s, _broadcast(s) + heartbeat(s, uav)) for s in others]
                            + [(neighbour, _broadcast(neighbour) + heartbeat(neighbour, uav))]))
    assert obc.radio.ignored == 2 * len(others) + 1  # all but the neighbour's position
    assert obc.radio.errors == {}
    assert [b.sysid for b in obc.neighbours.all()] == [neighbour]
    obc.on_radio(_rx_frames([(0xFF, heartbeat(255, mavlink.MAV_TYPE_GCS))]))
    assert obc.radio.ignored == 2 * len(others) + 1
    assert obc._gcs_radio_addr == 0x0013A20040000000 + 0xFF
