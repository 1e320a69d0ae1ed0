"""Node library: XBeeStream codec, MAVLink over the radio with fragmentation (pure parts)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from link import frames as F
from link.config import LinkConfig
from link.firmware import address64
from link.network import Network
from link.node import (
    AtResponse,
    MavlinkOverXBee,
    MavlinkPacket,
    ModemStatus,
    RxPacket,
    TxStatus,
    XBeeStream,
    mavlink_packet_length,
)


def test_transmit_builds_the_personalitys_request_and_cycles_frame_ids() -> None:
    s = XBeeStream("802.15.4", 1)
    out = s.transmit(b"TxData", 0x0013A20012345678)
    assert out == F.encode_frame(F.build_tx64(1, 0x0013A20012345678, 0, b"TxData"), 1)
    assert s.last_frame_id == 1
    assert s.transmit(b"x") == F.encode_frame(F.build_tx64(2, F.BROADCAST64, 0, b"x"), 1)
    dm = XBeeStream("digimesh", 2)
    # a DigiMesh broadcast travels one hop (radius 1): no radio repeats it
    assert dm.transmit(b"\x7e") == F.encode_frame(
        F.build_tx_request(1, F.BROADCAST64, b"\x7e", radius=1), 2)
    ids = [s.next_frame_id() for _ in range(300)]
    assert ids[:253] == list(range(3, 256)) and ids[253:256] == [1, 2, 3]  # never 0
    assert s.transmit(b"quiet", want_status=False)[4] == 0  # frame id 0: no status wanted
    with pytest.raises(ValueError, match="NP"):
        s.transmit(b"x" * 101)
    with pytest.raises(ValueError):
        s.at_command("ABC")


def test_feed_decodes_every_frame_a_radio_emits() -> None:
    s = XBeeStream("802.15.4", 1)
    wire = b"".join(F.encode_frame(f, 1) for f in (
        F.build_rx64(0x0013A20012345678, 0x5E, 0x02, b"TxData"),
        F.build_rx16(0x1234, 0x28, 0x00, b"short"),
        F.build_tx_status_802(7, 0x01),
        F.build_at_response(9, b"NP", 0, b"\x00\x64"),
        F.build_modem_status(1),
    ))
    events = s.feed(b"noise" + wire[:10])
    events += s.feed(wire[10:])
    assert events == [
        RxPacket(0x0013A20012345678, None, -94.0, True, b"TxData"),
        RxPacket(None, 0x1234, -40.0, False, b"short"),
        TxStatus(7, 1, None, "802.15.4"),
        AtResponse(9, "NP", 0, b"\x00\x64"),
        ModemStatus(1),
    ]
    assert events[2].description == "no ACK received" and not events[2].ok
    assert events[3].as_int() == 100 and events[3].ok
    assert s.errors == {"garbage": 1}
    dm = XBeeStream("digimesh", 1)
    (rx, st) = dm.feed(F.encode_frame(F.build_rx_packet(address64(2), 0xC1, b"m"), 1)
                       + F.encode_frame(F.build_tx_status(3, 0x25, retries=3, discovery=2), 1))
    assert rx == RxPacket(address64(2), None, None, False, b"m")
    assert st == TxStatus(3, 0x25, 3, "digimesh") and st.description == "route not found"
    dm.feed(F.encode_frame(b"\x42\x00", 1) + F.encode_frame(b"\x90\x00", 1))
    assert dm.errors == {"unknown_frame_type": 1, "malformed_frame": 1}


def mav(sysid: int = 1) -> mavlink2.MAVLink:
    return mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)


def big_packet(m: mavlink2.MAVLink, fill: int = 7) -> bytes:
    # FILE_TRANSFER_PROTOCOL carries 254 payload bytes: a 266-byte MAVLink 2 packet
    return m.file_transfer_protocol_encode(0, 0, 0, [fill] * 251).pack(m)


def small_packet(m: mavlink2.MAVLink, k: int = 0) -> bytes:
    return m.global_position_int_encode(k, 1, 2, 3, 4, 5, 6, 7, 8).pack(m)


@pytest.mark.parametrize(("firmware", "api_mode", "frames"), [
    ("802.15.4", 1, 3), ("digimesh", 2, 4)])
def test_mavlink_larger_than_np_is_fragmented_and_reassembled(firmware: str, api_mode: int,
                                                              frames: int) -> None:
    net = Network(LinkConfig(firmware=firmware, api_mode=api_mode), 3)
    a = MavlinkOverXBee(XBeeStream(firmware, api_mode))
    b = MavlinkOverXBee(XBeeStream(firmware, api_mode))
    packet = big_packet(mav(1))
    assert len(packet) == 266
    wire = a.send(packet) + a.send(small_packet(mav(1), 5), address64(2))
    assert len(a.last_frame_ids) == 1  # the small one
    net.host_write(0, 0.0, wire)
    got = [e for t, i, data in net.run() if i == 1 for e in b.feed(data)]
    msgs = [e for e in got if isinstance(e, MavlinkPacket)]
    assert [m.message.get_type() for m in msgs] == ["FILE_TRANSFER_PROTOCOL", "GLOBAL_POSITION_INT"]
    assert msgs[0].message.get_msgbuf() == packet
    assert msgs[0].broadcast and not msgs[1].broadcast
    assert msgs[0].source64 == address64(1)
    assert net.stats[0].tx_requests == frames + 1
    assert b.errors == {}


def rx(source: int, data: bytes) -> RxPacket:
    return RxPacket(source, None, -50.0, True, data)


def test_a_lost_fragment_costs_only_its_packet() -> None:
    m = mav(3)
    big = big_packet(m)
    after = small_packet(m, 1)
    link = MavlinkOverXBee(XBeeStream())
    step = 100
    fragments = [big[k:k + step] for k in range(0, len(big), step)]
    events = [rx(1, f) for i, f in enumerate(fragments) if i != 1]  # the middle one is lost
    events.append(rx(1, after))
    out = link.feed_events(events)
    assert [e.message.get_type() for e in out] == ["GLOBAL_POSITION_INT"]
    assert out[0].message.time_boot_ms == 1
    assert link.errors.get("mavlink_truncated", 0) + link.errors.get("mavlink_bad_packet", 0) > 0


def test_each_sender_is_its_own_stream() -> None:
    pa, pb = big_packet(mav(1), 1), big_packet(mav(2), 2)
    link = MavlinkOverXBee(XBeeStream())
    events = []
    for k in range(0, 266, 100):  # fragments of the two senders interleaved
        events += [rx(10, pa[k:k + 100]), rx(20, pb[k:k + 100])]
    out = link.feed_events(events)
    assert [(e.source64, e.message.get_srcSystem()) for e in out] == [(10, 1), (20, 2)]
    assert [e.message.get_msgbuf() for e in out] == [pa, pb]


def test_corrupted_bytes_are_rejected_by_the_crc_and_the_stream_resynchronises() -> None:
    m = mav(4)
    good = [small_packet(m, k) for k in range(3)]
    bad = bytearray(good[1])
    bad[15] ^= 0xFF
    link = MavlinkOverXBee(XBeeStream())
    out = link.feed_events([rx(1, good[0] + bytes(bad) + good[2])])
    assert [e.message.time_boot_ms for e in out] == [0, 2]
    assert link.errors["mavlink_bad_packet"] >= 1


def test_non_rx_events_pass_through() -> None:
    link = MavlinkOverXBee(XBeeStream())
    status = F.encode_frame(F.build_tx_status_802(4, 0), 1)
    assert link.feed(status) == [TxStatus(4, 0, None, "802.15.4")]


def test_packet_length_from_header() -> None:
    m = mav()
    p = small_packet(m)
    assert mavlink_packet_length(p[:3]) == len(p)
    assert mavlink_packet_length(p[:2]) is None
    assert mavlink_packet_length(b"\xfe\x09") == 17  # MAVLink 1: 6 header + 9 + 2 CRC
    assert mavlink_packet_length(b"\x00\x01\x02") is None
