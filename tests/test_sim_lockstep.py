"""The lockstep sim's frame contract, against hand-written OBCs on real UDP ports.

`swarm sim --lockstep --no-radio` runs alone; the test answers each UAV's HIL_SENSOR itself, so
it sees exactly when frames go out and what the sensors say. Three properties:

* frame k+1 goes out before frame k's answers are in (its content does not depend on them),
  frame k+2 not before every OBC has answered frame k: one answer is held back for 50 ms of
  wall time at one frame; meanwhile every UAV hears of the next frame (and the others answer
  it), nobody of the one after;
* an answer to frame k acts from frame k+1 on: the turn rate commanded in the answer to the
  frame at T shows in the (noise-free) gyro of the frame at T + 2 periods, the first sample
  taken after it acted, and not in the one at T + 1 period;
* an answer whose command is not a finite number (NaN) is counted (`bad_controls`) and counts
  as an answer, and the UAV keeps its previous command.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from hand_obcs import hand_obcs
from sitl_util import scenario_copy

from link import hil

FRAME_US = 20_000  # sim.imu_rate_hz 50
COMMAND_FROM_US = 500_000  # answers from this frame on command the turn rate below
TURN_CMD = 0.5  # of full scale
HOLD_AT_US = 700_000  # UAV 3's answer to this frame is held back
HOLD_S = 0.05
NAN_AT_US = 900_000  # UAV 2 answers this frame with a NaN turn rate


def test_next_frame_goes_ahead_and_answers_act_one_frame_later(tmp_path: Path) -> None:
    path = scenario_copy(tmp_path, "paper-fig6-three", **{"sensors.ideal": True})
    n = 3
    gyro_z: dict[int, dict[int, float]] = {uav: {} for uav in range(1, n + 1)}
    heard_at: dict[tuple[int, int], float] = {}  # (uav, frame time) -> wall time received
    answered_at: dict[tuple[int, int], float] = {}
    held: tuple[float, int] | None = None  # (release wall time, frame time) of UAV 3's answer

    with hand_obcs(path, n, "--lockstep", "--duration", "1.2",
                   "--out", str(tmp_path / "run")) as obcs:

        def answer(uav: int, t_us: int) -> None:
            turn = TURN_CMD if t_us >= COMMAND_FROM_US else 0.0
            if uav == 2 and t_us == NAN_AT_US:
                turn = float("nan")
            obcs.answer(uav, t_us, turn, hil.ACTUATOR_FLAG_LOCKSTEP)
            answered_at[(uav, t_us)] = time.monotonic()

        for _ in obcs.running():
            if held is not None and time.monotonic() >= held[0]:
                answer(3, held[1])
                held = None
            for uav, sensor in obcs.heard(0.005):
                t_us = int(sensor.time_usec)
                gyro_z[uav][t_us] = sensor.zgyro
                heard_at[(uav, t_us)] = time.monotonic()
                if uav == 3 and t_us == HOLD_AT_US:
                    held = (time.monotonic() + HOLD_S, t_us)
                else:
                    answer(uav, t_us)
        result = obcs.result()
    assert result["done"]
    # The NaN command was refused (counted), the frame answered all the same: no timeout,
    # and UAV 2 kept turning at the rate it had (the gyro check below).
    assert result["counters"]["bad_controls"] == 1
    assert result["counters"]["timeouts"] == 0

    # Frame k+1 went out without waiting for frame k's answers (while UAV 3 held its answer,
    # every UAV heard of the next frame, and the others answered it); frame k+2 waited for
    # all of frame k's.
    nxt = HOLD_AT_US + FRAME_US
    released = answered_at[(3, HOLD_AT_US)]
    assert released - heard_at[(3, HOLD_AT_US)] >= HOLD_S
    for uav in range(1, n + 1):
        assert heard_at[(uav, nxt)] < released
        assert heard_at[(uav, nxt + FRAME_US)] >= released
    for uav in (1, 2):
        assert answered_at[(uav, nxt)] < released
    # Every frame was heard by every UAV, in order, with no gaps.
    times = sorted(gyro_z[1])
    assert times == list(range(0, times[-1] + 1, FRAME_US)) and times[-1] >= 1_000_000
    assert all(sorted(gyro_z[u]) == times for u in range(1, n + 1))

    omega = TURN_CMD * hil.TURN_RATE_FULL_SCALE_RADPS
    for uav in range(1, n + 1):
        g = gyro_z[uav]
        # Before any command the unicycles fly straight; the answer to the frame at T acts
        # over [T + 1, T + 2] periods, so the gyro at T + 1 period is still the old rate.
        assert all(g[t] == 0.0 for t in times if t <= COMMAND_FROM_US + FRAME_US)
        # The body yaw rate of a left (counter-clockwise) turn is -omega (NED, z down).
        for t in times:
            if t >= COMMAND_FROM_US + 2 * FRAME_US:
                assert g[t] == pytest.approx(-omega, rel=1e-6), (uav, t)
