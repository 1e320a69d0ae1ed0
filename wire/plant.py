"""The linear plant both the trim solver and the autopilot design speak: one shape, written once.

``sim.trim.transfer_functions`` linearises an airframe at a trim point into a
:class:`PlantModel`; ``obc.autopilot_design.design_gains`` designs the loops from it. The
coefficients are those of Beard & McLain ch. 5 (2012 edition, eq. 5.23-5.39), SI units, at
the trim airspeed:

    phi/delta_a     = a_phi2 / (s (s + a_phi1))
    beta/delta_r    = a_beta2 / (s + a_beta1)
    theta/delta_e   = a_theta3 / (s^2 + a_theta1 s + a_theta2)
    Va/delta_t      = a_V2 / (s + a_V1)       (a_V3 = g cos(theta - alpha))
    r/delta_r       = a_r2 / (s + a_r1)
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlantModel:
    va_trim: float  # m/s
    alpha_trim: float  # rad
    theta_trim: float  # rad
    delta_e_trim: float  # rad
    delta_t_trim: float  # throttle, 0..1
    a_phi1: float  # 1/s
    a_phi2: float  # rad/s^2 per rad of aileron
    a_beta1: float  # 1/s
    a_beta2: float  # 1/s per rad of rudder
    a_theta1: float  # 1/s
    a_theta2: float  # 1/s^2
    a_theta3: float  # 1/s^2 per rad of elevator
    a_V1: float  # 1/s
    a_V2: float  # m/s^2 per unit throttle
    a_V3: float  # m/s^2 per rad
    a_r1: float  # 1/s
    a_r2: float  # rad/s^2 per rad of rudder
