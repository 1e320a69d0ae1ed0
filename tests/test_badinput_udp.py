"""Random and mutated MAVLink datagrams sent to the sim's UDP port and to every OBC's HIL and
ground-station ports during a lockstep run (about 25 s: a clean run and a fuzzed one).

None of the datagrams is one the stack should act on (each is garbage, corrupt, cut short, or a
valid message of a kind or sender nobody accepts there), so the fuzzed run must be the clean
run: the same ground truth to the byte, every datagram counted where it arrived (the sim's
``bad_datagrams``; the OBC cores' drop counters, in each journal's exit record), and the OBC
journals, fuzz included, replaying identically.
"""

from __future__ import annotations

import json
import random
import socket
import time
from collections import Counter
from pathlib import Path

import yaml
from gcs_rig import Client, Rig, param_events
from sitl_util import assert_no_process_left, scenario_copy, swarm

from obc import journal
from obc.journal import Channel, Kind
from swarm.rig import golden
from swarm.runs import replay
from wire import fastmav, hil
from wire.hil import mavlink

GOLDEN = Path(__file__).resolve().parent / "golden" / golden.GOLDEN_NAME
DURATION_S = 60.0  # the rig keeps flying well after the fuzz, for the ground station check
FRAMES = 3000
FUZZ_FROM_S, FUZZ_UNTIL_S = 2.0, 20.0
MAX_ROUNDS = 400


def samples() -> dict[int, bytes]:
    """One real packet of each message the rig exchanges, by message id."""
    j = journal.read(GOLDEN / "journal" / "uav-1.journal")
    found: dict[int, bytes] = {}
    for r in j.records[:400]:
        if r.channel == Channel.SIM:
            for p in fastmav.packets(r.payload):
                found.setdefault(fastmav.message_id(p), bytes(p))
    return found


def flip_payload_bit(rng: random.Random, packet: bytes) -> bytes:
    b = bytearray(packet)
    b[10 + rng.randrange(b[1])] ^= 1 << rng.randrange(8)
    return bytes(b)


def garbage(rng: random.Random) -> bytes:
    data = bytearray(rng.randbytes(rng.randrange(1, 300)))
    if data[0] == hil.MAVLINK2_MAGIC:
        data[0] = 0
    return bytes(data)


def with_sysid(packet_msg: object, sysid: int) -> bytes:
    return fastmav.pack(packet_msg, hil.new_mavlink(sysid, hil.OBC_COMPID))


class Fuzzer:
    """The datagrams, by target and kind, and how many of each were sent."""

    def __init__(self, ends: dict, scn_ports: dict) -> None:
        self.rng = random.Random(2015)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sim = ("127.0.0.1", scn_ports["sim"])
        self.hil = [("127.0.0.1", scn_ports["obc_hil_base"] + u) for u in (1, 2, 3)]
        self.gcs = [tuple((u["gcs_udp"].split(":")[0], int(u["gcs_udp"].split(":")[1])))
                    for u in ends["uavs"]]
        self.sent: Counter[str] = Counter()
        s = samples()
        self.sensor, self.gps = s[fastmav.HIL_SENSOR.msgid], s[113]
        actuators = [r.payload for r in journal.read(GOLDEN / "journal" / "uav-1.journal")
                     .records[:10] if r.kind == Kind.OUTPUT and r.channel == Channel.SIM]
        self.actuator = actuators[0]
        self.heartbeat = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)

    def send(self, where: tuple[str, int], kind: str, data: bytes) -> None:
        self.sock.sendto(data, where)
        self.sent[kind] += 1

    def round(self) -> None:
        rng = self.rng
        # to the sim: nothing it may apply (no valid actuator answer from a UAV of the run)
        self.send(self.sim, "sim", garbage(rng))
        self.send(self.sim, "sim", flip_payload_bit(rng, self.actuator))
        self.send(self.sim, "sim", self.actuator[:rng.randrange(1, len(self.actuator))])
        self.send(self.sim, "sim", with_sysid(self.heartbeat, 1))
        self.send(self.sim, "sim", with_sysid(mavlink.MAVLink_hil_actuator_controls_message(
            1, [0.5] * 16, 1, 1), 200))  # from a system that is not a UAV of the run
        for uav, where in enumerate(self.hil, start=1):
            self.send(where, f"hil{uav}-garbage", garbage(rng))
            self.send(where, f"hil{uav}-garbage", self.gps[:rng.randrange(12, len(self.gps))])
            self.send(where, f"hil{uav}-bad", flip_payload_bit(rng, self.sensor))
            self.send(where, f"hil{uav}-bad", flip_payload_bit(rng, self.gps))
            self.send(where, f"hil{uav}-heartbeat", fastmav.pack(
                self.heartbeat, hil.new_mavlink(hil.SIM_SYSID, hil.SIM_COMPID)))
        for where in self.gcs:
            self.send(where, "gcs", rng.randbytes(rng.randrange(1, 280)))
            request = fastmav.pack(mavlink.MAVLink_param_set_message(
                0, 0, b"PUR_RHO", 0.1, 9), hil.new_mavlink(255, 190))
            self.send(where, "gcs", flip_payload_bit(rng, request))

    def close(self) -> None:
        self.sock.close()


