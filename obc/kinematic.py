"""Flight control for the kinematic airframe: the turn rate *is* the actuator command.

The sim's unicycle turns at the commanded rate; this side estimates course and position from
GPS fixes and the yaw gyro, and sends the law's course rate (the paper's omega = k * phi) on
the turn-rate channel (see :mod:`wire.hil`), held between the law's updates as the paper's
1 Hz implementation does.
"""

from __future__ import annotations

import math

from obc.estimator import GpsFix
from obc.laws.base import LawOutput
from obc.navigation import DeadReckoner, NavState
from wire import geo, hil
from wire.fastmav import HilSensor

GRAVITY_MPS2 = 9.80665
SEA_LEVEL_DENSITY = 1.225  # kg/m^3: the airspeed shown is an indicated airspeed


class KinematicFlight:
    def __init__(self, home: geo.GeoOrigin) -> None:
        self._home = home
        self._nav = DeadReckoner()
        self._airspeed_mps = 0.0

    def on_imu(self, time_s: float, sensor: HilSensor) -> None:
        # Level flight: the course turns against the body yaw rate r (NED, clockwise positive).
        self._nav.on_gyro(time_s, -float(sensor.zgyro))
        if sensor.diff_pressure > 0:
            self._airspeed_mps = math.sqrt(2.0 * float(sensor.diff_pressure) * 100.0
                                           / SEA_LEVEL_DENSITY)

    def on_gps(self, fix: GpsFix) -> None:
        north, east, down = geo.geodetic_to_ned(self._home, fix.lat_deg, fix.lon_deg, fix.alt_m)
        course = math.atan2(fix.ve_mps, fix.vn_mps) % (2.0 * math.pi)
        self._nav.on_fix(fix.t_s, east, north, -down, course, math.hypot(fix.vn_mps, fix.ve_mps))

    def nav(self) -> NavState:
        return self._nav.state()

    def crab_rad(self) -> float:
        """Course minus nose heading: the unicycle flies where it points."""
        return 0.0

    def airspeed_mps(self) -> float:
        return self._airspeed_mps

    def attitude(self) -> tuple[float, float]:
        """(roll, pitch) in rad: the bank a coordinated turn at this rate would need."""
        st = self._nav.state()
        return math.atan(st.ground_speed_mps * st.course_rate_radps / GRAVITY_MPS2), 0.0

    def controls(self, time_s: float, command: LawOutput | None) -> list[float]:
        del time_s
        out = [0.0] * hil.N_CONTROLS
        if command is not None:
            out[hil.CH_TURN_RATE] = max(-1.0, min(1.0, command.course_rate_radps
                                                   / hil.TURN_RATE_FULL_SCALE_RADPS))
        return out
