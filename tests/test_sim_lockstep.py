"""The lockstep sim's frame contract (:mod:`sim.core`), rule by rule.

Against :class:`sim.core.SimCore` with no socket and no sleep: the test sets the clock and says
what arrives when (:mod:`sim_core_util`), so every rule is checked exactly, under any load.
Three unicycles with noise-free sensors: the gyro of the frame at T is minus the turn rate
flown over [T - 1 period, T], which says which answer acted over which frame.

One test at the end runs `swarm sim --lockstep` as a process against OBCs the test writes
itself on real UDP ports, to check that the process carries the contract over the wire.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hand_obcs import hand_obcs
from sim_core_util import (
    FRAME_US,
    OMEGA_RADPS,
    TURN_CMD,
    Driver,
    answer,
    new_core,
    run_events,
    sim_config,
)
from sitl_util import scenario_copy

from wire import feed, hil

COMMAND_FROM_US = 500_000  # answers from this frame on command the turn rate TURN_CMD
HOLD_AT_US = 700_000  # UAV 3's answer to this frame is held back
HOLD_S = 0.05  # of the test's clock: far below the lockstep timeout (2 s)
ANSWER_S = 0.0001  # how long an OBC takes to answer, otherwise
NAN_AT_US = 900_000  # UAV 2 answers this frame with a NaN turn rate


def turn(t_us: int) -> float:
    return TURN_CMD if t_us >= COMMAND_FROM_US else 0.0


def prompt(uav: int, t_us: int, _at: float) -> list[tuple[float, bytes]]:
    return [(ANSWER_S, answer(uav, t_us, turn(t_us)))]


def test_every_frame_goes_to_every_obc_in_order_and_answers_act_one_frame_later() -> None:
    d = Driver(new_core(sim_config(lockstep=True)))
    run_events(d, prompt)
    result = d.core.result(d.now_s)
    assert result["done"] and result["t"] == pytest.approx(1.2)
    assert {k: v for k, v in result["counters"].items() if v} == {"frames": 60}
    times = list(range(0, 1_200_000, FRAME_US))
    assert all(d.frames_heard(uav) == times for uav in (1, 2, 3))
    for uav in (1, 2, 3):
        g = d.gyro(uav)
        # The answer to the frame at T acts over [T + 1, T + 2] periods: the gyro at T + 1
        # period still shows the old rate, the one at T + 2 the new one (body yaw rate of a
        # left turn: -omega, NED z down).
        assert all(g[t] == 0.0 for t in times if t <= COMMAND_FROM_US + FRAME_US)
        for t in times:
            if t >= COMMAND_FROM_US + 2 * FRAME_US:
                assert g[t] == pytest.approx(-OMEGA_RADPS, rel=1e-6), (uav, t)


def test_next_frame_goes_ahead_and_the_one_after_waits_for_every_answer() -> None:
    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        hold = HOLD_S if (uav, t_us) == (3, HOLD_AT_US) else ANSWER_S
        return [(hold, answer(uav, t_us, turn(t_us)))]

    d = Driver(new_core(sim_config(lockstep=True)))
    run_events(d, respond)
    counters = d.core.counters
    assert counters["timeouts"] == 0 and counters["late_answers"] == 0
    heard = {(h.uav, h.t_us): h.at_s for h in d.heard}
    released = heard[(3, HOLD_AT_US)] + HOLD_S
    nxt = HOLD_AT_US + FRAME_US
    for uav in (1, 2, 3):
        # frame k+1 went out while frame k's answer was held; frame k+2 only once it came
        assert heard[(uav, nxt)] < released
        assert heard[(uav, nxt + FRAME_US)] == released


def test_an_answer_to_the_frame_sent_ahead_is_held_until_its_frame() -> None:
    """UAV 1 answers frame k+1 (heard ahead) while frame k is held up by UAV 3, with a new
    command; held, it acts from frame k+2 as any answer to frame k+1, and it answers frame k+1
    (no timeout, nothing late); its RADIO_TX count goes to the radio network with frame k+2's
    FEED, not k+1's."""
    nxt = HOLD_AT_US + FRAME_US

    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        if uav == 1:
            cmd = TURN_CMD if t_us >= nxt else 0.0
            return [(ANSWER_S, answer(1, t_us, cmd, radio_tx=t_us // 1000))]
        if uav == 3 and t_us == HOLD_AT_US:
            return [(HOLD_S, answer(3, t_us, 0.0))]
        return [(ANSWER_S, answer(uav, t_us, 0.0))]

    d = Driver(new_core(sim_config(lockstep=True)))
    run_events(d, respond)
    heard = {(h.uav, h.t_us): h.at_s for h in d.heard}
    assert heard[(1, nxt)] + ANSWER_S < heard[(3, HOLD_AT_US)] + HOLD_S  # it came early
    assert d.core.counters["timeouts"] == 0 and d.core.counters["late_answers"] == 0
    g = d.gyro(1)
    assert g[nxt + FRAME_US] == 0.0
    assert g[nxt + 2 * FRAME_US] == pytest.approx(-OMEGA_RADPS, rel=1e-6)
    assert all(g[t] == 0.0 for t in g if t <= nxt + FRAME_US)


def test_radio_counts_of_a_held_answer_go_with_the_frame_it_answers() -> None:
    d = Driver(new_core(sim_config(lockstep=True, link_feed=("127.0.0.1", 9))))
    hold_at = 2 * FRAME_US
    d.start()

    def ack(seq: int) -> bytes:
        return feed.encode_ack(feed.FeedAck(seq * FRAME_US, seq, tuple(
            (node, 1000 * seq + node) for node in (1, 2, 3, 4))))

    for frame in range(6):
        t_us = frame * FRAME_US
        for uav in (1, 2):
            if (uav, t_us) != (1, hold_at + FRAME_US):  # that one came early, below
                d.deliver(answer(uav, t_us, 0.0, radio_tx=t_us // 1000 + uav))
        d.deliver(ack(frame))  # frame k+1 goes out
        if t_us == hold_at:  # UAV 1 answers it at once, UAV 3 has not answered frame k yet
            assert (1, t_us + FRAME_US) in {(h.uav, h.t_us) for h in d.heard}
            d.deliver(answer(1, t_us + FRAME_US, 0.0, radio_tx=999))
        d.deliver(answer(3, t_us, 0.0, radio_tx=t_us // 1000 + 3))
    by_seq = {f.seq: f for f in d.feeds}
    assert sorted(by_seq) == list(range(7))
    tx = {seq: [n.tx_bytes for n in f.nodes] for seq, f in by_seq.items()}
    # each FEED carries the counts of the answers to the frame before it
    assert tx[0] == [feed.TX_BYTES_UNKNOWN] * 3
    for seq in range(1, 7):
        before = (seq - 1) * FRAME_US // 1000
        want = [before + 1, before + 2, before + 3]
        if seq == 4:  # UAV 1's held answer to frame 3 came with the answers to frame 2
            want[0] = 999
        assert tx[seq] == want, seq
    # each frame after the first is led by the RADIO_RX counts of the ACK of the frame before
    rx = {(h.uav, h.t_us): h.radio_rx for h in d.heard}
    for frame in range(1, 7):
        for uav in (1, 2, 3):
            assert rx[(uav, frame * FRAME_US)] == 1000 * (frame - 1) + uav


def test_the_frame_sent_ahead_waits_for_the_radio_networks_ack_until_its_timeout() -> None:
    cfg = sim_config(lockstep=True, link_feed=("127.0.0.1", 9), lockstep_timeout_s=0.3)
    d = Driver(new_core(cfg))
    d.start()
    t0 = d.now_s
    assert [(f.seq, f.lockstep) for f in d.feeds] == [(0, True)]
    assert d.frames_heard(1) == [0]  # frame 1 waits for frame 0's ACK
    for uav in (1, 2, 3):
        d.deliver(answer(uav, 0, 0.0))
    stale = feed.FeedAck(0, 7, ((1, 5),))  # not this frame's: ignored
    d.deliver(feed.encode_ack(stale))
    assert d.frames_heard(1) == [0] and d.core.deadline_s == pytest.approx(t0 + 1.0)
    d.at(t0 + 0.999)
    assert d.frames_heard(1) == [0]
    d.at(t0 + 1.0)  # max(1 s, 2 x lockstep_timeout_s): the ahead frame goes, frame 1 begins
    assert d.frames_heard(1) == [0, FRAME_US, 2 * FRAME_US]
    assert d.core.counters["link_ack_timeouts"] == 1
    assert d.core.absent_events == [{"t": 0.0, "process": "link", "event": "timeout"}]
    # not waited for again: frame 1 has its FEED, and frame 2 went ahead without an ACK
    assert [f.seq for f in d.feeds] == [0, 1]
    for uav in (1, 2, 3):
        d.deliver(answer(uav, FRAME_US, 0.0))
    assert d.frames_heard(1)[-1] == 3 * FRAME_US
    d.deliver(feed.encode_ack(feed.FeedAck(2 * FRAME_US, 2, ((1, 5),))))  # it answers again
    assert d.core.absent_events[-1] == {"t": 0.04, "process": "link", "event": "answering"}
    for uav in (1, 2, 3):
        d.deliver(answer(uav, 2 * FRAME_US, 0.0))
    # frame 3 begun with its FEED; frame 4 waits for frame 3's ACK again
    assert d.frames_heard(1)[-1] == 3 * FRAME_US and d.feeds[-1].seq == 3
    assert d.core.counters["link_ack_timeouts"] == 1


def test_a_nan_command_is_refused_but_answers_the_frame() -> None:
    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        cmd = float("nan") if (uav, t_us) == (2, NAN_AT_US) else turn(t_us)
        return [(ANSWER_S, answer(uav, t_us, cmd))]

    d = Driver(new_core(sim_config(lockstep=True)))
    run_events(d, respond)
    assert d.core.counters["bad_controls"] == 1 and d.core.counters["timeouts"] == 0
    heard = {(h.uav, h.t_us): h.at_s for h in d.heard}
    # no wait: the frame after went at the pace of the answers
    assert heard[(1, NAN_AT_US + 2 * FRAME_US)] - heard[(1, NAN_AT_US)] < 3 * ANSWER_S
    g = d.gyro(2)  # UAV 2 kept turning at the rate it had
    assert all(g[t] == pytest.approx(-OMEGA_RADPS, rel=1e-6) for t in g
               if t >= COMMAND_FROM_US + 2 * FRAME_US)


def test_a_silent_obc_costs_one_timeout_and_is_waited_for_again_once_it_answers() -> None:
    silent = range(300_000, 600_000)  # UAV 2 does not answer these frames
    back_hold_at = 700_000  # once back, it takes HOLD_S over this frame: the sim waits

    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        if uav == 2 and t_us in silent:
            return []
        delay = HOLD_S if (uav, t_us) == (2, back_hold_at) else ANSWER_S
        return [(delay, answer(uav, t_us, 0.0))]

    cfg = sim_config(lockstep=True)
    d = Driver(new_core(cfg))
    run_events(d, respond)
    c = d.core.counters
    assert c["timeouts"] == 1 and c["late_answers"] == 0
    assert d.core.absent_events == [{"t": 0.3, "uav": 2, "event": "timeout"},
                                    {"t": 0.6, "uav": 2, "event": "answering"}]
    heard = {(h.uav, h.t_us): h.at_s for h in d.heard}
    # frame 0.3 s waited lockstep_timeout_s for UAV 2 (frame 0.34 s went at the timeout)...
    wait = heard[(1, 340_000)] - heard[(1, 300_000)]
    assert wait == pytest.approx(cfg.lockstep_timeout_s + ANSWER_S)
    # ... the frames after it did not wait for UAV 2 (12 frames at the others' pace) ...
    assert heard[(1, 580_000)] - heard[(1, 340_000)] < 12 * ANSWER_S
    # ... and once it answered again, it was waited for: frame k+2 went with its answer
    assert heard[(1, back_hold_at + 2 * FRAME_US)] == heard[(2, back_hold_at)] + HOLD_S
    lines = d.core.records.status
    assert {"t": 0.3, "frame": 15, "absent": [2], "event": {"t": 0.3, "uav": 2,
                                                             "event": "timeout"}} in lines


def test_the_first_frame_waits_first_frame_timeout_s_and_a_dead_obc_costs_one_timeout() -> None:
    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        return [] if uav == 3 else [(ANSWER_S, answer(uav, t_us, 0.0))]

    cfg = sim_config(lockstep=True)
    d = Driver(new_core(cfg))
    t0 = d.now_s
    run_events(d, respond)
    assert d.core.counters["timeouts"] == 1  # one, for the whole run
    heard = {(h.uav, h.t_us): h.at_s for h in d.heard}
    assert heard[(1, 2 * FRAME_US)] - t0 == pytest.approx(cfg.first_frame_timeout_s)
    assert d.now_s - t0 < cfg.first_frame_timeout_s + 60 * 2 * ANSWER_S


def test_late_and_overtaken_answers_are_counted_and_only_the_newest_command_acts() -> None:
    """UAVs 1 and 2 answer frame H just after their lockstep timeout. UAV 1 has answered
    H + 1 before (held, then on time): its answer to H is overtaken and never acts. UAV 2 has
    answered nothing since: its answer is late, and acts from the frame after the one it
    arrived in."""
    pace_s = 0.01  # the OBCs' answers here: a frame pair per 10 ms, 2 s is 200 pairs
    late_s = 2.0 + 3 * pace_s  # a few frames after the timeout
    late_2_at: list[float] = []  # when UAV 2's late answer arrives

    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        if t_us == HOLD_AT_US and uav in (1, 2):
            if uav == 2:
                late_2_at.append(at + late_s)
            return [(late_s, answer(uav, t_us, -TURN_CMD if uav == 1 else TURN_CMD))]
        if uav == 2 and late_2_at and at + pace_s < late_2_at[0]:
            return []  # UAV 2 answers nothing that would come before its late answer
        cmd = TURN_CMD if uav == 2 and t_us > HOLD_AT_US else 0.0
        return [(pace_s, answer(uav, t_us, cmd))]

    d = Driver(new_core(sim_config(lockstep=True, duration_s=1.6)))
    run_events(d, respond)
    late_2 = answer(2, HOLD_AT_US, TURN_CMD)
    arrived_in = next(t_us for t_us, data in d.delivered if data == late_2)
    assert arrived_in > HOLD_AT_US + FRAME_US
    c = d.core.counters
    assert c["late_answers"] == 2 and c["timeouts"] == 2
    assert d.core.absent_events == [
        {"t": 0.7, "uav": 1, "event": "timeout"}, {"t": 0.7, "uav": 2, "event": "timeout"},
        {"t": 0.72, "uav": 1, "event": "answering"},
        {"t": arrived_in * 1e-6, "uav": 2, "event": "answering"}]
    assert all(v == 0.0 for v in d.gyro(1).values())  # overtaken: never acted
    acts_from = arrived_in + FRAME_US  # integrated from the next frame on
    for t, rate in d.gyro(2).items():
        want = -OMEGA_RADPS if t > acts_from else 0.0
        assert rate == pytest.approx(want, rel=1e-6), t


def bad_datagrams() -> list[bytes]:
    """None of these is an answer or a count of a UAV of the run, nor a well-formed ACK."""
    good = answer(1, 0, TURN_CMD)
    flipped = bytearray(good)
    flipped[12] ^= 0x10  # a payload bit: the CRC no longer matches
    codec = hil.new_mavlink(1, hil.OBC_COMPID)
    heartbeat = codec.heartbeat_encode(hil.mavlink.MAV_TYPE_FIXED_WING,
                                       hil.mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0).pack(codec)
    return [b"", b"\x00" * 40, bytes(flipped), good[:20], answer(9, 0, TURN_CMD), heartbeat,
            feed.MAGIC + b"\x01\x02junk", feed.encode_feed(feed.Feed(0, 0, (), True))]


def test_bad_datagrams_are_counted_and_change_nothing() -> None:
    clean = Driver(new_core(sim_config(lockstep=True)))
    run_events(clean, prompt)
    fuzzed = Driver(new_core(sim_config(lockstep=True)))
    junk = bad_datagrams()

    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        out = prompt(uav, t_us, at)
        if uav == 1:
            out += [(ANSWER_S / 2, data) for data in junk]
        return out

    run_events(fuzzed, respond)
    assert fuzzed.sent == clean.sent  # every datagram the sim sent, to the byte
    assert fuzzed.core.counters == {**clean.core.counters, "bad_datagrams": 60 * len(junk)}


def test_stop_finishes_the_frame_in_progress() -> None:
    d = Driver(new_core(sim_config(lockstep=True)))
    d.start()
    for t_us in (0, FRAME_US):
        for uav in (1, 2):
            d.deliver(answer(uav, t_us, 0.0))
        if t_us == FRAME_US:
            d.core.stop()
        d.deliver(answer(3, t_us, 0.0))
    assert d.core.done
    result = d.core.result(d.now_s)
    assert not result["done"] and result["t"] == pytest.approx(0.04)
    assert result["counters"]["frames"] == 2


def test_the_sim_process_keeps_the_contract_over_udp(tmp_path: Path) -> None:
    """`swarm sim --lockstep --no-radio` against hand-written OBCs: every frame to every UAV
    in order; frame k+1 goes out before frame k is answered (UAV 3 answers frame H only once
    every UAV has heard H+1: the sim would otherwise wait for its timeout), frame k+2 only
    after; answers act one frame later; a NaN command is counted and still answers."""
    path = scenario_copy(tmp_path, "paper-fig6-three", **{"sensors.ideal": True})
    n = 3
    gyro_z: dict[int, dict[int, float]] = {uav: {} for uav in range(1, n + 1)}
    heard_before_release: set[tuple[int, int]] | None = None
    nxt = HOLD_AT_US + FRAME_US

    with hand_obcs(path, n, "--lockstep", "--duration", "1.2",
                   "--out", str(tmp_path / "run")) as obcs:

        def send(uav: int, t_us: int) -> None:
            cmd = float("nan") if (uav, t_us) == (2, NAN_AT_US) else turn(t_us)
            obcs.answer(uav, t_us, cmd, hil.ACTUATOR_FLAG_LOCKSTEP)

        for _ in obcs.running():
            for uav, sensor in obcs.heard(0.005):
                t_us = int(sensor.time_usec)
                gyro_z[uav][t_us] = sensor.zgyro
                if (uav, t_us) != (3, HOLD_AT_US):
                    send(uav, t_us)
            if heard_before_release is None and all(nxt in gyro_z[u] for u in (1, 2, 3)):
                heard_before_release = {(u, t) for u in gyro_z for t in gyro_z[u]}
                send(3, HOLD_AT_US)
        result = obcs.result()
    assert result["done"]
    c = result["counters"]
    assert c["timeouts"] == 0 and c["bad_controls"] == 1 and c["late_answers"] == 0
    assert heard_before_release is not None
    assert not any(t > nxt for _, t in heard_before_release)  # frame k+2 waited for UAV 3
    times = sorted(gyro_z[1])
    assert times == list(range(0, 1_200_000, FRAME_US))
    assert all(sorted(gyro_z[u]) == times for u in range(1, n + 1))
    for uav in range(1, n + 1):
        g = gyro_z[uav]
        assert all(g[t] == 0.0 for t in times if t <= COMMAND_FROM_US + FRAME_US)
        for t in times:
            if t >= COMMAND_FROM_US + 2 * FRAME_US:
                assert g[t] == pytest.approx(-OMEGA_RADPS, rel=1e-6), (uav, t)
