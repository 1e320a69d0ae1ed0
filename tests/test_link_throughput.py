"""Radio timing against Digi's published figures and the model's own budget (issue 16 item 2).

Sources of the golden figures:

* XBee/XBee-PRO DigiMesh 2.4 user guide (Digi 90000991), "DigiMesh throughput": 1 hop,
  encryption disabled, 27.0 kb/s, measured streaming 100 000 bytes at 115200 baud.
* Digi knowledge base article 2176 (XBee 802.15.4, firmware 1061): about 80 kb/s without
  encryption, at 115200 baud.
* 90000991, "Transmission timeouts": BroadcastTxTime = NN * NH * (MT + 1) * 18 ms.

Other packet sizes have no published figure; there the time per packet is checked against a
budget computed here from the documented parts (serial time at 10 bits per byte, 250 kb/s air
time with each firmware's overhead, the 802.15.4 MAC's timings, the mesh firmware's network
ACK and processing), so that the model holds at more than the one calibrated point.
"""

from __future__ import annotations

import pytest

from link import frames as F
from link.config import LinkConfig
from link.firmware import DIGIMESH_PROCESSING_S, address64
from link.network import Network

BAUD = 115200
SERIAL_S = 10 / BAUD  # per byte: start, 8 data, stop
AIR_S = 8 / 250_000  # per byte on air
SYMBOL = 16e-6
CSMA_S = 8 * SYMBOL + 12 * SYMBOL  # CCA + RX-to-TX turnaround (RN = 0: no back-off)
MAC_ACK_S = 12 * SYMBOL + 11 * AIR_S  # turnaround + the 11-byte acknowledgement
OVERHEAD = {"802.15.4": 33, "digimesh": 60}  # bytes on air besides the payload
API_HEADER = {"802.15.4": 11 + 4, "digimesh": 14 + 4}  # TX frame fields + delimiter/len/sum


def _frame(firmware: str, fid: int, dest: int, payload: bytes, radius: int = 0) -> bytes:
    if firmware == "802.15.4":
        return F.encode_frame(F.build_tx64(fid, dest, 0, payload), 1)
    return F.encode_frame(F.build_tx_request(fid, dest, payload, radius=radius), 1)


