"""Flight control for the 6-DOF airframe: estimator and successive-loop-closure autopilot.

The paper's law's virtual-leader bearing phi_i (held between 1 Hz updates) becomes the
autopilot's lateral command (chi_c = chi + phi_i, paper Sec. IV); a law that gives a course
rate instead has it flown as a coordinated turn at that rate. Airspeed and altitude are held
at the scenario's cruise values unless the law sets them. The estimator propagates course
between GPS fixes with chi' = (q sin(phi) + r cos(phi)) / cos(theta), as the paper does.
"""

from __future__ import annotations

import dataclasses
import math

from obc.autopilot import PURSUIT_GAIN_PARAM, Autopilot
from obc.autopilot import Command as AutopilotCommand
from obc.config import ObcConfig
from obc.estimator import Estimate, Estimator, EstimatorConfig, GpsFix
from obc.laws.base import LawOutput
from obc.navigation import NavState
from obc.params import ParamTable
from obc.pursuit import compass_to_paper, wrap_pi
from wire import geo, hil
from wire.fastmav import HilSensor


class FixedWingFlight:
    def __init__(self, config: ObcConfig, params: ParamTable, home: geo.GeoOrigin) -> None:
        self._cruise_speed = config.cruise_speed_mps
        self._cruise_alt = config.cruise_alt_m
        self._estimator = Estimator(EstimatorConfig(home=home))
        # The course loop's gain is the paper's k; a law without it commands turn rates.
        self._flies_bearings = PURSUIT_GAIN_PARAM in params
        self._autopilot = Autopilot(params, PURSUIT_GAIN_PARAM if self._flies_bearings else None)
        self._est: Estimate | None = None

    def on_imu(self, time_s: float, s: HilSensor) -> None:
        self._est = self._estimator.update(time_s, s)

    def on_gps(self, fix: GpsFix) -> None:
        self._estimator.update_gps(fix)

    def nav(self) -> NavState:
        e = self._est
        if e is None:
            return NavState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False)
        # The estimator's course is compass (NED); the pursuit law's is the paper's.
        return NavState(e.t_s, e.pe, e.pn, e.h, compass_to_paper(e.chi % (2 * math.pi)), e.vg,
                        -e.chi_dot, e.gps_ok)

    def crab_rad(self) -> float:
        """Course minus nose heading (compass), i.e. the paper-frame nose minus course."""
        if self._est is None or not self._est.gps_ok:
            return 0.0
        return wrap_pi(self._est.chi - self._est.psi)

    def airspeed_mps(self) -> float:
        return 0.0 if self._est is None else self._est.va

    def attitude(self) -> tuple[float, float]:
        return (0.0, 0.0) if self._est is None else (self._est.phi, self._est.theta)

    def controls(self, time_s: float, command: LawOutput | None) -> list[float]:
        out = [0.0] * hil.N_CONTROLS
        if self._est is None:
            return out
        # The autopilot turns right for a positive bearing or rate (NED); the laws' turn left.
        speed, alt = self._cruise_speed, self._cruise_alt
        if command is None:  # before the law's first update: straight on
            ap_cmd = AutopilotCommand(speed, alt, 0.0) if self._flies_bearings \
                else AutopilotCommand(speed, alt, turn_rate_radps=0.0)
        elif command.bearing_rad is not None:
            ap_cmd = AutopilotCommand(speed, alt, -command.bearing_rad)
        else:
            ap_cmd = AutopilotCommand(speed, alt, turn_rate_radps=-command.course_rate_radps)
        if command is not None and (command.airspeed_mps is not None
                                    or command.altitude_m is not None):
            ap_cmd = dataclasses.replace(
                ap_cmd, airspeed_mps=command.airspeed_mps or speed,
                altitude_m=alt if command.altitude_m is None else command.altitude_m)
        u = self._autopilot.update(time_s, self._est, ap_cmd)
        out[hil.CH_AILERON] = u.aileron
        out[hil.CH_ELEVATOR] = u.elevator
        out[hil.CH_RUDDER] = u.rudder
        out[hil.CH_THROTTLE] = u.throttle
        return out
