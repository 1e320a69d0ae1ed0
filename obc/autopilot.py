"""Successive-loop-closure autopilot of one UAV (the paper, sec. IV; Beard & McLain ch. 6).

Runs every IMU frame: ``controls = autopilot.update(t_s, estimate, command)``.

* lateral: the paper's heading law ``phi_c = HKp chi_e - HKd chi_dot`` with ``HKp = V k / g``
  (k = the pursuit gain ``PUR_K``, read from the table each step; V the ground speed), read as
  the turn-rate demand ``omega = (g / V) (HKp chi_e - HKd chi_dot)`` and flown as the bank of a
  steady coordinated level turn at that rate (:func:`bank_for_turn_rate`, ~ ``atan(V omega /
  g)``). That is the paper's law for small angles, and a coordinated turn then gives
  ``chi_dot = k chi_e`` at any bank (the small-angle law would turn 4 % fast at the 3-UAV
  case's 20 deg bank). A slow integrator of ``omega - chi_dot`` (``AP_TRN_KI``) trims the bank
  for what the relation misses (a rudderless wing's sideslip, side force). ``chi_e`` is the
  virtual-leader bearing phi_i (``Command.bearing_rad``: ``chi_c = chi + phi_i``, so a constant
  bearing is the turn-rate command ``k phi_i``), or the wrapped course error in course-hold
  mode (``Command.course_rad``). Angles follow NED: a positive bearing or turn rate turns
  right (chi increasing, clockwise seen from above); the paper's counter-clockwise-positive
  phi_i is ``-bearing_rad``.
* roll -> aileron: PID with the gyro roll rate; a yaw damper (washed-out yaw rate -> rudder)
  where the airframe has a rudder (``AP_DR_MAX`` > 0 and ``AP_YD_KR`` > 0).
* altitude -> pitch: PI plus the trim pitch, the altitude command limited to
  ``h +- AP_ALT_ZONE`` (the 2nd-edition altitude hold zone) -> elevator: PD with the gyro pitch
  rate plus the trim elevator.
* airspeed -> throttle: PI plus the trim throttle.

Saturations: roll and pitch commands (``AP_RLL_MAX``, ``AP_PTCH_MAX``), surfaces
(``AP_DA_MAX`` ...), throttle ``AP_THR_MIN..AP_THR_MAX``; integrators clamp (see :mod:`obc.pid`).

Outputs are normalised: surface = deflection / its ``AP_D*_MAX`` (-1..1, the book's signs:
+aileron rolls right wing down, +elevator is trailing edge down = nose down, +rudder yaws the
nose left), throttle 0..1. The ``AP_D*_MAX`` values must be the simulated airframe's limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from obc.autopilot_design import Gains
from obc.estimator import Estimate, wrap_pi
from obc.params import ParamSpec, ParamTable
from obc.pid import PID

GRAVITY = 9.81
PURSUIT_GAIN_PARAM = "PUR_K"  # declared with the pursuit law, not here

# name, Gains attribute (None: fixed default), unit, lo, hi, meaning
_SPEC_ROWS: tuple[tuple[str, str | None, str, float, float, str], ...] = (
    ("AP_RLL_KP", "roll_kp", "rad/rad", 0.0, 20.0, "roll loop P: aileron per roll error"),
    ("AP_RLL_KI", "roll_ki", "rad/(rad s)", 0.0, 50.0, "roll loop I: aileron per roll error s"),
    ("AP_RLL_KD", "roll_kd", "rad/(rad/s)", 0.0, 5.0, "roll loop D: aileron per roll rate"),
    ("AP_RLL_MAX", "roll_max_rad", "rad", 0.05, 1.2, "roll command limit"),
    ("AP_HKD", "course_hkd_s", "s", 0.0, 5.0,
     "paper's HKd: roll command per course rate (HKp = V*PUR_K/g)"),
    ("AP_TRN_KI", "turn_ki", "1/s", 0.0, 5.0,
     "turn-rate integrator: trims the bank until chi_dot = demand"),
    ("AP_TRN_IMAX", "turn_imax_rps", "rad/s", 0.0, 0.5, "turn-rate integrator limit"),
    ("AP_PTCH_KP", "pitch_kp", "rad/rad", -50.0, 50.0, "pitch loop P: elevator per pitch error"),
    ("AP_PTCH_KD", "pitch_kd", "rad/(rad/s)", -10.0, 10.0, "pitch loop D: elevator per pitch rate"),
    ("AP_PTCH_MAX", "pitch_max_rad", "rad", 0.02, 0.8, "pitch command limit (+-)"),
    ("AP_TH_TRIM", "theta_trim_rad", "rad", -0.5, 0.5, "trim pitch added to the altitude PI"),
    ("AP_DE_TRIM", "elevator_trim_rad", "rad", -0.8, 0.8, "trim elevator added to the pitch PD"),
    ("AP_ALT_KP", "altitude_kp", "rad/m", 0.0, 5.0, "altitude loop P: pitch per altitude error"),
    ("AP_ALT_KI", "altitude_ki", "rad/(m s)", 0.0, 5.0, "altitude loop I"),
    ("AP_ALT_ZONE", "altitude_zone_m", "m", 0.1, 500.0,
     "altitude hold zone: command limited to h +- zone"),
    ("AP_SPD_KP", "airspeed_kp", "1/(m/s)", 0.0, 10.0, "airspeed loop P: throttle per m/s"),
    ("AP_SPD_KI", "airspeed_ki", "1/m", 0.0, 10.0, "airspeed loop I: throttle per m/s s"),
    ("AP_DT_TRIM", "throttle_trim", "1", 0.0, 1.0, "trim throttle added to the airspeed PI"),
    ("AP_THR_MIN", None, "1", 0.0, 1.0, "throttle lower limit"),
    ("AP_THR_MAX", None, "1", 0.0, 1.0, "throttle upper limit"),
    ("AP_YD_KR", "yaw_damper_kr", "rad/(rad/s)", 0.0, 5.0,
     "yaw damper: rudder per washed-out yaw rate (0: off)"),
    ("AP_YD_PWO", "yaw_washout_rps", "rad/s", 0.01, 10.0, "yaw damper washout frequency"),
    ("AP_DA_MAX", "aileron_max_rad", "rad", 0.0, 1.6, "aileron deflection of command 1"),
    ("AP_DE_MAX", "elevator_max_rad", "rad", 0.0, 1.6, "elevator deflection of command 1"),
    ("AP_DR_MAX", "rudder_max_rad", "rad", 0.0, 1.6, "rudder deflection of command 1 (0: none)"),
)
_FIXED = {"AP_THR_MIN": 0.0, "AP_THR_MAX": 1.0}

# Designed for the Zagi at 15 m/s, ISA 100 m (obc.autopilot_design defaults on sim.trim's model;
# tests/test_autopilot_design.py recomputes them)
ZAGI_15MPS_DEFAULTS: dict[str, float] = {
    "AP_RLL_KP": 0.918, "AP_RLL_KI": 0.3775, "AP_RLL_KD": 0.1104, "AP_RLL_MAX": 0.5236,
    "AP_HKD": 0.0, "AP_TRN_KI": 0.2, "AP_TRN_IMAX": 0.05,
    "AP_PTCH_KP": -1.377, "AP_PTCH_KD": -0.2603, "AP_PTCH_MAX": 0.2618,
    "AP_TH_TRIM": 0.1212, "AP_DE_TRIM": -0.2833,
    "AP_ALT_KP": 0.07802, "AP_ALT_KI": 0.01243, "AP_ALT_ZONE": 3.355,
    "AP_SPD_KP": 0.3129, "AP_SPD_KI": 0.177, "AP_DT_TRIM": 0.5784,
    "AP_THR_MIN": 0.0, "AP_THR_MAX": 1.0, "AP_YD_KR": 0.0, "AP_YD_PWO": 0.45,
    "AP_DA_MAX": 0.5236, "AP_DE_MAX": 0.5236, "AP_DR_MAX": 0.0,
}


def autopilot_params(gains: Gains | None = None) -> list[ParamSpec]:
    """The autopilot's parameters, with defaults from `gains`.

    Parameters
    ----------
    gains
        A successive-loop-closure design (:mod:`obc.autopilot_design`); None: the Zagi at
        15 m/s (:data:`ZAGI_15MPS_DEFAULTS`).

    Returns
    -------
    One :class:`~obc.params.ParamSpec` per parameter (name, default, unit, range, doc).
    """
    specs = []
    for name, attr, unit, lo, hi, doc in _SPEC_ROWS:
        if attr is None:
            value = _FIXED[name]
        elif gains is None:
            value = ZAGI_15MPS_DEFAULTS[name]
        else:
            value = float(getattr(gains, attr))
        specs.append(ParamSpec(name, value, unit, lo, hi, doc))
    return specs


AUTOPILOT_PARAMS: list[ParamSpec] = autopilot_params()


@dataclass(frozen=True, slots=True)
class Command:
    """What the guidance asks of the autopilot this frame."""

    airspeed_mps: float
    altitude_m: float  # above home
    bearing_rad: float = 0.0  # phi_i, the virtual leader's bearing: chi_e = phi_i
    course_rad: float | None = None  # course hold instead: chi_e = wrap(course - chi)
    turn_rate_radps: float | None = None  # a course-rate demand instead (NED: CW positive)
    roll_rad: float | None = None  # bypass the course law (tests, manual modes)
    pitch_rad: float | None = None  # bypass the altitude loop


@dataclass(frozen=True, slots=True)
class Controls:
    """Normalised actuator commands (see the module docstring for the signs)."""

    aileron: float
    elevator: float
    rudder: float
    throttle: float


def bank_for_turn_rate(omega_rps: float, v_mps: float, theta_rad: float) -> float:
    """Bank angle of a steady, level, coordinated turn at rate `omega_rps` and speed `v_mps`.

    With the body velocity along (cos a, 0, sin a) and the body rates parallel to gravity, zero
    side force gives ``omega = g sin(phi) cos(theta) / (V (cos(phi) cos(theta) cos(a) +
    sin(theta) sin(a)))``; level flight has a = theta. For theta = 0 this is the familiar
    ``atan(V omega / g)``, for small angles the paper's ``V omega / g``.

    Parameters
    ----------
    omega_rps
        Turn rate, rad/s (positive: to the right, NED).
    v_mps
        Speed, m/s.
    theta_rad
        Pitch angle, rad.

    Returns
    -------
    Bank angle, rad (positive: right wing down).
    """
    a = omega_rps * v_mps / GRAVITY
    c = math.cos(theta_rad)
    s = math.sin(theta_rad)
    r = c * math.sqrt(1.0 + a * a * c * c)
    return math.atan(a * c) + math.asin(max(-1.0, min(1.0, a * s * s / r)))


class Autopilot:
    def __init__(self, table: ParamTable, pursuit_gain: str | None = PURSUIT_GAIN_PARAM) -> None:
        """`pursuit_gain`: the parameter whose k sets the course loop's HKp = V k / g (None: a
        law that commands turn rates, and no course or bearing demand is flown)."""
        missing = [r[0] for r in _SPEC_ROWS if r[0] not in table]
        if pursuit_gain is not None and pursuit_gain not in table:
            missing.append(pursuit_gain)
        if missing:
            raise KeyError(f"autopilot parameters missing from the table: {', '.join(missing)}")
        self._t = table
        self._k = pursuit_gain
        self._roll = PID(table, "AP_RLL_KP", "AP_RLL_KI", "AP_RLL_KD", limit="AP_DA_MAX")
        self._pitch = PID(table, "AP_PTCH_KP", 0.0, "AP_PTCH_KD", limit="AP_DE_MAX")
        self._alt = PID(table, "AP_ALT_KP", "AP_ALT_KI", limit="AP_PTCH_MAX")
        self._spd = PID(table, "AP_SPD_KP", "AP_SPD_KI", lo="AP_THR_MIN", hi="AP_THR_MAX")
        self.reset()

    def reset(self) -> None:
        """Forget the loops' integrators and filters (as at start)."""
        for loop in (self._roll, self._pitch, self._alt, self._spd):
            loop.reset()
        self._t_prev: float | None = None
        self._r_prev = 0.0
        self._r_hp = 0.0
        self._omega_i = 0.0  # turn-rate integrator (rad/s)
        self.phi_c = 0.0  # last roll command (rad), for logs
        self.theta_c = 0.0  # last pitch command (rad), for logs

    def update(self, t_s: float, est: Estimate, cmd: Command) -> Controls:
        """One frame of every loop; the gains are read from the parameter table now.

        Parameters
        ----------
        t_s
            Sim time of the estimate, s (the loops' dt is the step since the last call).
        est
            The estimator's state (angles rad, rates rad/s, speeds m/s, altitude m).
        cmd
            Airspeed (m/s), altitude (m above home) and the lateral demand (bearing or
            course, rad; or roll and pitch directly).

        Returns
        -------
        Controls
            Aileron, elevator and rudder in [-1, 1] of their limits, throttle in [0, 1].
        """
        tab = self._t
        dt = 0.0 if self._t_prev is None else t_s - self._t_prev
        self._t_prev = t_s

        # lateral: course law -> roll command -> aileron
        if cmd.roll_rad is not None:
            phi_c = cmd.roll_rad
        else:
            v = est.vg if est.gps_ok else est.va
            if cmd.turn_rate_radps is not None:
                omega = cmd.turn_rate_radps
            else:
                if cmd.course_rad is not None:
                    chi_e = wrap_pi(cmd.course_rad - est.chi)
                else:
                    chi_e = cmd.bearing_rad
                if self._k is None:
                    raise ValueError("a course or bearing demand needs the pursuit gain "
                                     "(this autopilot flies turn rates only)")
                hkp = v * tab[self._k] / GRAVITY
                # the paper's law as a turn-rate demand, flown as a steady coordinated turn; a
                # slow integrator of the turn-rate error absorbs what the coordinated-turn
                # relation misses (sideslip of a rudderless wing, side force, estimator biases)
                omega = GRAVITY / v * (hkp * chi_e - tab["AP_HKD"] * est.chi_dot) \
                    if v > 1.0 else 0.0
            phi_c = bank_for_turn_rate(omega + self._omega_i, v, est.theta)
            if dt > 0.0 and abs(phi_c) < tab["AP_RLL_MAX"]:
                i_max = tab["AP_TRN_IMAX"]
                self._omega_i += tab["AP_TRN_KI"] * (omega - est.chi_dot) * dt
                self._omega_i = max(-i_max, min(i_max, self._omega_i))
        phi_max = tab["AP_RLL_MAX"]
        phi_c = max(-phi_max, min(phi_max, phi_c))
        delta_a = self._roll.update_with_rate(phi_c, est.phi, est.p, dt)

        # yaw damper: Tustin washout of the yaw rate
        delta_r = 0.0
        dr_max = tab["AP_DR_MAX"]
        if dt > 0.0:
            pwo_t = tab["AP_YD_PWO"] * dt
            self._r_hp = ((2.0 - pwo_t) * self._r_hp + 2.0 * (est.r - self._r_prev)) / (2.0 + pwo_t)
        self._r_prev = est.r
        if dr_max > 0.0:
            delta_r = max(-dr_max, min(dr_max, tab["AP_YD_KR"] * self._r_hp))

        # longitudinal: altitude -> pitch command -> elevator
        if cmd.pitch_rad is not None:
            theta_c = cmd.pitch_rad
            self._alt.reset()
        else:
            zone = tab["AP_ALT_ZONE"]
            h_c = max(est.h - zone, min(est.h + zone, cmd.altitude_m))
            theta_c = self._alt.update_with_rate(h_c, est.h, 0.0, dt, offset=tab["AP_TH_TRIM"])
        theta_max = tab["AP_PTCH_MAX"]
        theta_c = max(-theta_max, min(theta_max, theta_c))
        delta_e = self._pitch.update_with_rate(
            theta_c, est.theta, est.q, dt, offset=tab["AP_DE_TRIM"]
        )

        # airspeed -> throttle
        throttle = self._spd.update_with_rate(
            cmd.airspeed_mps, est.va, 0.0, dt, offset=tab["AP_DT_TRIM"]
        )

        self.phi_c = phi_c
        self.theta_c = theta_c
        da_max = tab["AP_DA_MAX"]
        de_max = tab["AP_DE_MAX"]
        return Controls(
            aileron=delta_a / da_max if da_max > 0.0 else 0.0,
            elevator=delta_e / de_max if de_max > 0.0 else 0.0,
            rudder=delta_r / dr_max if dr_max > 0.0 else 0.0,
            throttle=throttle,
        )
