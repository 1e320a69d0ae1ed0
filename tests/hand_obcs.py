"""`swarm sim` alone against OBCs the test writes itself: it binds each UAV's HIL port, hears
every HIL_SENSOR and answers with HIL_ACTUATOR_CONTROLS when it chooses."""

from __future__ import annotations

import contextlib
import json
import select
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
from sitl_util import ROOT

from wire import fastmav, hil


class HandObcs:
    def __init__(self, scenario: Path, n: int, *sim_args: str) -> None:
        ports = yaml.safe_load(scenario.read_text())["ports"]
        self.socks: list[socket.socket] = []
        for uav in range(1, n + 1):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", ports["obc_hil_base"] + uav))
            self.socks.append(s)
        self.codecs = [hil.new_mavlink(uav, hil.OBC_COMPID) for uav in range(1, n + 1)]
        self.sim_addr = ("127.0.0.1", ports["sim"])
        self.sim = subprocess.Popen(
            [sys.executable, "-m", "swarm.cli", "sim", str(scenario), "--no-radio", *sim_args],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def running(self, timeout_s: float = 60.0) -> Iterator[None]:
        """Once per turn of the test's loop, while the sim runs (at most `timeout_s`)."""
        deadline = time.monotonic() + timeout_s
        while self.sim.poll() is None and time.monotonic() < deadline:
            yield

    def heard(self, wait_s: float) -> Iterator[tuple[int, Any]]:
        """(uav, HIL_SENSOR) of each sensor frame that arrives within `wait_s`."""
        ready, _, _ = select.select(self.socks, [], [], wait_s)
        for s in ready:
            uav = self.socks.index(s) + 1
            for pkt in fastmav.packets(s.recv(65536)):
                if fastmav.message_id(pkt) == fastmav.HIL_SENSOR.msgid:
                    sensor = fastmav.unpack_hil_sensor(pkt)
                    assert sensor is not None
                    yield uav, sensor

    def answer(self, uav: int, t_us: int, turn_cmd: float, flags: int) -> None:
        """HIL_ACTUATOR_CONTROLS for the frame at `t_us`: turn rate `turn_cmd`, the rest 0."""
        controls = [0.0] * hil.N_CONTROLS
        controls[hil.CH_TURN_RATE] = turn_cmd
        self.socks[uav - 1].sendto(fastmav.pack_actuators(
            self.codecs[uav - 1], t_us, controls, hil.ACTUATOR_MODE, flags), self.sim_addr)

    def result(self) -> dict[str, Any]:
        """The sim's result, once it has exited by itself with 0."""
        out, err = self.sim.communicate(timeout=30)
        assert self.sim.returncode == 0, err
        return json.loads(out.strip().splitlines()[-1])["result"]

    def close(self) -> None:
        if self.sim.poll() is None:
            self.sim.kill()
            self.sim.communicate()
        for s in self.socks:
            s.close()


@contextlib.contextmanager
def hand_obcs(scenario: Path, n: int, *sim_args: str) -> Iterator[HandObcs]:
    obcs = HandObcs(scenario, n, *sim_args)
    try:
        yield obcs
    finally:
        obcs.close()
