"""RF channel model, through the pure network core: range, loss, timing, contention, retries."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from link import frames as F
from link.channel import ACK_WAIT_S, CCA_S, RF_BITRATE_BPS, TURNAROUND_S
from link.config import LinkConfig
from link.firmware import address64
from link.network import Network

BYTE_S = 10 / 115200


def write(net: Network, i: int, frame_data: bytes, t: float | None = None) -> None:
    net.host_write(i, net.now if t is None else t, F.encode_frame(frame_data, net.fw[i].api_mode))


def bcast(net: Network, i: int, payload: bytes, fid: int = 1, t: float | None = None) -> None:
    if net.is_802:
        write(net, i, F.build_tx64(fid, F.BROADCAST64, 0, payload), t)
    else:
        write(net, i, F.build_tx_request(fid, F.BROADCAST64, payload), t)


def unicast(net: Network, i: int, dest_node: int, payload: bytes, fid: int = 1) -> None:
    if net.is_802:
        write(net, i, F.build_tx64(fid, address64(dest_node), 0, payload))
    else:
        write(net, i, F.build_tx_request(fid, address64(dest_node), payload))


def frames_by_radio(out: list[tuple[float, int, bytes]], n: int, mode: int = 1,
                    ) -> list[list[tuple[float, bytes]]]:
    parsers = [F.FrameParser(mode) for _ in range(n)]
    res: list[list[tuple[float, bytes]]] = [[] for _ in range(n)]
    for t, i, data in out:
        res[i].extend((t, f.data) for f in parsers[i].feed(data))
    return res


def rx_payloads(frames: list[tuple[float, bytes]]) -> list[bytes]:
    return [d[11:] for _, d in frames if d[0] == F.RX64]


def statuses(frames: list[tuple[float, bytes]]) -> list[int]:
    return [d[2] for _, d in frames if d[0] == F.TX_STATUS_802] + [
        d[5] for _, d in frames if d[0] == F.TX_STATUS]


def placed(n: int, positions: dict[int, tuple[float, float, float]], **kw: object) -> Network:
    net = Network(LinkConfig(**kw), n)  # type: ignore[arg-type]
    net.set_positions(positions)
    return net


def expected_rssi_dbm(d_m: float) -> float:
    c = LinkConfig()
    return c.tx_power_dbm - (c.reference_loss_db + 10 * c.path_loss_exponent * math.log10(d_m))


def test_range_limit_and_log_distance_rssi() -> None:
    net = placed(4, {1: (0, 0, 0), 2: (300, 400, 0), 3: (0, 0, 1490), 4: (1600, 0, 0)})
    bcast(net, 0, b"ping")
    got = frames_by_radio(net.run(), 4)
    for i, d in ((1, 500.0), (2, 1490.0)):
        (rx,) = [f for _, f in got[i] if f[0] == F.RX64]
        assert rx[1:9] == address64(1).to_bytes(8, "big")
        assert rx[9] == round(-expected_rssi_dbm(d))  # RSSI byte = -dBm
        assert rx[10] & 0x02  # address broadcast
    assert rx_payloads(got[3]) == []
    assert net.stats[0].lost_range == 1 and net.stats[0].delivered == 2
    assert -100 < expected_rssi_dbm(1490) < -99  # the default budget ends near 1.5 km


def test_sensitivity_limits_reception_beyond_the_range_limit() -> None:
    # with a generous range limit the receiver sensitivity decides: -100 dBm at ~1.5 km
    net = placed(3, {2: (1400, 0, 0), 3: (1700, 0, 0)}, range_m=10_000.0)
    assert expected_rssi_dbm(1400) > -100 > expected_rssi_dbm(1700)
    bcast(net, 0, b"ping")
    got = frames_by_radio(net.run(), 3)
    assert len(rx_payloads(got[1])) == 1 and rx_payloads(got[2]) == []


def test_without_positions_every_radio_hears_every_other() -> None:
    net = Network(LinkConfig(), 5)
    bcast(net, 2, b"all")
    got = frames_by_radio(net.run(), 5)
    assert [len(rx_payloads(g)) for g in got] == [1, 1, 0, 1, 1]


def test_delivery_time_is_serial_plus_csma_plus_air_time() -> None:
    payload = bytes(range(32, 92))  # 60 bytes, nothing to escape
    for latency in (0.0, 0.25):
        net = Network(LinkConfig(latency_s=latency), 2)
        t0 = 1.0
        net.advance(t0)
        bcast(net, 0, payload, fid=4, t=t0)
        got = frames_by_radio(net.run(), 2)
        frame_in = 4 + 11 + len(payload)  # delimiter, length, checksum + TX64 header
        air = (len(payload) + 33) * 8 / RF_BITRATE_BPS  # 33 = PHY + MAC/Digi headers + FCS
        # RN=0: no backoff, one CCA, then the RX-to-TX turnaround
        tx_end = t0 + frame_in * BYTE_S + CCA_S + TURNAROUND_S + air
        ((t_rx, rx),) = got[1]
        assert rx[11:] == payload
        assert t_rx == pytest.approx(tx_end + latency + (4 + 11 + len(payload)) * BYTE_S,
                                     abs=1e-9)
        ((t_st, st),) = got[0]
        assert st == bytes((F.TX_STATUS_802, 4, 0))
        assert t_st == pytest.approx(tx_end + 7 * BYTE_S, abs=1e-9)  # status is not delayed


def test_full_frame_air_time_matches_the_802154_budget() -> None:
    # 100-byte payload fills the 127-byte PSDU: 133 bytes with PHY, 4.256 ms at 250 kbps
    net = Network(LinkConfig(), 2)
    assert net.channel.air_time_s(100) == pytest.approx(133 * 8 / 250e3)
    dm = Network(LinkConfig(firmware="digimesh"), 2)
    assert dm.channel.air_time_s(73) == pytest.approx(133 * 8 / 250e3)


def test_loss_rate_converges_to_the_configured_probability() -> None:
    p, n = 0.3, 3000
    net = Network(LinkConfig(loss_probability=p, seed=11), 2)
    out = []
    for k in range(n):
        out += net.run(k * 0.01)
        bcast(net, 0, struct.pack(">I", k), fid=0, t=k * 0.01)  # 10 ms apart: no contention
    got = frames_by_radio(out + net.run(), 2)
    delivered = len(rx_payloads(got[1]))
    sigma = math.sqrt(p * (1 - p) / n)  # binomial standard error, 0.0084
    assert abs((1 - delivered / n) - p) < 4 * sigma
    st = net.stats[0]
    assert st.delivered == delivered and st.lost_loss == n - delivered
    assert st.lost_collision == 0 and st.lost_range == 0


def test_hidden_terminals_collide_at_the_receiver_in_between() -> None:
    # A and B are 2.8 km apart (cannot sense each other); R in the middle hears both
    pos = {1: (-1400.0, 0.0, 0.0), 2: (0.0, 0.0, 0.0), 3: (1400.0, 0.0, 0.0)}
    net = placed(3, pos)
    bcast(net, 0, b"from A" * 5)
    bcast(net, 2, b"from B" * 5)
    got = frames_by_radio(net.run(), 3)
    assert rx_payloads(got[1]) == []
    assert net.stats[0].lost_collision == 1 and net.stats[2].lost_collision == 1
    assert statuses(got[0]) == [0] and statuses(got[2]) == [0]  # broadcast: no ACK, success
    # the same two frames 10 ms apart both arrive
    net2 = placed(3, pos)
    bcast(net2, 0, b"from A" * 5, t=0.0)
    out = net2.run(0.010)
    bcast(net2, 2, b"from B" * 5, t=0.010)
    got2 = frames_by_radio(out + net2.run(), 3)
    assert rx_payloads(got2[1]) == [b"from A" * 5, b"from B" * 5]


def test_carrier_sense_defers_a_transmitter_that_hears_the_channel_busy() -> None:
    net = Network(LinkConfig(), 3)  # all at the origin: everybody senses everybody
    payload = b"p" * 100
    bcast(net, 0, payload, t=0.0)
    # B's frame is complete while A is on air (A starts after ~10 ms of serial time)
    out = net.run(0.0105)
    bcast(net, 1, payload, t=0.0105)
    got = frames_by_radio(out + net.run(), 3)
    at_c = [t for t, d in got[2] if d[0] == F.RX64]
    assert len(at_c) == 2
    assert net.stats[0].lost_collision == net.stats[1].lost_collision == 0
    # B had to wait for A to finish: its frame ends at least one air time after A's
    assert at_c[1] - at_c[0] >= net.channel.air_time_s(100) - 1e-9


def test_synchronised_senders_with_rn_zero_collide() -> None:
    # RN=0 (the XBee default) means no random backoff before the first CCA: two frames that
    # become ready at the same instant both see a clear channel and collide.
    net = Network(LinkConfig(), 3)
    bcast(net, 0, b"a" * 50, t=0.0)
    bcast(net, 1, b"b" * 50, t=0.0)
    got = frames_by_radio(net.run(), 3)
    assert rx_payloads(got[2]) == []
    assert net.stats[0].lost_collision == 2  # lost at B (half duplex) and at C


def test_saturated_channel_delays_and_drops() -> None:
    # 10 radios each hand their radio 4 full frames within the same 10 ms: 40 x 4.3 ms of air
    # time offered at once; radio 11 only listens
    n, per_radio = 10, 4
    net = Network(LinkConfig(seed=3), n + 1)
    rng = np.random.default_rng(1)
    out = []
    for t, i in sorted((float(rng.uniform(0, 0.01)), i) for i in range(n)):
        out += net.run(t)
        for k in range(per_radio):
            bcast(net, i, b"s" * 100, fid=k + 1, t=t)
    got = frames_by_radio(out + net.run(), n + 1)
    offered = n * per_radio
    codes = [c for g in got for c in statuses(g)]
    dropped = sum(st.di_overflow for st in net.stats)
    assert len(codes) == offered - dropped  # every request that fitted gets a status
    # a request that finds the channel busy through all its backoffs fails (status 0x02)
    assert codes.count(2) == sum(st.cca_failures for st in net.stats) > 0
    assert sum(st.lost_collision for st in net.stats) > 0  # near-simultaneous starts collide
    air = net.channel.air_time_s(100)
    on_air = sum(st.rf_frames for st in net.stats)
    rx_times = [t for t, d in got[n] if d[0] == F.RX64]
    assert 3 <= len(rx_times) < on_air  # some got through, not all of what was sent
    # the channel carried one frame at a time, so what got through was spread out in time
    assert all(b - a >= air - 1e-9 for a, b in zip(rx_times, rx_times[1:], strict=False))


@pytest.mark.parametrize("flow_control", [False, True])
def test_requests_that_do_not_fit_the_serial_receive_buffer(flow_control: bool) -> None:
    # unicasts to a radio that is not there take 4 attempts each (~22 ms) while a new 115-byte
    # request arrives every 10 ms: the 202-byte buffer fills up
    net = Network(LinkConfig(flow_control=flow_control), 2)
    for k in range(8):
        write(net, 0, F.build_tx64(k + 1, 0x0013A200DEADBEEF, 0, b"q" * 100))
    got = frames_by_radio(net.run(), 2)
    st = net.stats[0]
    if flow_control:  # CTS holds the host back: nothing lost, all eight answered in order
        assert st.di_overflow == 0 and st.cts_held > 0
        assert [d[1] for _, d in got[0]] == list(range(1, 9))
        assert statuses(got[0]) == [1] * 8
    else:  # without flow control the overflow is lost unanswered
        assert st.di_overflow > 0 and st.cts_held == 0
        assert statuses(got[0]) == [1] * (8 - st.di_overflow)


@pytest.mark.parametrize("flow_control", [False, True])
def test_a_command_behind_frames_cts_holds_back_waits_its_turn(flow_control: bool) -> None:
    # the same eight slow unicasts, then an AT command: with CTS the host's bytes go in in
    # order, so the radio answers it once it took in unicast 8 (status 6 is back, 7 is on
    # air), not when it was written; without CTS it finds room at once, behind the losses
    net = Network(LinkConfig(flow_control=flow_control), 2)
    for k in range(8):
        write(net, 0, F.build_tx64(k + 1, 0x0013A200DEADBEEF, 0, b"q" * 100))
    write(net, 0, F.build_at_command(9, "NI"))
    got = frames_by_radio(net.run(), 2)
    order = [d[1] for _, d in got[0]]  # frame ids, in the order the host got the answers
    if flow_control:
        assert order == [1, 2, 3, 4, 5, 6, 9, 7, 8]
    else:  # answered within a few ms of its last byte (9 frames, 115200 baud)
        written_s = (8 * (100 + 15) + 4 + 4) * 10 / 115200
        (t_reply,) = [t for t, d in got[0] if d[0] == F.AT_RESPONSE]
        assert written_s < t_reply < written_s + 0.005
        assert len(order) == 9 - net.stats[0].di_overflow


def test_unicast_to_an_out_of_range_peer_fails_after_three_retries() -> None:
    net = placed(2, {2: (5000.0, 0.0, 0.0)})
    unicast(net, 0, 2, b"hello?", fid=9)
    got = frames_by_radio(net.run(), 2)
    assert [d for _, d in got[0]] == [bytes((F.TX_STATUS_802, 9, 0x01))]  # no ACK received
    st = net.stats[0]
    assert st.rf_frames == 4 and st.retries == 3 and st.no_ack == 1
    assert net.fw[0].ea == 1  # EA counts ACK failures
    # each attempt waited macAckWaitDuration for the ACK before the next CSMA
    ((t_st, _),) = got[0]
    minimum = 4 * (net.channel.air_time_s(6) + ACK_WAIT_S + CCA_S + TURNAROUND_S)
    assert t_st >= minimum


def test_digimesh_unicast_failure_reports_route_not_found_with_retries() -> None:
    net = placed(2, {2: (5000.0, 0.0, 0.0)}, firmware="digimesh")
    unicast(net, 0, 2, b"hello?", fid=9)
    got = frames_by_radio(net.run(), 2)
    ((_, st),) = got[0]
    assert st == F.build_tx_status(9, 0x25, retries=3, discovery=0x02)


def test_unicast_in_range_is_acknowledged_once() -> None:
    net = Network(LinkConfig(), 3)
    unicast(net, 0, 3, b"just you", fid=2)
    got = frames_by_radio(net.run(), 3)
    assert statuses(got[0]) == [0]
    assert rx_payloads(got[2]) == [b"just you"] and rx_payloads(got[1]) == []
    assert net.stats[2].rf_acks == 1 and net.stats[0].retries == 0


def test_broadcast_gets_no_ack_even_when_nobody_hears_it() -> None:
    net = placed(3, {2: (4000.0, 0, 0), 3: (0, 4000.0, 0)})
    bcast(net, 0, b"anyone?", fid=3)
    got = frames_by_radio(net.run(), 3)
    assert statuses(got[0]) == [0]
    assert sum(st.rf_acks for st in net.stats) == 0
    assert net.stats[0].rf_frames == 1 and net.stats[0].lost_range == 2


def test_digimesh_broadcast_is_sent_mt_plus_one_times_and_delivered_once() -> None:
    net = Network(LinkConfig(firmware="digimesh"), 2)
    bcast(net, 0, b"mesh", fid=1)
    got = frames_by_radio(net.run(), 2)
    assert net.stats[0].rf_frames == 4  # MT=3
    rx = [d for _, d in got[1] if d[0] == F.RX_PACKET]
    assert rx == [F.build_rx_packet(address64(1), 0xC2, b"mesh")]


def test_lost_acks_mean_retries_but_no_duplicate_delivery() -> None:
    net = Network(LinkConfig(loss_probability=0.4, seed=5), 2)
    n = 300
    out = []
    for k in range(n):
        out += net.run(k * 0.05)
        unicast(net, 0, 2, struct.pack(">I", k), fid=k % 255 + 1)
    got = frames_by_radio(out + net.run(), 2)
    received = [struct.unpack(">I", p)[0] for p in rx_payloads(got[1])]
    assert received == sorted(set(received))  # in order, each at most once
    assert net.stats[1].duplicates > 0  # a lost ACK made the sender repeat a delivered frame
    codes = statuses(got[0])
    assert len(codes) == n
    # with per-attempt success (1-p)^2 (frame and ACK), four attempts fail with
    # (1 - 0.36)^4 = 17 %; an ACK can be lost after a delivery, so at least the successes arrive
    assert len(received) >= codes.count(0)
    assert abs(codes.count(1) / n - (1 - 0.36) ** 4) < 4 * math.sqrt(0.17 * 0.83 / n)


def test_channel_and_pan_isolate_networks() -> None:
    net = Network(LinkConfig(), 3)
    net.fw[1].values["CH"] = 0x0D
    net.fw[2].values["ID"] = 0x1111
    net._sync_node(1)
    net._sync_node(2)
    bcast(net, 0, b"pan 3332 ch 0c")
    got = frames_by_radio(net.run(), 3)
    assert rx_payloads(got[1]) == [] and rx_payloads(got[2]) == []
    # 802.15.4 option 0x04 sends across PANs (not across channels)
    write(net, 0, F.build_tx64(1, F.BROADCAST64, 0x04, b"all pans"))
    got = frames_by_radio(net.run(), 3)
    assert rx_payloads(got[1]) == [] and rx_payloads(got[2]) == [b"all pans"]
    (rx,) = [d for _, d in got[2] if d[0] == F.RX64]
    assert rx[10] == 0x06  # address broadcast + PAN broadcast


def scenario(seed: int, **kw: object) -> list[tuple[float, int, bytes]]:
    net = Network(LinkConfig(seed=seed, loss_probability=0.2, jitter_s=0.01,
                             csma_min_be=3, **kw), 6)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    out = []
    for k in range(200):
        t = k * 0.004
        out += net.run(t)
        bcast(net, int(rng.integers(6)), bytes(rng.integers(0, 256, 40, dtype=np.uint8)),
              fid=k % 255 + 1, t=t)
    return out + net.run()


def test_same_seed_same_run_other_seed_other_run() -> None:
    a, b, c = scenario(1), scenario(1), scenario(2)
    assert a == b
    assert a != c


def test_jitter_keeps_each_radios_receptions_in_order() -> None:
    net = Network(LinkConfig(jitter_s=0.05, seed=2), 2)
    out = []
    for k in range(200):
        out += net.run(k * 0.01)
        bcast(net, 0, struct.pack(">I", k), fid=0, t=k * 0.01)
    got = frames_by_radio(out + net.run(), 2)
    seq = [struct.unpack(">I", p)[0] for p in rx_payloads(got[1])]
    assert seq == list(range(200))
    base = 0.01 * np.arange(200)
    delays = np.array([t for t, d in got[1]]) - base
    assert delays.min() > 0.001 and delays.max() < 0.05 + 0.01 + 0.005
    assert delays.std() > 0.005  # the jitter is really there


def test_latency_spikes_hold_deliveries_then_release_them_in_order() -> None:
    period = 0.2
    net = Network(LinkConfig(spike_rate_hz=0.2, spike_duration_s=2.0, seed=4,
                             serial_buffer_bytes=4096), 2)
    n = 600  # two minutes at 5 Hz
    out = []
    for k in range(n):
        out += net.run(k * period)
        bcast(net, 0, struct.pack(">I", k), fid=0, t=k * period)
    got = frames_by_radio(out + net.run(), 2)
    seq = [struct.unpack(">I", p)[0] for p in rx_payloads(got[1])]
    assert seq == list(range(n))  # nothing lost, nothing reordered
    delays = np.array([t for t, _ in got[1]]) - period * np.arange(n)
    base = delays.min()
    assert base < 0.01
    held = delays > base + 0.05
    assert held.sum() > 10  # spikes happened
    assert delays.max() <= 2.0 + 0.01  # a frame waits at most one spike
    # the fraction of time spent in spikes is near rate*D/(1+rate*D) = 0.29 (Poisson, 2 min)
    assert 0.1 < held.mean() < 0.5


def test_slow_serial_port_drops_what_does_not_fit_in_the_transmit_buffer() -> None:
    net = Network(LinkConfig(baud=9600, csma_min_be=3, seed=1), 8)
    for i in range(1, 8):
        bcast(net, i, b"z" * 100, fid=0)
    net.run()
    # 7 frames of 115 bytes at 960 bytes/s: radio 1's 202-byte buffer overflows
    assert net.stats[0].rx_frames < 7
    assert sum(st.lost_rx_buffer for st in net.stats[1:]) >= 7 - net.stats[0].rx_frames - sum(
        st.lost_collision for st in net.stats[1:])
    assert sum(st.lost_rx_buffer for st in net.stats) > 0


def test_moves_take_effect_within_the_geometry_period() -> None:
    from link.channel import GEOMETRY_PERIOD_S

    net = Network(LinkConfig(), 2)
    out = net.run(1.0)
    bcast(net, 0, b"near")
    out += net.run(1.01)
    net.set_positions({2: (5000.0, 0.0, 0.0)})
    bcast(net, 0, b"just moved")  # geometry last evaluated < 20 ms ago: still heard
    out += net.run(1.01 + GEOMETRY_PERIOD_S)
    bcast(net, 0, b"gone")
    got = frames_by_radio(out + net.run(), 2)
    assert rx_payloads(got[1]) == [b"near", b"just moved"]
    assert net.stats[0].lost_range == 1


def test_a_broadcasts_collisions_at_every_receiver_follow_the_per_receiver_rule() -> None:
    # 40 radios scattered over 3 km (some out of each other's range: hidden terminals), all
    # broadcasting at once, with a loss draw: each transmission's receivers judged in one go
    # must be the ones the rule for one receiver gives (an overlap spoils reception at a radio
    # it reaches, and at its own sender, which cannot listen while it talks).
    rng = np.random.default_rng(7)
    n = 40
    pos = {i + 1: (float(x), float(y), 0.0)
           for i, (x, y) in enumerate(rng.uniform(-1500.0, 1500.0, size=(n, 2)))}
    net = placed(n, pos, loss_probability=0.1)
    ch = net.channel
    judged = []
    tx_end = ch._tx_end

    def checked(tx):  # noqa: ANN001, ANN202 - wraps a private method of the core
        if not tx.is_ack and tx.req.dest is None:
            collided = ch._collided(tx)
            for r in range(n):
                rule = bool(tx.overlaps) and any(o.src == r or ch._row(o.src).reach[r]
                                                 for o in tx.overlaps)
                assert (collided is not None and collided[r]) == rule
            judged.append(len(tx.overlaps))
        tx_end(tx)

    ch._tx_end = checked
    for i in range(n):  # 1.5 ms apart, 3 ms on air each: some overlap, some clear
        bcast(net, i, b"x" * 60, t=0.0015 * i)
    net.run()
    assert len(judged) == n and any(judged)
    # all three outcomes happened: collisions, loss draws and receptions
    assert sum(s.lost_collision for s in net.stats) > 0
    assert sum(s.lost_loss for s in net.stats) > 0 and sum(s.delivered for s in net.stats) > 0
