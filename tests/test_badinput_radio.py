"""Random and mutated XBee API frames written to a radio's serial port during a lockstep run
(about 10 s).

The fuzzer writes into the ground station's radio (the one radio no process uses in a plain
run): garbage bytes, frames with a wrong checksum, frames of unknown types, truncated transmit
requests, AT queries, and valid broadcasts that carry garbage or a corrupted MAVLink packet
(the emulated network delivers those to every UAV, as a real one would). The radio network
counts what it rejected (link-stats.json), the OBCs count what they could not use (their
drop counters), the UAVs' own broadcasts keep arriving, and the journals replay identically.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import random
import time
from collections import Counter
from pathlib import Path

from gcs_rig import Rig, param_events
from sitl_util import scenario_copy

from link import frames as xbee
from link.node import MavlinkOverXBee, MavlinkPacket, XBeeStream
from obc import journal
from obc.journal import Channel, Kind
from swarm.rig import golden
from swarm.runs import replay

GOLDEN = Path(__file__).resolve().parent / "golden" / golden.GOLDEN_NAME
# truth.csv, which sim_time() reads, is flushed every 0.2 s of wall time: at 60x real time the
# sim time read lags by up to 12 s, so the run goes on well past the fuzz's last round
DURATION_S = 45.0
FUZZ_FROM_S, FUZZ_UNTIL_S = 3.0, 18.0
MAX_ROUNDS = 300


@functools.cache
def position_packet() -> bytes:
    """A GLOBAL_POSITION_INT packet the golden UAV 1 broadcast."""
    for r in journal.read(GOLDEN / "journal" / "uav-1.journal").records:
        if r.kind == Kind.OUTPUT and r.channel == Channel.RADIO:
            data = xbee.FrameParser(1).feed(r.payload)[0].data[11:]  # after the TX64 header
            if data[7] == 33:  # GLOBAL_POSITION_INT first
                return bytes(data[:12 + data[1]])
    raise AssertionError("no broadcast in the golden journal")


def corrupt_position_packet(rng: random.Random) -> bytes:
    """That packet with one payload bit flipped (its CRC fails)."""
    packet = bytearray(position_packet())
    packet[10 + rng.randrange(packet[1])] ^= 1 << rng.randrange(8)
    return bytes(packet)


class RadioFuzzer:
    def __init__(self, path: str) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        self.rng = random.Random(1549)
        self.written: Counter[str] = Counter()

    def write(self, kind: str, data: bytes) -> None:
        with contextlib.suppress(BlockingIOError):
            if os.write(self.fd, data) == len(data):
                self.written[kind] += 1

    def round(self, k: int) -> None:
        rng = self.rng
        self.write("garbage", rng.randbytes(rng.randrange(1, 60)))
        # The valid broadcasts go on air, and take air time the UAVs' own broadcasts then
        # lose to collisions: one in four rounds keeps that a few per cent of the channel.
        if k % 4 == 0:
            self.write("broadcast", xbee.encode_frame(xbee.build_tx64(
                0, xbee.BROADCAST64, 0, rng.randbytes(rng.randrange(1, 90)))))
        elif k % 4 == 2:
            self.write("broadcast", xbee.encode_frame(xbee.build_tx64(
                0, xbee.BROADCAST64, 0, corrupt_position_packet(rng))))
        bad = bytearray(xbee.encode_frame(xbee.build_tx64(0, xbee.BROADCAST64, 0, b"xyz")))
        bad[-1] ^= 0x5A
        self.write("checksum", bytes(bad))
        self.write("unknown-type", xbee.encode_frame(bytes([0x42]) + rng.randbytes(8)))
        self.write("malformed", xbee.encode_frame(bytes([xbee.TX64, 1, 2, 3])))
        self.write("at", xbee.encode_frame(xbee.build_at_command(rng.randrange(1, 256), "NP")))
        with contextlib.suppress(BlockingIOError):
            os.read(self.fd, 65536)  # whatever the radio answers

    def close(self) -> None:
        os.close(self.fd)


def positions_heard(path: Path, api_mode: int, t0_s: float, t1_s: float) -> Counter[int]:
    """GLOBAL_POSITION_INT messages a UAV's journal shows it received in [t0, t1), by sender."""
    radio = MavlinkOverXBee(XBeeStream(api_mode=api_mode))
    heard: Counter[int] = Counter()
    for r in journal.read(path).records:
        if r.kind == Kind.INPUT and r.channel == Channel.RADIO:
            for ev in radio.feed(r.payload):
                if isinstance(ev, MavlinkPacket) and ev.message.get_type() == \
                        "GLOBAL_POSITION_INT" and t0_s <= r.time_us * 1e-6 < t1_s:
                    heard[ev.message.get_srcSystem()] += 1
    return heard


def test_fuzzed_radio_frames_are_counted_and_the_others_keep_delivering(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig6-three", duration=DURATION_S)
    rig = Rig(scn, tmp_path / "run", "--lockstep")
    fuzzer = None
    try:
        ends = rig.wait_started()
        fuzzer = RadioFuzzer(ends["ground_station_radio"])
        rig.wait_sim_time(FUZZ_FROM_S)
        rounds = 0
        while rig.sim_time() < FUZZ_UNTIL_S and rounds < MAX_ROUNDS:
            fuzzer.round(rounds)
            rounds += 1
            time.sleep(0.005)
        fuzz_end_s = rig.sim_time()
    finally:
        if fuzzer is not None:
            fuzzer.close()
        assert rig.stop(interrupt=False) == 0, rig.output
    run = rig.out
    assert rounds > 20 and fuzz_end_s < DURATION_S - 3.0
    result = json.loads((run / "sim-result.json").read_text())
    assert result["done"] and result["counters"]["timeouts"] == 0
    stats = json.loads((run / "link-stats.json").read_text())
    ground = stats["radios"]["4"]
    bad = ground["bad_frames"]
    written = fuzzer.written
    assert bad.get("checksum", 0) >= 0.8 * written["checksum"]
    assert bad.get("garbage", 0) > 0 and bad.get("malformed_frame", 0) >= 0.8 * \
        written["malformed"]
    assert bad.get("unsupported_frame_type", 0) >= 0.8 * written["unknown-type"]
    assert ground["at_commands"] >= 0.8 * written["at"]
    assert ground["tx_requests"] >= 0.8 * written["broadcast"]
    for uav in ("1", "2", "3"):
        assert stats["radios"][uav]["bad_frames"] == {}  # nothing of the fuzz is theirs
    window = (FUZZ_FROM_S + 1.0, fuzz_end_s - 1.0)
    expected = 2.0 * (window[1] - window[0])  # RAD_BCAST_HZ 2 from each neighbour
    for uav in (1, 2, 3):
        path = run / "journal" / f"uav-{uav}.journal"
        heard = positions_heard(path, 1, *window)
        for other in {1, 2, 3} - {uav}:
            assert heard[other] >= 0.8 * expected, (uav, other, heard, expected)
        (exit_event,) = [e for e in param_events(path) if e["event"] == "exit"]
        radio_drops = {k: v for k, v in exit_event["dropped"].items() if k.startswith("radio-")}
        assert radio_drops.get("radio-mavlink_garbage_bytes", 0) > 0, radio_drops
        assert radio_drops.get("radio-mavlink_bad_packet", 0) > 0, radio_drops
    results = replay.replay_run(run)
    assert [r.status for r in results] == [replay.IDENTICAL] * 3, [r.line() for r in results]
