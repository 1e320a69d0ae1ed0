"""Autopilot gains from the trim model: successive loop closure (Beard & McLain ch. 6).

Pure formulas, no simulator import: the caller linearises the airframe (``sim.trim``) and passes
the transfer-function coefficients as a :class:`wire.plant.PlantModel` with the airframe's
surface limits.

Loops and the design rules used (inner loops first, each outer loop a factor slower):

* roll (PD + small I, rate from the gyro):  phi/delta_a = a_phi2 / (s (s + a_phi1)).
  ``kp = delta_a_max / e_phi_max`` (the roll error that just saturates the ailerons, book
  eq. 6.7), ``wn = sqrt(kp a_phi2)``, ``kd = (2 zeta wn - a_phi1) / a_phi2``, ``ki = kp wn / ratio``
  (a PI zero a decade or more below the loop, so a steady turn holds its bank without error).
* course: the paper's law ``phi_c = atan(HKp chi_e - HKd chi_dot)``, ``HKp = V k / g`` with the
  pursuit gain k a live parameter; nothing to design but HKd (default 0: any HKd > 0 lowers the
  steady turn rate to ``k phi_i / (1 + g HKd / V)``); a slow integrator of the turn-rate error
  (``turn_ki``, limited to ``turn_imax_rps``) trims the bank so the steady rate is the demand.
* pitch (PD, rate from the gyro): theta/delta_e = a_theta3 / (s^2 + a_theta1 s + a_theta2).
  ``kp = sign(a_theta3) delta_e_max / e_theta_max``, ``wn = sqrt(a_theta2 + kp a_theta3)``,
  ``kd = (2 zeta wn - a_theta1) / a_theta3``; DC gain ``K = kp a_theta3 / wn^2``.
* altitude (PI on pitch): h/theta_c ~ K Va / s; ``wn_h = wn_theta / W_h``,
  ``kp = 2 zeta wn_h / (K Va)``, ``ki = wn_h^2 / (K Va)``; the altitude zone is the error at which
  the pitch command saturates, ``theta_max / kp``.
* airspeed (PI on throttle): Va/delta_t = a_V2 / (s + a_V1); ``kp = (2 zeta wn - a_V1) / a_V2``,
  ``ki = wn^2 / a_V2``.
* yaw damper (airframes with a rudder): washout ``delta_r = kr s/(s + p_wo) r`` adding
  ``extra`` rad/s of yaw-rate damping: ``kr = -extra / a_r2``.

Available surface authority accounts for elevons: each elevon carries ``delta_e +- delta_a``, so
at the trim elevator the roll (and the nose-up pitch) authority is what is left of the throw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wire.plant import PlantModel


@dataclass(frozen=True)
class SurfaceLimits:
    aileron_max_rad: float
    elevator_max_rad: float
    rudder_max_rad: float = 0.0  # 0: no rudder
    elevon_max_rad: float = 0.0  # > 0: elevons


@dataclass(frozen=True)
class DesignChoices:
    roll_error_max_rad: float = math.radians(15.0)
    roll_zeta: float = 0.9
    roll_wn_rps: float | None = None  # None: from the saturation rule
    roll_max_rad: float = math.radians(30.0)
    roll_integrator_ratio: float = 20.0  # PI zero at wn_phi / ratio (inf: no integrator)
    pitch_error_max_rad: float = math.radians(10.0)
    pitch_zeta: float = 0.707
    pitch_wn_rps: float | None = None  # None: from the saturation rule
    pitch_max_rad: float = math.radians(15.0)
    altitude_bandwidth_ratio: float = 50.0  # W_h
    altitude_zeta: float = 0.9
    altitude_wn_rps: float | None = None  # None: wn_theta / W_h
    airspeed_wn_rps: float = 1.0
    airspeed_zeta: float = 1.0
    course_hkd_s: float = 0.0
    turn_ki: float = 0.2  # 1/s: turn-rate integrator (time constant 5 s)
    turn_imax_rps: float = 0.05
    yaw_damping_extra_rps: float = 5.0
    yaw_washout_rps: float = 0.45


@dataclass(frozen=True)
class Gains:
    """Everything the autopilot's parameter table needs, plus design figures for reports."""

    roll_kp: float
    roll_ki: float
    roll_kd: float
    roll_max_rad: float
    course_hkd_s: float
    turn_ki: float
    turn_imax_rps: float
    pitch_kp: float
    pitch_kd: float
    pitch_max_rad: float
    theta_trim_rad: float
    elevator_trim_rad: float
    altitude_kp: float
    altitude_ki: float
    altitude_zone_m: float
    airspeed_kp: float
    airspeed_ki: float
    throttle_trim: float
    yaw_damper_kr: float
    yaw_washout_rps: float
    aileron_max_rad: float
    elevator_max_rad: float
    rudder_max_rad: float
    # design figures
    roll_wn_rps: float
    pitch_wn_rps: float
    pitch_dc_gain: float
    altitude_wn_rps: float
    airspeed_wn_rps: float


