"""Random and mutated input on each of the OBC core's three entry points (in-process, about 5 s):
nothing raises, everything is counted, and datagrams that are not valid MAVLink change none of
the core's outputs for the valid traffic around them."""

from __future__ import annotations

import random
from pathlib import Path

from obc import journal
from obc.config import ObcConfig
from obc.core import ObcCore
from obc.journal import Channel, Kind
from swarm.rig import golden
from wire import fastmav, hil
from wire.hil import mavlink, new_mavlink

GOLDEN = Path(__file__).resolve().parent / "golden" / golden.GOLDEN_NAME
SOURCE = GOLDEN / "journal" / "uav-2.journal"


def broken(rng: random.Random, datagram: bytes) -> bytes:
    """A datagram no MAVLink parser may accept: a flipped payload bit in its first packet
    (CRC fails), a cut inside the first packet, or garbage that does not start a packet."""
    op = rng.randrange(3)
    packets = fastmav.packets(datagram)
    if op == 0 and packets:
        b = bytearray(datagram)
        b[10 + rng.randrange(max(1, packets[0][1]))] ^= 1 << rng.randrange(8)
        return bytes(b[:len(packets[0])])
    if op == 1 and packets:
        return datagram[:rng.randrange(1, len(packets[0]))]
    data = bytearray(rng.randbytes(rng.randrange(1, 200)))
    data[0] = 0x55
    return bytes(data)


def mutated(rng: random.Random, data: bytes) -> bytes:
    """Anything: bit flips, cuts, insertions, random bytes."""
    b = bytearray(data)
    for _ in range(rng.randrange(1, 4)):
        op = rng.randrange(4)
        if op == 0 and b:
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        elif op == 1 and len(b) > 1:
            del b[rng.randrange(1, len(b)):]
        elif op == 2:
            b[rng.randrange(len(b) + 1):0] = rng.randbytes(rng.randrange(1, 30))
        else:
            b = bytearray(rng.randbytes(rng.randrange(0, 300)))
    return bytes(b)


def recorded() -> tuple[ObcConfig, list[tuple[Channel, bytes]]]:
    j = journal.read(SOURCE)
    inputs = [(r.channel, r.payload) for r in j.records if r.kind == Kind.INPUT][:2500]
    return ObcConfig.from_dict(j.header["config"]), inputs


def run_core(config: ObcConfig, inputs: list[tuple[Channel, bytes]], fuzz: object = None
             ) -> tuple[ObcCore, list[bytes]]:
    """The core fed `inputs`; `fuzz(core)` after each one; the SIM outputs of the valid ones."""
    core = ObcCore(config)
    sim_outputs = []
    for channel, data in inputs:
        feed = {Channel.SIM: core.on_sim, Channel.RADIO: core.on_radio}.get(channel,
                                                                             core.on_gcs)
        sim_outputs += [p for c, p in feed(data) if c == Channel.SIM]
        if fuzz is not None:
            fuzz(core)  # type: ignore[operator]
    return core, sim_outputs


def test_broken_datagrams_are_counted_and_change_no_output() -> None:
    config, inputs = recorded()
    # every packet the sim sends but the RADIO_RX sync count: the core skips that one unread
    # (it is the wrapper's), so a corrupted one is not counted either
    sim_inputs = [bytes(p) for c, d in inputs if c == Channel.SIM for p in fastmav.packets(d)
                  if fastmav.message_id(p) != hil.MSG_ID_NAMED_VALUE_INT]
    gcs_request = fastmav.pack(mavlink.MAVLink_param_set_message(2, 1, b"PUR_RHO", 0.2, 9),
                               new_mavlink(255, 190))
    rng = random.Random(11)
    sent = {"sim": 0, "gcs": 0}

    def fuzz(core: ObcCore) -> None:
        out = core.on_sim(broken(rng, rng.choice(sim_inputs)))
        assert out == []  # no frame, no answer
        out = core.on_gcs(broken(rng, gcs_request))
        assert out == []
        sent["sim"] += 1
        sent["gcs"] += 1

    clean, expected = run_core(config, inputs)
    fuzzed, got = run_core(config, inputs, fuzz)
    assert got == expected and fuzzed.frames == clean.frames
    assert fuzzed.params.values() == clean.params.values()
    sim_drops = sum(v for k, v in fuzzed.dropped.items() if k.startswith("sim-"))
    assert sim_drops == sent["sim"] and fuzzed.dropped["gcs-bad-packet"] >= sent["gcs"] // 2
    assert clean.dropped == {}


def test_anything_on_any_entry_point_never_raises() -> None:
    config, inputs = recorded()
    rng = random.Random(5)
    pool = [d for _, d in inputs]

    def fuzz(core: ObcCore) -> None:
        for feed in (core.on_sim, core.on_radio, core.on_gcs):
            for _, payload in feed(mutated(rng, rng.choice(pool))):
                assert isinstance(payload, bytes)

    core, _ = run_core(config, inputs, fuzz)
    assert core.frames >= 1000  # mutated sensor frames may add frames: that is what they are
    assert sum(core.dropped.values()) > 1000
    assert any(k.startswith("radio-") for k in core.dropped)


def test_a_request_after_a_datagram_ending_in_a_partial_packet_is_answered() -> None:
    core = ObcCore(ObcConfig(sysid=1, n_uavs=3))
    assert core.on_gcs(bytes([0xFD, 30, 0, 0])) == []
    request = fastmav.pack(mavlink.MAVLink_param_request_read_message(1, 1, b"PUR_K", -1),
                           new_mavlink(255, 190))
    assert core.on_gcs(request) != []
