"""The realtime sim's frame contract (:mod:`sim.core`), rule by rule.

Against :class:`sim.core.SimCore` with no socket and no sleep (:mod:`sim_core_util`): the
test sets the clock, so the frame deadlines and what arrives before or after them are exact,
under any load. At half speed a frame is 40 ms of wall time. Three unicycles with noise-free
sensors: the gyro of the frame at T is minus the turn rate flown over [T - 1 period, T].

One test at the end runs `swarm sim --realtime` as a process against OBCs the test writes
itself on real UDP ports, and checks only what load cannot change.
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

SPEED = 0.5
FRAME_S = FRAME_US * 1e-6 / SPEED  # a frame every 40 ms of wall time
COMMAND_FROM_US = 300_000  # answers from this frame on command the turn rate TURN_CMD
HOLD_AT_US = 500_000
DURATION_S = 0.8


def realtime_core(duration_s: float = DURATION_S) -> Driver:
    return Driver(new_core(sim_config(lockstep=False, speed_factor=SPEED,
                                      duration_s=duration_s)))


def turn(t_us: int) -> float:
    return TURN_CMD if t_us >= COMMAND_FROM_US else 0.0


def test_frames_go_out_at_their_deadlines_and_lateness_is_measured() -> None:
    d = realtime_core(duration_s=0.2)
    t0 = d.now_s
    d.start()  # frame 0 is due at the start: sent, then integrated
    assert [(h.t_us, h.at_s) for h in d.heard] == [(0, t0)] * 3
    assert d.core.deadline_s == pytest.approx(t0 + FRAME_S)
    d.at(t0 + FRAME_S - 1e-6)
    assert d.frames_heard(1) == [0]  # not before its time
    d.at(t0 + FRAME_S + 0.005)
    assert d.frames_heard(1) == [0, FRAME_US]
    assert d.core.deadline_s == pytest.approx(t0 + 2 * FRAME_S)  # the schedule does not slip
    d.at(t0 + 3 * FRAME_S + 0.001)  # frame 2, more than a frame late, and frame 3 at once
    assert d.frames_heard(1) == [0, FRAME_US, 2 * FRAME_US, 3 * FRAME_US]
    while not d.core.done:
        d.at(d.core.deadline_s)
    assert d.frames_heard(1) == list(range(0, 200_000, FRAME_US))
    result = d.core.result(d.now_s)
    assert result["done"] and result["t"] == pytest.approx(0.2)
    assert result["counters"]["missed_frames"] == 1  # frame 2 only: 41 ms > 40 ms
    assert d.core.lateness_ms == pytest.approx([0, 5, 41, 1] + [0] * 6, abs=1e-6)
    assert result["lateness_ms"]["max"] == pytest.approx(41.0)
    assert result["wall_s"] == pytest.approx(9 * FRAME_S)


def test_answers_before_the_next_deadline_act_from_it_and_later_ones_are_late() -> None:
    """UAV 1 answers at once (in before the frame is integrated: it acts over that frame),
    UAV 2 after 5 ms (it acts from the next frame on), UAV 3 after 1 ms, but its answer to
    one frame 100 ms late, commanding the opposite turn: the run's only late answer, and it
    never acts, since answers to later frames came before it."""
    delay_s = {1: 0.0, 2: 0.005, 3: 0.001}

    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        if (uav, t_us) == (3, HOLD_AT_US):
            return [(0.1, answer(uav, t_us, -TURN_CMD, lockstep=False))]
        return [(delay_s[uav], answer(uav, t_us, turn(t_us), lockstep=False))]

    d = realtime_core()
    run_events(d, respond)
    result = d.core.result(d.now_s)
    assert result["done"]
    assert result["counters"]["late_answers"] == 1
    assert result["counters"]["missed_frames"] == 0
    times = list(range(0, 800_000, FRAME_US))
    acts_after = {1: 1, 2: 2, 3: 2}  # frames from the answered one to the first gyro showing it
    for uav in (1, 2, 3):
        g = d.gyro(uav)
        assert sorted(g) == times
        first = COMMAND_FROM_US + acts_after[uav] * FRAME_US
        for t in times:
            want = -OMEGA_RADPS if t >= first else 0.0
            assert g[t] == pytest.approx(want, rel=1e-6), (uav, t)


def test_an_answer_is_on_time_until_the_next_frame_is_integrated() -> None:
    """Answers to frame H only: UAV 2's comes at the next frame's deadline (handed over before
    it: it acts over frame H + 1), UAV 3's 10 ms after it (frame H + 1 was integrated
    without it: late, and it acts from frame H + 2 on)."""

    def respond(uav: int, t_us: int, at: float) -> list[tuple[float, bytes]]:
        if t_us != HOLD_AT_US or uav == 1:
            return []
        delay = FRAME_S if uav == 2 else FRAME_S + 0.01
        return [(delay, answer(uav, t_us, TURN_CMD, lockstep=False))]

    d = realtime_core()
    run_events(d, respond)
    assert d.core.counters["late_answers"] == 1
    for uav, first in ((2, HOLD_AT_US + 2 * FRAME_US), (3, HOLD_AT_US + 3 * FRAME_US)):
        for t, rate in d.gyro(uav).items():
            want = -OMEGA_RADPS if t >= first else 0.0
            assert rate == pytest.approx(want, rel=1e-6), (uav, t)
    assert all(v == 0.0 for v in d.gyro(1).values())


def test_stop_finishes_the_frame_in_progress() -> None:
    d = realtime_core()
    t0 = d.now_s
    d.start()
    d.core.stop()
    d.at(t0 + FRAME_S)  # frame 1 still goes out and is integrated, then the core is done
    assert d.core.done and d.frames_heard(1) == [0, FRAME_US]
    result = d.core.result(d.now_s)
    assert not result["done"] and result["t"] == pytest.approx(0.04)


def test_the_sim_process_paces_frames_to_the_wall_clock_over_udp(tmp_path: Path) -> None:
    """`swarm sim --realtime --speed 0.5` against hand-written OBCs that answer every frame
    at once: what holds however loaded the machine is: every frame reaches every UAV in
    order; the run takes at least its sim time over the speed (frames never go early); no
    answer acts before the frame after the first commanding one; the command flies by the
    end; and no answer is counted as bad."""
    path = scenario_copy(tmp_path, "paper-fig6-three", **{"sensors.ideal": True})
    n = 3
    gyro_z: dict[int, dict[int, float]] = {uav: {} for uav in range(1, n + 1)}
    with hand_obcs(path, n, "--realtime", "--speed", str(SPEED), "--duration",
                   str(DURATION_S)) as obcs:
        for _ in obcs.running():
            for uav, sensor in obcs.heard(0.001):
                t_us = int(sensor.time_usec)
                gyro_z[uav][t_us] = sensor.zgyro
                obcs.answer(uav, t_us, turn(t_us), 0)
        result = obcs.result()
    assert result["done"]
    c = result["counters"]
    assert c["frames"] == 40 and c["bad_datagrams"] == 0 and c["bad_controls"] == 0
    assert result["wall_s"] >= (DURATION_S - FRAME_US * 1e-6) / SPEED
    times = list(range(0, 800_000, FRAME_US))
    for uav in range(1, n + 1):
        g = gyro_z[uav]
        assert sorted(g) == times
        assert all(v == 0.0 or v == pytest.approx(-OMEGA_RADPS, rel=1e-6) for v in g.values())
        assert all(g[t] == 0.0 for t in times if t <= COMMAND_FROM_US)
        assert g[times[-1]] == pytest.approx(-OMEGA_RADPS, rel=1e-6)
