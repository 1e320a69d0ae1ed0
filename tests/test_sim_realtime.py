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

import json
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from sitl_util import ROOT, scenario_copy

from link import fastmav, hil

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
    ports = yaml.safe_load(path.read_text())["ports"]
    n = 3
    socks = []
    for uav in range(1, n + 1):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", ports["obc_hil_base"] + uav))
        socks.append(s)
    codecs = [hil.new_mavlink(uav, hil.OBC_COMPID) for uav in range(1, n + 1)]
    sim_addr = ("127.0.0.1", ports["sim"])
    sim = subprocess.Popen([sys.executable, "-m", "swarm.cli", "sim", str(path), "--realtime",
                            "--speed", str(SPEED), "--no-radio", "--duration", "0.8"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    gyro_z: dict[int, dict[int, float]] = {uav: {} for uav in range(1, n + 1)}
    due: list[tuple[float, int, int]] = []  # (wall time, uav, frame time) of answers to send

    def answer(uav: int, t_us: int) -> None:
        controls = [0.0] * hil.N_CONTROLS
        if t_us >= COMMAND_FROM_US:
            controls[hil.CH_TURN_RATE] = -TURN_CMD if (uav, t_us) == (3, HOLD_AT_US) else TURN_CMD
        socks[uav - 1].sendto(fastmav.pack_actuators(
            codecs[uav - 1], t_us, controls, hil.ACTUATOR_MODE, 0), sim_addr)

    try:
        deadline = time.monotonic() + 60.0
        while sim.poll() is None and time.monotonic() < deadline:
            now = time.monotonic()
            for item in [d for d in due if d[0] <= now]:
                due.remove(item)
                answer(item[1], item[2])
            ready, _, _ = select.select(socks, [], [], 0.001)
            for s in ready:
                uav = socks.index(s) + 1
                for pkt in fastmav.packets(s.recv(65536)):
                    if fastmav.message_id(pkt) != fastmav.HIL_SENSOR.msgid:
                        continue
                    sensor = fastmav.unpack_hil_sensor(pkt)
                    assert sensor is not None
                    t_us = int(sensor.time_usec)
                    gyro_z[uav][t_us] = sensor.zgyro
                    if uav == 1:
                        answer(uav, t_us)
                    elif uav == 2:
                        due.append((time.monotonic() + DELAY_S, uav, t_us))
                    else:
                        hold = HOLD_S if t_us == HOLD_AT_US else 0.0
                        due.append((time.monotonic() + hold, uav, t_us))
        out, err = sim.communicate(timeout=30)
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.communicate()
        for s in socks:
            s.close()
    assert sim.returncode == 0, err
    result = json.loads(out.strip().splitlines()[-1])["result"]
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
