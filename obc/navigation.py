"""Where the UAV is and where it is heading, between sparse fixes (paper Sec. IV).

Position and course come from GPS fixes; between fixes the course is propagated by integrating
the gyros, chi' = (q sin(phi) + r cos(phi)) / cos(theta) (level flight: chi' = r), and the
position by dead reckoning along that course at the last ground speed. Angles are the paper's:
course counter-clockwise from east (:mod:`obc.pursuit`); the body yaw rate r (NED, positive
clockwise seen from above) turns it the other way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from obc.pursuit import compass_to_paper, wrap_2pi


@dataclass(frozen=True)
class NavState:
    time_s: float
    east_m: float
    north_m: float
    alt_m: float
    course_rad: float  # paper convention: CCW from east
    ground_speed_mps: float
    course_rate_radps: float  # CCW positive
    have_fix: bool


class DeadReckoner:
    """Course and position from GPS fixes, propagated with the gyros between fixes."""

    def __init__(self) -> None:
        self._t = 0.0
        self._east = 0.0
        self._north = 0.0
        self._alt = 0.0
        self._course = 0.0
        self._speed = 0.0
        self._rate = 0.0
        self._have_fix = False
        self._last_imu_t: float | None = None

    def on_gyro(self, time_s: float, course_rate_radps: float) -> None:
        """Propagate to `time_s` with the rate measured now (CCW positive)."""
        if self._last_imu_t is not None and self._have_fix:
            dt = time_s - self._last_imu_t
            if dt > 0:
                mid = self._course + 0.5 * dt * self._rate
                self._east += self._speed * math.cos(mid) * dt
                self._north += self._speed * math.sin(mid) * dt
                self._course = wrap_2pi(self._course + dt * self._rate)
        self._rate = course_rate_radps
        self._last_imu_t = time_s
        self._t = time_s

    def on_fix(self, time_s: float, east_m: float, north_m: float, alt_m: float,
               course_compass_rad: float, ground_speed_mps: float) -> None:
        self._east, self._north, self._alt = east_m, north_m, alt_m
        self._course = compass_to_paper(course_compass_rad)
        self._speed = ground_speed_mps
        self._have_fix = True
        self._t = time_s
        self._last_imu_t = time_s  # propagate from the fix, not from the last IMU sample

    def state(self) -> NavState:
        return NavState(self._t, self._east, self._north, self._alt, self._course, self._speed,
                        self._rate, self._have_fix)
