"""What one on-board computer is told at start: who it is and what it flies.

It is written by the launcher (or given to ``swarm obc`` by hand) as JSON, and stored in the
journal's header so that ``swarm replay`` rebuilds the same core. Nothing secret goes in here
(the signing key is passed separately and never journaled).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any

from link.geo import DEFAULT_HOME


@dataclass(frozen=True)
class ObcConfig:
    sysid: int  # MAVLink system id = UAV number (1-based)
    n_uavs: int
    model: str = "unicycle"  # or "sixdof"
    home_lat_deg: float = DEFAULT_HOME.lat_deg  # local frame origin (the target's frame)
    home_lon_deg: float = DEFAULT_HOME.lon_deg
    home_alt_m: float = DEFAULT_HOME.alt_m
    cruise_speed_mps: float = 15.0
    cruise_alt_m: float = 100.0  # above home
    lockstep: bool = False
    radio_firmware: str = "802.15.4"
    radio_api_mode: int = 1
    airframe: str | None = None  # read by nothing; recorded journal headers carry it
    param_defaults: dict[str, float] = field(default_factory=dict)
    signing: bool = False  # a key is required for parameter writes and commands
    signing_epoch_us: int = 0  # signing timestamps = epoch + sim time (deterministic)
    # How fast this computer's own clock runs against sim time, in parts per million: its radio
    # schedule's period is off by that much, as a real companion computer's crystal is, so
    # that two UAVs whose broadcasts share a frame do not share it for ever.
    clock_drift_ppm: float = 0.0

    @property
    def neighbour_sysid(self) -> int:
        """The UAV this one pursues: i + 1 (mod n)."""
        return self.sysid % self.n_uavs + 1

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObcConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown OBC config keys: {', '.join(unknown)}")
        cfg = cls(**data)
        if not 1 <= cfg.sysid <= cfg.n_uavs:
            raise ValueError(f"sysid {cfg.sysid} outside 1..{cfg.n_uavs}")
        if cfg.model not in ("unicycle", "sixdof"):
            raise ValueError(f"model {cfg.model!r}: expected 'unicycle' or 'sixdof'")
        return cfg
