"""A :class:`sim.core.SimCore` driven as the sim process drives it, with no socket and no
sleep: the test owns the clock (a number it passes in) and decides what arrives when.

Three unicycles with ideal (noise-free) sensors, so the gyro of a frame is exactly minus the
turn rate flown over the frame before it (:mod:`sim.kinematic_fleet`): the tests read from it
which answer acted over which frame.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sim.config import SimConfig
from sim.core import LINK, Datagram, SimCore
from sim.fleet import build_fleet
from sim.sensor_config import SensorConfig
from sim.sensors import SensorSuite
from wire import fastmav, feed, geo, hil

N = 3
FRAME_US = 20_000  # SimConfig.imu_rate_hz 50
TURN_CMD = 0.5  # of full scale
OMEGA_RADPS = TURN_CMD * hil.TURN_RATE_FULL_SCALE_RADPS


def sim_config(*, lockstep: bool, duration_s: float = 1.2, **changes: Any) -> SimConfig:
    cfg = SimConfig(n=N, model="unicycle", duration_s=duration_s,
                    initial=[[-200.0 + 150.0 * i, 250.0, 1.0] for i in range(N)],
                    speed_mps=15.0, altitude_m=(100.0,) * N, target_en_m=[0.0, 0.0],
                    sees_target=[True] * N, lockstep=lockstep)
    return replace(cfg, **changes)


def new_core(cfg: SimConfig) -> SimCore:
    seeds = np.random.SeedSequence(cfg.seed).spawn(2)
    fleet = build_fleet(cfg, np.random.default_rng(seeds[0]))
    origin = geo.GeoOrigin(cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m)
    sensors = SensorSuite(SensorConfig(ideal=True), cfg.n, origin,
                          np.random.default_rng(seeds[1]))
    return SimCore(cfg, fleet, sensors)


def answer(uav: int, t_us: int, turn_cmd: float, *, lockstep: bool = True,
           radio_tx: int | None = None) -> bytes:
    """UAV `uav`'s HIL_ACTUATOR_CONTROLS for the frame at `t_us` (turn rate `turn_cmd` of full
    scale), led by a RADIO_TX count when given, as an OBC sends it."""
    codec = hil.new_mavlink(uav, hil.OBC_COMPID)
    controls = [0.0] * hil.N_CONTROLS
    controls[hil.CH_TURN_RATE] = turn_cmd
    parts = []
    if radio_tx is not None:
        parts.append(fastmav.pack_named_int(codec, t_us // 1000, hil.RADIO_TX_NAME, radio_tx))
    flags = hil.ACTUATOR_FLAG_LOCKSTEP if lockstep else 0
    parts.append(fastmav.pack_actuators(codec, t_us, controls, hil.ACTUATOR_MODE, flags))
    return b"".join(parts)


@dataclass
class Heard:
    """What one OBC received in one datagram."""

    uav: int
    t_us: int  # the frame's HIL_SENSOR time
    gyro_z_radps: float
    radio_rx: int | None  # the RADIO_RX count that led it
    at_s: float  # the test's clock when the core sent it


@dataclass
class Driver:
    """Calls the core as :mod:`sim.process` does and keeps what it sent."""

    core: SimCore
    now_s: float = 100.0
    heard: list[Heard] = field(default_factory=list)
    feeds: list[feed.Feed] = field(default_factory=list)
    sent: list[Datagram] = field(default_factory=list)  # everything, in order
    delivered: list[tuple[int, bytes]] = field(default_factory=list)  # (core's t_us, data)

    def start(self) -> None:
        self._take(self.core.start(self.now_s))
        self.settle()

    def settle(self) -> None:
        """What is due by the clock now: between two frames the core is due at once."""
        while not self.core.done and self.core.deadline_s <= self.now_s:
            self._take(self.core.on_time(self.now_s))

    def deliver(self, data: bytes, settle: bool = True) -> None:
        """`data` arrives now; with `settle`, the process then calls what is due."""
        self.delivered.append((self.core.time_us, data))
        self._take(self.core.on_datagram(data, self.now_s))
        if settle:
            self.settle()

    def at(self, now_s: float, settle: bool = True) -> None:
        """The clock reads `now_s` (the process woke at its deadline, or a receive slice
        passed): hand the core the time; with `settle`, then what is due at once."""
        self.now_s = now_s
        self._take(self.core.on_time(now_s))
        if settle:
            self.settle()

    def _take(self, sends: list[Datagram]) -> None:
        self.sent.extend(sends)
        for dest, data in sends:
            if dest == LINK:
                self.feeds.append(feed.decode_feed(data))
                continue
            rx = None
            for pkt in fastmav.packets(data):
                mid = fastmav.message_id(pkt)
                if mid == hil.MSG_ID_NAMED_VALUE_INT:
                    named = fastmav.unpack_named_int(pkt)
                    assert named is not None and named[0] == hil.RADIO_RX_NAME
                    rx = named[1] & 0xFFFFFFFF
                elif mid == fastmav.HIL_SENSOR.msgid:
                    sensor = fastmav.unpack_hil_sensor(pkt)
                    assert sensor is not None
                    self.heard.append(Heard(dest + 1, int(sensor.time_usec), sensor.zgyro,
                                            rx, self.now_s))

    def frames_heard(self, uav: int) -> list[int]:
        return [h.t_us for h in self.heard if h.uav == uav]

    def gyro(self, uav: int) -> dict[int, float]:
        return {h.t_us: h.gyro_z_radps for h in self.heard if h.uav == uav}


# An OBC's behaviour in the event-driven runs: given (uav, frame time, clock when heard), the
# answers to send as (delay s, datagram); none for silence.
Responder = Callable[[int, int, float], list[tuple[float, bytes]]]


def run_events(driver: Driver, respond: Responder, until_s: float = 1e9) -> None:
    """Run the core to its end as the process would, with OBCs that answer what they hear
    after the delays `respond` chooses. Whenever the core is due, the datagrams that have
    arrived by then are handed over first (the process drains its socket before it calls
    the core for a deadline), so an answer with no delay is in before the frame it answers
    is integrated."""
    core = driver.core
    queue: list[tuple[float, int, bytes]] = []
    seq = 0
    seen = 0
    driver.heard.clear()
    driver._take(core.start(driver.now_s))
    while not core.done and driver.now_s < until_s:
        for h in driver.heard[seen:]:
            for delay_s, data in respond(h.uav, h.t_us, h.at_s):
                heapq.heappush(queue, (h.at_s + delay_s, seq, data))
                seq += 1
        seen = len(driver.heard)
        due_s = max(driver.now_s, core.deadline_s)
        if queue and queue[0][0] <= due_s:
            driver.now_s = max(driver.now_s, queue[0][0])
            while queue and queue[0][0] <= driver.now_s:
                driver.deliver(heapq.heappop(queue)[2], settle=False)
        elif math.isfinite(due_s):
            driver.at(due_s, settle=False)
        else:
            raise AssertionError("the core waits for nothing and nothing comes")