def test_bad_datagrams_are_counted_and_change_nothing(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig6-three", duration=DURATION_S)
    ports = yaml.safe_load(scn.read_text())["ports"]
    clean = tmp_path / "clean"
    proc = swarm("run", str(scn), "--lockstep", "--out", str(clean), "--quiet", "--no-plots",
                 timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert_no_process_left(clean)

    rig = Rig(scn, tmp_path / "fuzzed", "--lockstep")
    fuzzer = None
    try:
        ends = rig.wait_started()
        fuzzer = Fuzzer(ends, ports)
        rig.wait_sim_time(FUZZ_FROM_S)
        rounds = 0
        while rig.sim_time() < FUZZ_UNTIL_S and rounds < MAX_ROUNDS:
            fuzzer.round()
            rounds += 1
            time.sleep(0.005)
        assert rig.sim_time() < DURATION_S - 5.0, "the fuzzer must stop well before the end"
        # A ground station still gets its answer if it retries enough: a garbage datagram
        # that ends like the start of a packet makes the OBC take the next datagrams as its
        # rest (test_badinput_core.py), here up to a dozen requests; so bursts of 20.
        client = Client(ends["uavs"][1]["gcs_udp"])
        try:
            got = None
            for _ in range(3):
                for _ in range(20):
                    client.send(mavlink.MAVLink_param_request_read_message(2, 1, b"PUR_K", -1))
                got = client.wait_for(lambda m: m.get_type() == "PARAM_VALUE", 1.0)
                if got is not None:
                    break
            assert got is not None and got.param_id == "PUR_K"
        finally:
            client.close()
    finally:
        if fuzzer is not None:
            fuzzer.close()
        assert rig.stop(interrupt=False) == 0, rig.output
    run = rig.out
    assert rounds > 20
    assert (run / "truth.csv").read_bytes() == (clean / "truth.csv").read_bytes(), \
        "the bad datagrams changed the flight"
    result = json.loads((run / "sim-result.json").read_text())
    assert result["done"] and result["counters"]["timeouts"] == 0
    assert result["counters"]["bad_datagrams"] == fuzzer.sent["sim"]
    for uav in (1, 2, 3):
        (exit_event,) = [e for e in param_events(run / "journal" / f"uav-{uav}.journal")
                         if e["event"] == "exit"]
        dropped = exit_event["dropped"]
        assert dropped.get("sim-garbage-bytes") == fuzzer.sent[f"hil{uav}-garbage"]
        assert dropped.get("sim-bad-packet") == fuzzer.sent[f"hil{uav}-bad"]
        assert dropped.get("sim-unexpected-message") == fuzzer.sent[f"hil{uav}-heartbeat"]
        assert dropped.get("gcs-bad-packet", 0) >= rounds // 2
        assert not [e for e in param_events(run / "journal" / f"uav-{uav}.journal")
                    if e["event"] in ("param", "param-refused")]
        assert exit_event["stats"]["sim_datagrams"] == FRAMES + 5 * rounds
    results = replay.replay_run(run)
    assert [r.status for r in results] == [replay.IDENTICAL] * 3, [r.line() for r in results]
    assert all(r.frames == FRAMES for r in results)
