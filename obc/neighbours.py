"""What this UAV knows of the others: their latest broadcasts, extrapolated to now.

A broadcast is extrapolated along a coordinated turn: at its own velocity, turning at the rate
its course changed between its last two broadcasts. UAVs of a formation circle the target, so a
straight line would cut inside the circle by about V w t^2 / 2 (7 m after 2 s at 15 m/s on a
65 m circle); the arc follows it.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

MAX_TURN_RATE_RADPS = 1.0  # beyond any fixed-wing's sustained turn: a rate above is a glitch
TURN_RATE_MAX_GAP_S = 3.0  # broadcasts further apart than this say nothing of the turn now


@dataclass(frozen=True)
class Broadcast:
    """One UAV's own state as it broadcast it (GLOBAL_POSITION_INT, local frame)."""

    sysid: int
    stamp_s: float  # the sender's sim time of the state (time_boot_ms)
    east_m: float
    north_m: float
    alt_m: float
    v_east_mps: float
    v_north_mps: float
    received_s: float  # our sim time when it arrived
    rssi_dbm: float | None = None


@dataclass(frozen=True)
class Estimate:
    east_m: float
    north_m: float
    age_s: float


def _course_rad(b: Broadcast) -> float | None:
    """Direction of the velocity, counter-clockwise from east; None when (nearly) still."""
    if math.hypot(b.v_east_mps, b.v_north_mps) < 0.5:
        return None
    return math.atan2(b.v_north_mps, b.v_east_mps)


def turn_rate_radps(old: Broadcast, new: Broadcast) -> float:
    """Counter-clockwise rate of the course between two broadcasts of one UAV (0 if unknown)."""
    gap = new.stamp_s - old.stamp_s
    c0, c1 = _course_rad(old), _course_rad(new)
    if c0 is None or c1 is None or not 0.0 < gap <= TURN_RATE_MAX_GAP_S:
        return 0.0
    rate = math.remainder(c1 - c0, 2.0 * math.pi) / gap
    return max(-MAX_TURN_RATE_RADPS, min(MAX_TURN_RATE_RADPS, rate))


def arc_offset_m(v_east_mps: float, v_north_mps: float, rate_radps: float,
                 dt_s: float) -> tuple[float, float]:
    """Displacement over `dt_s` at constant speed, the velocity turning at `rate_radps`."""
    v = complex(v_east_mps, v_north_mps)
    turn = rate_radps * dt_s
    if abs(turn) < 1e-6:
        return (v * dt_s).real, (v * dt_s).imag
    d = v * (cmath.exp(1j * turn) - 1.0) / (1j * rate_radps)
    return d.real, d.imag


class NeighbourTable:
    def __init__(self) -> None:
        self._latest: dict[int, Broadcast] = {}
        self._turn_radps: dict[int, float] = {}
        self._payloads: dict[int, tuple[float, tuple[float, ...]]] = {}  # sysid: (stamp_s, values)

    def update_payload(self, sysid: int, stamp_s: float, values: tuple[float, ...]) -> None:
        """A control law's broadcast payload from UAV `sysid` (the newest stamp wins)."""
        old = self._payloads.get(sysid)
        if old is None or stamp_s >= old[0]:
            self._payloads[sysid] = (stamp_s, values)

    def payload(self, sysid: int) -> tuple[float, tuple[float, ...]] | None:
        """(stamp_s, values) of the last payload heard from `sysid`."""
        return self._payloads.get(sysid)

    def update(self, b: Broadcast) -> None:
        old = self._latest.get(b.sysid)
        if old is None or b.stamp_s >= old.stamp_s:  # out-of-order packets never go back
            self._latest[b.sysid] = b
            self._turn_radps[b.sysid] = 0.0 if old is None else turn_rate_radps(old, b)

    def get(self, sysid: int) -> Broadcast | None:
        return self._latest.get(sysid)

    def estimate(self, sysid: int, now_s: float, max_age_s: float) -> Estimate | None:
        """The neighbour's position extrapolated to `now_s`; None when silent too long."""
        b = self._latest.get(sysid)
        if b is None:
            return None
        age = now_s - b.stamp_s
        if age > max_age_s:
            return None
        east, north = self.extrapolated(b, age)
        return Estimate(east, north, age)

    def extrapolated(self, b: Broadcast, age_s: float) -> tuple[float, float]:
        """(east_m, north_m) of broadcast `b` carried `age_s` forward along its turn."""
        de, dn = arc_offset_m(b.v_east_mps, b.v_north_mps, self._turn_radps[b.sysid],
                              max(0.0, age_s))
        return b.east_m + de, b.north_m + dn

    def all(self) -> list[Broadcast]:
        return [self._latest[k] for k in sorted(self._latest)]
