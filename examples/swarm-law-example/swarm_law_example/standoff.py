"""A standoff circle about the target on a Lyapunov guidance vector field.

The field of Lawrence, Frew and Pisano ("Lyapunov vector fields for autonomous unmanned aircraft
flight control", J. Guidance, Control, and Dynamics 31(5), 2008), as Frew, Lawrence and Morris
fly it for standoff tracking (JGCD 31(2), 2008): at range r from the target and phase theta
(CCW from east), the desired ground velocity of speed V is

    v_r = -V (r^2 - r_d^2) / (r^2 + r_d^2),   v_theta = s V 2 r r_d / (r^2 + r_d^2)

(s = +1 counter-clockwise, -1 clockwise). It has speed V everywhere, and its direction is
``chi_d = theta + s alpha(r)`` with ``alpha = 2 atan(r / r_d)`` from the outward radial:
straight out at the target, tangent on the circle, straight in far away. Along the field
``W = (r^2 - r_d^2)^2`` decreases, ``W_dot = -4 V r (r^2 - r_d^2)^2 / (r^2 + r_d^2)``, so every
path but the one at the target converges to the circle r = r_d.

The command turns the ground course onto the field, with the field's own turn along the actual
ground velocity as feed-forward (``r_dot = V_g cos(chi - theta)``, ``theta_dot = V_g sin(chi -
theta) / r``):

    omega = theta_dot + s (2 r_d / (r^2 + r_d^2)) r_dot + k wrap(chi_d - chi),

bounded by EX_RATE_MAX. On the circle, on course, omega = s V_g / r_d for the ground speed
flown, so steady wind (|w| < airspeed) enters through the ground velocity and needs no estimate:
the circle stays fixed to the ground.

Each UAV flies its circle alone (the law reads no neighbour); it needs the target's position,
which the scenario gives the UAVs. Modes: ``pursuit`` (on the field), ``hold`` (no target
position, or no ground course to steer by: keep the last course rate).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar

from obc.laws.base import LawBase, LawContext, LawInputs, LawOutput, Prediction
from obc.params import ParamSpec
from wire.modes import HOLD, PURSUIT

MIN_GROUND_SPEED_MPS = 1.0  # slower: no ground course to steer by, hold
AT_TARGET_M = 1.0  # closer: the field points out in every direction, fly straight
RANGE_NAME = "EX_RANGE"  # NAMED_VALUE_FLOAT: range from the target, m
COURSE_ERROR_NAME = "EX_CRS_ERR"  # NAMED_VALUE_FLOAT: chi_d - chi, deg


def course_rate(dx_m: float, dy_m: float, course_rad: float, ground_speed_mps: float,
                radius_m: float, s: float, gain_per_s: float) -> tuple[float, float]:
    """The unbounded command and the course error.

    Parameters
    ----------
    dx_m, dy_m
        Position relative to the target, east and north, m.
    course_rad
        Ground course, CCW from east, rad.
    ground_speed_mps
        Ground speed, m/s.
    radius_m
        Standoff radius r_d, m.
    s
        +1 counter-clockwise, -1 clockwise.
    gain_per_s
        Course gain k, 1/s.

    Returns
    -------
    (course rate rad/s CCW positive, course error chi_d - chi rad in [-pi, pi]).
    """
    r = math.hypot(dx_m, dy_m)
    if r < AT_TARGET_M:
        return 0.0, 0.0
    theta = math.atan2(dy_m, dx_m)
    error = math.remainder(theta + s * 2.0 * math.atan(r / radius_m) - course_rad, 2.0 * math.pi)
    off = course_rad - theta
    r_dot = ground_speed_mps * math.cos(off)
    theta_dot = ground_speed_mps * math.sin(off) / r
    turn = theta_dot + s * 2.0 * radius_m / (r * r + radius_m * radius_m) * r_dot
    return turn + gain_per_s * error, error


class LyapunovStandoff(LawBase):
    name: ClassVar[str] = "lyapunov-standoff"
    summary: ClassVar[str] = ("a standoff circle of radius EX_RADIUS about the target on a "
                              "Lyapunov guidance vector field (Lawrence, Frew & Pisano 2008)")
    params: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("EX_RADIUS", 80.0, "m", 20.0, 2000.0, "standoff radius r_d about the target"),
        ParamSpec("EX_GAIN", 0.5, "1/s", 0.0, 5.0,
                  "course gain k: course rate per rad of course error from the field"),
        ParamSpec("EX_CW", 0.0, "", 0.0, 1.0, "direction: 0 counter-clockwise, 1 clockwise",
                  integer=True),
        ParamSpec("EX_RATE_MAX", 0.5, "rad/s", 0.05, 2.0, "bound of the course-rate command"),
        ParamSpec("EX_RATE_HZ", 10.0, "Hz", 0.5, 50.0, "update rate of the law"),
    )
    rate_param: ClassVar[str] = "EX_RATE_HZ"
    needs_target_position: ClassVar[bool] = True

    def listens_to(self, ctx: LawContext, params: Mapping[str, float]) -> frozenset[int]:
        return frozenset()

    def initial_state(self, ctx: LawContext) -> float:
        return 0.0  # the last course rate, rad/s

    def idle_telemetry(self, params: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        return ((RANGE_NAME, 0.0), (COURSE_ERROR_NAME, 0.0))

    def update(self, inputs: LawInputs, params: Mapping[str, float], state: float
               ) -> tuple[LawOutput, float]:
        own, target = inputs.own, inputs.target.position
        if target is None or own.ground_speed_mps < MIN_GROUND_SPEED_MPS:
            return LawOutput(HOLD, state, telemetry=self.idle_telemetry(params)), state
        dx, dy = own.east_m - target[0], own.north_m - target[1]
        s = -1.0 if params["EX_CW"] >= 0.5 else 1.0
        omega, error = course_rate(dx, dy, own.course_rad, own.ground_speed_mps,
                                   params["EX_RADIUS"], s, params["EX_GAIN"])
        bound = params["EX_RATE_MAX"]
        omega = max(-bound, min(bound, omega))
        telemetry = ((RANGE_NAME, math.hypot(dx, dy)), (COURSE_ERROR_NAME, math.degrees(error)))
        return LawOutput(PURSUIT, omega, telemetry=telemetry), omega

    def predicted(self, n_uavs: int, params: Mapping[str, float] | list[Mapping[str, float]]
                  ) -> Prediction | None:
        per_uav = list(params) if isinstance(params, list) else [params]
        radii = {p["EX_RADIUS"] for p in per_uav}
        if len(radii) != 1:
            return None  # UAVs on different circles: no formation to predict
        return Prediction(radii.pop())  # a common circle; the law does not space the UAVs
