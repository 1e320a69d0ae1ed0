"""The realtime sim's frame contract, against hand-written OBCs on real UDP ports.

`swarm sim --realtime --no-radio` runs alone at half speed (a 40 ms frame of wall time); the test
answers each UAV's HIL_SENSOR itself:

* an answer that comes before the next frame's deadline acts from that frame on, as in lockstep:
  UAV 2 answers each frame 5 ms after it heard it, and its command shows in the (noise-free)
  gyro two frames after the frame it answered, and not one frame after;
* an answer that comes after the next frame was sent and integrated is late: UAV 3 holds its
  answer to one frame for 100 ms, and that is the run's only late answer; it commands the
  opposite turn, and never acts, since answers to later frames came before it.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from hand_obcs import hand_obcs
from sitl_util import scenario_copy

from link import hil

FRAME_US = 20_000  # sim.imu_rate_hz 50
SPEED = 0.5  # a frame every 40 ms of wall time
COMMAND_FROM_US = 300_000  # answers from this frame on command the turn rate below
TURN_CMD = 0.5  # of full scale
DELAY_S = 0.005  # UAV 2's answers
HOLD_AT_US = 500_000  # UAV 3's answer to this frame is held back
HOLD_S = 0.1


def test_answers_before_the_next_deadline_act_from_it_and_later_ones_are_late(
        tmp_path: Path) -> None:
    path = scenario_copy(tmp_path, "paper-fig6-three", **{"sensors.ideal": True})
    n = 3
    gyro_z: dict[int, dict[int, float]] = {uav: {} for uav in range(1, n + 1)}
    due: list[tuple[float, int, int]] = []  # (wall time, uav, frame time) of answers to send

    with hand_obcs(path, n, "--realtime", "--speed", str(SPEED), "--duration", "0.8") as obcs:

        def answer(uav: int, t_us: int) -> None:
            turn = 0.0
            if t_us >= COMMAND_FROM_US:
                turn = -TURN_CMD if (uav, t_us) == (3, HOLD_AT_US) else TURN_CMD
            obcs.answer(uav, t_us, turn, 0)

        for _ in obcs.running():
            now = time.monotonic()
            for item in [d for d in due if d[0] <= now]:
                due.remove(item)
                answer(item[1], item[2])
            for uav, sensor in obcs.heard(0.001):
                t_us = int(sensor.time_usec)
                gyro_z[uav][t_us] = sensor.zgyro
                if uav == 1:
                    answer(uav, t_us)
                elif uav == 2:
                    due.append((time.monotonic() + DELAY_S, uav, t_us))
                else:
                    hold = HOLD_S if t_us == HOLD_AT_US else 0.0
                    due.append((time.monotonic() + hold, uav, t_us))
        result = obcs.result()
    assert result["done"]
    assert result["counters"]["late_answers"] == 1  # UAV 3's held answer, nothing else

    times = sorted(gyro_z[2])
    assert times == list(range(0, times[-1] + 1, FRAME_US)) and times[-1] >= 700_000
    omega = TURN_CMD * hil.TURN_RATE_FULL_SCALE_RADPS
    for uav in (2, 3):
        g = gyro_z[uav]
        assert all(g[t] == 0.0 for t in times if t <= COMMAND_FROM_US + FRAME_US)
        for t in times:
            if t >= COMMAND_FROM_US + 2 * FRAME_US:
                assert g[t] == pytest.approx(-omega, rel=1e-6), (uav, t)