def _stream(firmware: str, size: int, total: int, *, broadcast: bool = False, window: int = 3,
            radius: int = 0, nodes: int = 2, seed: int = 0) -> tuple[int, float, Network]:
    """Stream `total` bytes as `size`-byte packets from radio 1, at most `window` requests
    outstanding (a host honouring CTS); (bytes delivered to radio 2, time of the last, net).
    `net.delivered_at` lists when each packet reached radio 2's host."""
    positions = tuple((k + 1, (50.0 * k, 0.0, 0.0)) for k in range(nodes))
    net = Network(LinkConfig(firmware=firmware, seed=seed, positions_m=positions), nodes)
    dest = F.BROADCAST64 if broadcast else address64(2)
    parsers = [F.FrameParser(1) for _ in range(nodes)]
    count = -(-total // size)
    sent = statuses = got = 0
    t = t_last = 0.0
    times: list[float] = []
    while statuses < count:
        while sent < count and sent - statuses < window:
            net.host_write(0, t, _frame(firmware, sent % 255 + 1, dest, b"x" * size, radius))
            sent += 1
        nt = net.next_time()
        assert nt is not None, "the network went idle before every status came back"
        t = nt
        for i, data in net.advance(t):
            for fr in parsers[i].feed(data):
                if i == 0 and fr.data[0] in (F.TX_STATUS_802, F.TX_STATUS):
                    statuses += 1
                elif i == 1:
                    got += size
                    t_last = t
                    times.append(t)
    for t, i, data in net.run():  # what is still on its way to radio 2's host
        if i == 1:
            for _ in parsers[i].feed(data):
                got += size
                t_last = t
                times.append(t)
    net.delivered_at = times  # type: ignore[attr-defined]
    return got, t_last, net


def _interval_s(net: Network) -> float:
    """Steady-state time between two deliveries (the first packet's own latency left out)."""
    times = net.delivered_at  # type: ignore[attr-defined]
    return (times[-1] - times[0]) / (len(times) - 1)


@pytest.mark.parametrize("firmware, size, published_kbps, tol", [
    ("digimesh", 73, 27.0, 0.02),  # 90000991 "DigiMesh throughput", 1 hop
    ("802.15.4", 100, 80.0, 0.03),  # Digi KB 2176, "about 80 kb/s"
])
def test_streaming_throughput_matches_digis_measurement(firmware, size, published_kbps, tol):
    got, t, _ = _stream(firmware, size, 100_000)
    kbps = got * 8 / t / 1000
    print(f"{firmware}: {got} bytes in {t:.2f} s = {kbps:.2f} kb/s (Digi: {published_kbps})")
    assert got >= 100_000
    assert kbps == pytest.approx(published_kbps, rel=tol)


def _budget_s(firmware: str, size: int) -> float:
    """Time per packet of a stream: the slower of the serial port and the radio."""
    serial = (API_HEADER[firmware] + size) * SERIAL_S
    data = CSMA_S + (size + OVERHEAD[firmware]) * AIR_S + MAC_ACK_S
    if firmware == "802.15.4":
        return max(serial, data)
    network_ack = CSMA_S + (4 + OVERHEAD[firmware]) * AIR_S + MAC_ACK_S
    return max(serial, 2 * DIGIMESH_PROCESSING_S + data + network_ack)


@pytest.mark.parametrize("firmware", ["802.15.4", "digimesh"])
@pytest.mark.parametrize("size", [10, 20, 40, 73])
def test_time_per_packet_follows_the_budget_at_every_size(firmware, size):
    got, t, net = _stream(firmware, size, 40 * size)
    per_packet = _interval_s(net)
    expected = _budget_s(firmware, size)
    print(f"{firmware} {size} B: {per_packet * 1e3:.3f} ms per packet, budget "
          f"{expected * 1e3:.3f} ms")
    # the first packet also pays its own serial time before anything overlaps
    assert per_packet == pytest.approx(expected, rel=0.03)
    if firmware == "digimesh":
        # every data packet is answered by a network ACK frame from the destination
        assert net.stats[1].rf_frames == got // size
        # the mesh firmware, not the serial line, sets the pace
        assert per_packet > 2 * (API_HEADER[firmware] + size) * SERIAL_S


def test_digimesh_broadcast_sends_mt_plus_one_copies_within_digis_bound():
    n = 40
    got, t, net = _stream("digimesh", 73, 73 * n, broadcast=True, window=1, radius=1)
    nn, mt = 3, 3  # defaults
    bound = nn * 1 * (mt + 1) * 18e-3  # one hop
    per = t / n
    serial = (API_HEADER["digimesh"] + 73) * SERIAL_S
    air = (73 + OVERHEAD["digimesh"]) * AIR_S
    # copy c goes in a random one of the NN slots of its own NN-slot window: the last copy
    # starts on average MT*NN*18 ms + 18 ms after processing
    mean = serial + DIGIMESH_PROCESSING_S + (mt * nn + 1) * 18e-3 + CSMA_S + air
    print(f"digimesh broadcast: {per * 1e3:.1f} ms each (mean budget {mean * 1e3:.1f}, "
          f"Digi's bound {bound * 1e3:.0f} ms + serial and processing)")
    assert got == 73 * n
    assert net.stats[0].rf_frames == (mt + 1) * n
    assert per < bound + serial + DIGIMESH_PROCESSING_S
    assert per == pytest.approx(mean, rel=0.08)


def test_802_broadcast_is_one_copy_at_serial_speed():
    n = 40
    got, t, net = _stream("802.15.4", 100, 100 * n, broadcast=True, window=2)
    per = _interval_s(net)
    assert net.stats[0].rf_frames == n
    assert per == pytest.approx((API_HEADER["802.15.4"] + 100) * SERIAL_S, rel=0.03)


@pytest.mark.parametrize("radius, reaches_third", [(0, True), (1, False)])
def test_digimesh_broadcast_is_relayed_while_hops_remain(radius, reaches_third):
    # radios 1 - 2 - 3 on a line 1 km apart: 1 and 3 (2 km) cannot hear each other
    positions = ((1, (0.0, 0.0, 0.0)), (2, (1000.0, 0.0, 0.0)), (3, (2000.0, 0.0, 0.0)))
    net = Network(LinkConfig(firmware="digimesh", positions_m=positions), 3)
    net.host_write(0, 0.0, _frame("digimesh", 0, F.BROADCAST64, b"relay me", radius))
    parsers = [F.FrameParser(1) for _ in range(3)]
    heard: dict[int, list[bytes]] = {0: [], 1: [], 2: []}
    for _, i, data in net.run():
        heard[i] += [fr.data for fr in parsers[i].feed(data)]
    assert len(heard[1]) == 1  # radio 2 hears it once, whatever the copies and relays
    assert len(heard[0]) == 0  # the source never gets its own broadcast back
    if reaches_third:
        (rx,) = heard[2]
        assert rx[0] == F.RX_PACKET and int.from_bytes(rx[1:9], "big") == address64(1)
        assert rx.endswith(b"relay me")
        assert net.stats[1].rf_frames == 4  # radio 2 relayed MT + 1 copies
    else:
        assert heard[2] == []
        assert net.stats[1].rf_frames == 0
