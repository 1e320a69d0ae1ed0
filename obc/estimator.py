"""State estimation of one UAV from HIL_SENSOR-like frames and GPS fixes (pure Python).

* attitude: a Mahony complementary filter on the quaternion, with gyro-bias estimation. The
  accelerometer gives the gravity direction once the kinematic acceleration of steady flight,
  omega x v, is removed (centripetal compensation; v is the last fix's ground velocity turned
  to the propagated course and rotated into body axes, or (Va, 0, 0) before the first fix);
  the magnetometer corrects the heading only (its error is applied about the down axis, so it
  cannot tilt the roll/pitch estimate).
* altitude above home: barometric pressure altitude minus the home altitude, low-passed.
* airspeed: sqrt(2 dp / density) with density = p / (R T) from the static pressure and temperature,
  low-passed.
* course: set from each GPS fix (atan2(ve, vn)) and propagated in between with the paper's
  ``chi_dot = (q sin(phi) + r cos(phi)) / cos(theta)``; ``chi_dot`` is exposed for HKd.
* position: the last fix extrapolated with its velocity.

Deterministic: time is an argument (seconds, the sim's clock); nothing here reads a clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wire.fastmav import HilSensor
from wire.geo import GeoOrigin, geodetic_to_ned

GAS_CONSTANT_AIR = 287.05287  # J/(kg K)


@dataclass(frozen=True)
class EstimatorConfig:
    home: GeoOrigin
    mag_declination_rad: float = 0.0
    attitude_kp: float = 0.3  # Mahony proportional gain (rad/s per unit vector error)
    attitude_ki: float = 0.05  # gyro-bias integral gain (rad/s^2 per unit error)
    heading_weight: float = 0.5  # magnetometer heading error weight (per rad)
    altitude_tau_s: float = 0.3
    airspeed_tau_s: float = 0.2
    min_course_speed_mps: float = 2.0  # below this a fix does not set the course


@dataclass(frozen=True, slots=True)
class GpsFix:
    """One HIL_GPS in SI units: position at `t_s` (the fix's time of validity)."""

    t_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float  # MSL
    vn_mps: float
    ve_mps: float
    vd_mps: float


@dataclass(frozen=True, slots=True)
class Estimate:
    t_s: float
    phi: float  # rad
    theta: float
    psi: float
    p: float  # rad/s, bias-corrected
    q: float
    r: float
    va: float  # m/s
    h: float  # m above home
    chi: float  # rad, course over ground
    chi_dot: float  # rad/s
    vg: float  # m/s, ground speed (last fix)
    pn: float  # m north of home
    pe: float  # m east of home
    gps_ok: bool


def wrap_pi(angle_rad: float) -> float:
    """A scalar angle mapped to [-pi, pi] rad (one modulo: the per-frame code's wrap; arrays
    and the pursuit law use :func:`obc.pursuit.wrap_pi`)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class Estimator:
    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        self._q0 = 1.0
        self._q1 = self._q2 = self._q3 = 0.0
        self._bx = self._by = self._bz = 0.0
        self._t: float | None = None
        self._h = 0.0
        self._va = 0.0
        self._chi = 0.0
        self._chi_dot = 0.0
        self._fix: GpsFix | None = None
        self._fix_ned = (0.0, 0.0)
        self._last: Estimate | None = None

    @property
    def estimate(self) -> Estimate | None:
        """The latest estimate (None before the first sensor frame)."""
        return self._last

    # -- GPS --------------------------------------------------------------------------------
    def update_gps(self, fix: GpsFix) -> None:
        """Take a fix (call before the next :meth:`update` that should use it)."""
        n, e, _ = geodetic_to_ned(self.config.home, fix.lat_deg, fix.lon_deg, fix.alt_m)
        self._fix = fix
        self._fix_ned = (n, e)
        if math.hypot(fix.vn_mps, fix.ve_mps) >= self.config.min_course_speed_mps:
            # the course at the last processed frame: the next update propagates it from there
            age = 0.0 if self._t is None else self._t - fix.t_s
            self._chi = wrap_pi(math.atan2(fix.ve_mps, fix.vn_mps) + self._chi_dot * age)

    # -- IMU + air data -------------------------------------------------------------------
    def _init_attitude(self, s: HilSensor, va: float) -> None:
        # gravity direction from the accelerometer, less the turn's omega x (Va, 0, 0)
        gy = s.zgyro * va - s.yacc
        gz = -s.ygyro * va - s.zacc
        phi = math.atan2(gy, gz)
        theta = math.atan2(s.xacc, math.hypot(gy, gz))
        psi = self._mag_heading(s, phi, theta)
        cp, sp = math.cos(0.5 * phi), math.sin(0.5 * phi)
        ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
        cs, ss = math.cos(0.5 * psi), math.sin(0.5 * psi)
        self._q0 = cs * ct * cp + ss * st * sp
        self._q1 = cs * ct * sp - ss * st * cp
        self._q2 = cs * st * cp + ss * ct * sp
        self._q3 = ss * ct * cp - cs * st * sp
        if self._fix is None:
            self._chi = psi

    def _mag_heading(self, s: HilSensor, phi: float, theta: float) -> float:
        cp, sp = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        mx = s.xmag * ct + s.ymag * sp * st + s.zmag * cp * st
        my = s.ymag * cp - s.zmag * sp
        return math.atan2(-my, mx) + self.config.mag_declination_rad

    def update(self, t_s: float, s: HilSensor) -> Estimate:
        """Process one HIL_SENSOR (MAVLink units: hPa, degC) taken at `t_s`; the new estimate."""
        cfg = self.config
        h_meas = s.pressure_alt - cfg.home.alt_m
        density_kgpm3 = s.abs_pressure * 100.0 / (GAS_CONSTANT_AIR
                                                      * (s.temperature + 273.15))
        va_meas = math.sqrt(2.0 * max(s.diff_pressure, 0.0) * 100.0 / density_kgpm3)
        if self._t is None:
            self._init_attitude(s, va_meas)
            self._h = h_meas
            self._va = va_meas
            dt = 0.0
        else:
            dt = t_s - self._t
        self._t = t_s
        if dt > 0.0:
            self._h += (h_meas - self._h) * dt / (cfg.altitude_tau_s + dt)
            self._va += (va_meas - self._va) * dt / (cfg.airspeed_tau_s + dt)

        q0, q1, q2, q3 = self._q0, self._q1, self._q2, self._q3
        gx = s.xgyro - self._bx
        gy = s.ygyro - self._by
        gz = s.zgyro - self._bz
        # rotation body -> NED (rows), for the GPS velocity in body axes and the down axis
        r11 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
        r12 = 2.0 * (q1 * q2 - q0 * q3)
        r13 = 2.0 * (q1 * q3 + q0 * q2)
        r21 = 2.0 * (q1 * q2 + q0 * q3)
        r22 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
        r23 = 2.0 * (q2 * q3 - q0 * q1)
        r31 = 2.0 * (q1 * q3 - q0 * q2)
        r32 = 2.0 * (q2 * q3 + q0 * q1)
        r33 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
        if dt > 0.0:
            fix = self._fix
            if fix is not None:
                # the fix's ground velocity turned to the propagated course (a fix is up to
                # one GPS period plus its latency old, and the velocity turns with the UAV)
                vg = math.hypot(fix.vn_mps, fix.ve_mps)
                vn, ve, vd = vg * math.cos(self._chi), vg * math.sin(self._chi), fix.vd_mps
                u = r11 * vn + r21 * ve + r31 * vd
                v = r12 * vn + r22 * ve + r32 * vd
                w = r13 * vn + r23 * ve + r33 * vd
            else:
                u, v, w = self._va, 0.0, 0.0
            # gravity in body axes = omega x v - specific force (steady flight)
            dmx = gy * w - gz * v - s.xacc
            dmy = gz * u - gx * w - s.yacc
            dmz = gx * v - gy * u - s.zacc
            norm = math.sqrt(dmx * dmx + dmy * dmy + dmz * dmz)
            ex = ey = ez = 0.0
            if norm > 1e-6:
                dmx /= norm
                dmy /= norm
                dmz /= norm
                # measured x estimated down direction
                ex = dmy * r33 - dmz * r32
                ey = dmz * r31 - dmx * r33
                ez = dmx * r32 - dmy * r31
            phi = math.atan2(r32, r33)
            theta = -math.asin(max(-1.0, min(1.0, r31)))
            e_psi = wrap_pi(self._mag_heading(s, phi, theta) - math.atan2(r21, r11))
            e_psi *= cfg.heading_weight
            ex += e_psi * r31
            ey += e_psi * r32
            ez += e_psi * r33
            ki_dt = cfg.attitude_ki * dt
            self._bx -= ki_dt * ex
            self._by -= ki_dt * ey
            self._bz -= ki_dt * ez
            wx = gx + cfg.attitude_kp * ex
            wy = gy + cfg.attitude_kp * ey
            wz = gz + cfg.attitude_kp * ez
            hdt = 0.5 * dt
            q0, q1, q2, q3 = (
                q0 + hdt * (-wx * q1 - wy * q2 - wz * q3),
                q1 + hdt * (wx * q0 + wz * q2 - wy * q3),
                q2 + hdt * (wy * q0 - wz * q1 + wx * q3),
                q3 + hdt * (wz * q0 + wy * q1 - wx * q2),
            )
            n = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
            q0, q1, q2, q3 = q0 * n, q1 * n, q2 * n, q3 * n
            self._q0, self._q1, self._q2, self._q3 = q0, q1, q2, q3
            # course between fixes: the paper's heading-rate propagation
            self._chi = wrap_pi(self._chi + self._chi_dot * dt)

        phi = math.atan2(2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)
        theta = -math.asin(max(-1.0, min(1.0, 2.0 * (q1 * q3 - q0 * q2))))
        psi = math.atan2(2.0 * (q1 * q2 + q0 * q3), q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3)
        cp = math.cos(phi)
        sp = math.sin(phi)
        self._chi_dot = (gy * sp + gz * cp) / math.cos(theta)
        fix = self._fix
        if fix is not None:
            age = t_s - fix.t_s
            pn = self._fix_ned[0] + fix.vn_mps * age
            pe = self._fix_ned[1] + fix.ve_mps * age
            vg = math.hypot(fix.vn_mps, fix.ve_mps)
        else:
            pn = pe = vg = 0.0
        self._last = Estimate(
            t_s=t_s, phi=phi, theta=theta, psi=psi, p=gx, q=gy, r=gz, va=self._va, h=self._h,
            chi=self._chi, chi_dot=self._chi_dot, vg=vg, pn=pn, pe=pe, gps_ok=fix is not None,
        )
        return self._last
