"""What the flight-dynamics process is told at start (JSON, written by the launcher)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any

from link.geo import DEFAULT_HOME


@dataclass(frozen=True)
class SimConfig:
    n: int
    model: str  # "unicycle" or "sixdof"
    duration_s: float
    initial: list[list[float]]  # per UAV: east_m, north_m, compass heading rad
    speed_mps: float
    altitude_m: float
    target_en_m: list[float]
    sees_target: list[bool]
    step_s: float = 0.002
    imu_rate_hz: float = 50.0
    gps_rate_hz: float = 5.0
    vision_rate_hz: float = 1.0
    truth_rate_hz: float = 5.0
    vision_range_m: float | None = None
    vision_ranging: bool = False
    home_lat_deg: float = DEFAULT_HOME.lat_deg
    home_lon_deg: float = DEFAULT_HOME.lon_deg
    home_alt_m: float = DEFAULT_HOME.alt_m
    seed: int = 0
    lockstep: bool = True
    speed_factor: float = 1.0  # realtime pacing: sim seconds per wall second
    lockstep_timeout_s: float = 2.0
    first_frame_timeout_s: float = 20.0
    host: str = "127.0.0.1"
    sim_port: int = 14560
    obc_host: str = "127.0.0.1"
    obc_hil_base: int = 14600
    link_feed: str | None = None  # "host:port" of the radio network's feed, None = no radio
    link_nodes: int = 0  # radios in the network (UAVs first, then the ground station)
    run_dir: str | None = None  # truth.csv (and live tlogs) go here
    tlog: bool = False  # live tlogs of the sim <-> OBC traffic (swarm tlog writes them later)
    status_rate_hz: float = 2.0  # status lines on stdout, wall time
    sensors: dict[str, Any] = field(default_factory=dict)  # sensor model settings
    airframe: str | None = None
    wind: dict[str, Any] = field(default_factory=dict)

    @property
    def frame_period_us(self) -> int:
        return int(round(1e6 / self.imu_rate_hz))

    @property
    def steps_per_frame(self) -> int:
        return int(round(1.0 / (self.imu_rate_hz * self.step_s)))

    def frames_per(self, rate_hz: float) -> int:
        return max(1, int(round(self.imu_rate_hz / rate_hz)))

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SimConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown sim config keys: {', '.join(unknown)}")
        return cls(**data)