def _authority(limits: SurfaceLimits, trim_de: float) -> tuple[float, float]:
    """(roll, nose-up pitch) deflection available around the trim elevator."""
    da = limits.aileron_max_rad
    de = limits.elevator_max_rad - abs(trim_de)
    if limits.elevon_max_rad > 0.0:
        da = min(da, limits.elevon_max_rad - abs(trim_de))
        de = min(de, limits.elevon_max_rad - abs(trim_de))
    if da <= 0.0 or de <= 0.0:
        raise ValueError(
            f"trim elevator {math.degrees(trim_de):.1f} deg leaves no control authority"
        )
    return da, de


def design_gains(
    plant: PlantModel, limits: SurfaceLimits, choices: DesignChoices | None = None
) -> Gains:
    """Successive-loop-closure gains for `plant` (see the module docstring for the rules)."""
    ch = choices or DesignChoices()
    p = plant
    da_max, de_max = _authority(limits, p.delta_e_trim)

    # roll
    if ch.roll_wn_rps is None:
        roll_kp = da_max / ch.roll_error_max_rad * math.copysign(1.0, p.a_phi2)
        roll_wn = math.sqrt(roll_kp * p.a_phi2)
    else:
        roll_wn = ch.roll_wn_rps
        roll_kp = roll_wn**2 / p.a_phi2
    roll_kd = (2.0 * ch.roll_zeta * roll_wn - p.a_phi1) / p.a_phi2
    roll_ki = roll_kp * roll_wn / ch.roll_integrator_ratio

    # pitch
    if ch.pitch_wn_rps is None:
        pitch_kp = math.copysign(de_max / ch.pitch_error_max_rad, p.a_theta3)
        pitch_wn = math.sqrt(p.a_theta2 + pitch_kp * p.a_theta3)
    else:
        pitch_wn = ch.pitch_wn_rps
        pitch_kp = (pitch_wn**2 - p.a_theta2) / p.a_theta3
    pitch_kd = (2.0 * ch.pitch_zeta * pitch_wn - p.a_theta1) / p.a_theta3
    k_dc = pitch_kp * p.a_theta3 / (p.a_theta2 + pitch_kp * p.a_theta3)
    if k_dc <= 0.0:
        raise ValueError(f"pitch loop DC gain {k_dc:.3f} <= 0: choose a higher pitch wn")

    # altitude
    alt_wn = ch.altitude_wn_rps or pitch_wn / ch.altitude_bandwidth_ratio
    alt_kp = 2.0 * ch.altitude_zeta * alt_wn / (k_dc * p.va_trim)
    alt_ki = alt_wn**2 / (k_dc * p.va_trim)

    # airspeed with throttle
    spd_kp = (2.0 * ch.airspeed_zeta * ch.airspeed_wn_rps - p.a_V1) / p.a_V2
    spd_ki = ch.airspeed_wn_rps**2 / p.a_V2

    # yaw damper
    kr = 0.0
    if limits.rudder_max_rad > 0.0 and p.a_r2 != 0.0:
        kr = -ch.yaw_damping_extra_rps / p.a_r2

    return Gains(
        roll_kp=roll_kp, roll_ki=roll_ki, roll_kd=roll_kd, roll_max_rad=ch.roll_max_rad,
        course_hkd_s=ch.course_hkd_s, turn_ki=ch.turn_ki, turn_imax_rps=ch.turn_imax_rps,
        pitch_kp=pitch_kp, pitch_kd=pitch_kd, pitch_max_rad=ch.pitch_max_rad,
        theta_trim_rad=p.theta_trim, elevator_trim_rad=p.delta_e_trim,
        altitude_kp=alt_kp, altitude_ki=alt_ki, altitude_zone_m=ch.pitch_max_rad / alt_kp,
        airspeed_kp=spd_kp, airspeed_ki=spd_ki, throttle_trim=p.delta_t_trim,
        yaw_damper_kr=kr, yaw_washout_rps=ch.yaw_washout_rps,
        aileron_max_rad=limits.aileron_max_rad, elevator_max_rad=limits.elevator_max_rad,
        rudder_max_rad=limits.rudder_max_rad,
        roll_wn_rps=roll_wn, pitch_wn_rps=pitch_wn, pitch_dc_gain=k_dc,
        altitude_wn_rps=alt_wn, airspeed_wn_rps=ch.airspeed_wn_rps,
    )
