"""Trim and transfer-function linearisation of an airframe (Beard & McLain ch. 5).

:func:`trim` solves the steady-flight equations of the 6-DOF model itself (:mod:`sim.sixdof`,
the same function RK4 integrates): body accelerations and angular accelerations zero, climb rate
``Va sin(gamma)``, turn rate ``Va cos(gamma) / R``. Unknowns are alpha, roll, pitch and the four
controls; an airframe with a rudder flies coordinated (beta = 0), one without (the Zagi) lets
beta float. With the throttle fixed (e.g. cut), the flight-path angle is solved instead: the
glide trim.

:func:`transfer_functions` gives the book's coefficients (eq. 5.23-5.39 of the 2012 edition,
with the 2nd-edition propulsion derivatives) at a trim point:

    phi/delta_a     = a_phi2 / (s (s + a_phi1))
    beta/delta_r    = a_beta2 / (s + a_beta1)
    theta/delta_e   = a_theta3 / (s^2 + a_theta1 s + a_theta2)
    Va/delta_t      = a_V2 / (s + a_V1)       (a_V3 = g cos(theta - alpha): pitch coupling)
    r/delta_r       = a_r2 / (s + a_r1)       (not in the book: yaw-rate damping, for the yaw
                                               damper design)

a_V1 uses the book's linear drag model C_D_0 + C_D_alpha alpha + C_D_delta_e delta_e (as the book
does), while the force model uses the drag polar C_D_p + C_L^2 / (pi e AR); thrust derivatives are
central differences of the propulsion model (step 1e-5), not the one-sided 0.01 steps behind the
book's printed a_V2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from sim import sixdof as sd
from sim.airframe import Airframe
from wire.plant import PlantModel


class TrimError(RuntimeError):
    """No steady flight found at the requested condition (e.g. beyond stall or thrust)."""


@dataclass(frozen=True)
class Trim:
    airframe: str
    airspeed_mps: float
    rho_kgm3: float
    gamma_rad: float  # flight-path angle (positive climbing)
    turn_radius_m: float  # signed, + = right turn (psi increasing); inf = straight
    alpha_rad: float
    beta_rad: float
    phi_rad: float
    theta_rad: float
    delta_e_rad: float
    delta_a_rad: float
    delta_r_rad: float
    delta_t: float
    state: NDArray[np.float64]  # (13,) at psi = 0, position (0, 0, 0)
    controls: NDArray[np.float64]  # (4,) delta_e delta_a delta_r delta_t
    residual: float  # largest |equation residual| at the solution (m/s^2, rad/s^2, m/s)

    @property
    def turn_rate_rps(self) -> float:
        if math.isinf(self.turn_radius_m):
            return 0.0
        return self.airspeed_mps * math.cos(self.gamma_rad) / self.turn_radius_m


def _state(va: float, alpha: float, beta: float, phi: float, theta: float,
           psi_dot: float) -> NDArray[np.float64]:
    x = np.zeros(sd.NSTATE)
    x[sd.X_U] = va * math.cos(alpha) * math.cos(beta)
    x[sd.X_V] = va * math.sin(beta)
    x[sd.X_W] = va * math.sin(alpha) * math.cos(beta)
    x[sd.X_E0 : sd.X_E3 + 1] = sd.quaternion_from_euler(phi, theta, 0.0)
    # constant turn rate about the vertical, seen in body axes (Euler-rate kinematics)
    x[sd.X_P] = -psi_dot * math.sin(theta)
    x[sd.X_Q] = psi_dot * math.sin(phi) * math.cos(theta)
    x[sd.X_R] = psi_dot * math.cos(phi) * math.cos(theta)
    return x


def trim(
    af: Airframe,
    airspeed_mps: float,
    rho_kgm3: float,
    gamma_rad: float = 0.0,
    turn_radius_m: float = math.inf,
    throttle: float | None = None,
) -> Trim:
    """Steady flight of `af` at `airspeed_mps` in air of density `rho_kgm3`.

    Wings-level constant altitude by default; `gamma_rad` climbs, `turn_radius_m` (signed)
    turns. With `throttle` given, the throttle is held and gamma is solved for (glide trim).
    """
    if airspeed_mps <= 0.0:
        raise ValueError(f"airspeed {airspeed_mps} m/s must be > 0")
    if turn_radius_m == 0.0:
        raise ValueError("turn radius must be non-zero (use inf for straight flight)")
    prm = sd.pack_params(af, rho_kgm3)[0]
    wind = np.zeros(6)
    va = float(airspeed_mps)
    rudder = af.has_rudder
    glide = throttle is not None

    def unpack(z: NDArray[np.float64]) -> tuple[float, ...]:
        """alpha beta phi theta de da dr dt gamma psi_dot of the unknowns `z`."""
        alpha, side, phi, theta, de, da, last = z
        beta, dr = (0.0, side) if rudder else (side, 0.0)
        gamma, dt = (last, float(throttle)) if throttle is not None else (gamma_rad, last)
        psi_dot = 0.0 if math.isinf(turn_radius_m) else va * math.cos(gamma) / turn_radius_m
        return alpha, beta, phi, theta, de, da, dr, dt, gamma, psi_dot

    def residual(z: NDArray[np.float64]) -> NDArray[np.float64]:
        alpha, beta, phi, theta, de, da, dr, dt, gamma, psi_dot = unpack(z)
        x = _state(va, alpha, beta, phi, theta, psi_dot)
        f = sd.derivative(x, np.array([de, da, dr, dt]), wind, prm)
        return np.array(
            [f[sd.X_U], f[sd.X_V], f[sd.X_W], f[sd.X_P], f[sd.X_Q], f[sd.X_R],
             -f[sd.X_PD] - va * math.sin(gamma)]
        )

    gamma0 = -0.05 if glide else gamma_rad
    phi0 = 0.0 if math.isinf(turn_radius_m) else math.atan(va * va / (sd.GRAVITY * turn_radius_m))
    z0 = np.array([0.05, 0.0, phi0, 0.05 + gamma0, 0.0, 0.0, gamma0 if glide else 0.5])
    sol = least_squares(residual, z0, xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)
    res = float(np.max(np.abs(residual(sol.x))))
    alpha, beta, phi, theta, de, da, dr, dt, gamma, psi_dot = (
        float(v) for v in unpack(sol.x)
    )
    if res > 1e-6:
        raise TrimError(
            f"{af.name}: no steady flight at {va} m/s (gamma {math.degrees(gamma):.1f} deg, "
            f"radius {turn_radius_m} m): residual {res:.2e}"
        )
    limits = (af.elevator_max_rad, af.aileron_max_rad, af.rudder_max_rad)
    if not (abs(de) <= limits[0] and abs(da) <= limits[1] and abs(dr) <= max(limits[2], 0.0)
            and 0.0 <= dt <= 1.0 and abs(alpha) < af.alpha0_rad):
        raise TrimError(
            f"{af.name}: steady flight at {va} m/s needs alpha {math.degrees(alpha):.1f} deg, "
            f"delta_e {math.degrees(de):.1f} deg, delta_a {math.degrees(da):.1f} deg, "
            f"delta_r {math.degrees(dr):.1f} deg, throttle {dt:.3f}: outside the airframe's "
            "limits or beyond stall"
        )
    return Trim(
        airframe=af.name, airspeed_mps=va, rho_kgm3=rho_kgm3, gamma_rad=gamma,
        turn_radius_m=turn_radius_m, alpha_rad=alpha, beta_rad=beta, phi_rad=phi,
        theta_rad=theta, delta_e_rad=de, delta_a_rad=da, delta_r_rad=dr, delta_t=dt,
        state=_state(va, alpha, beta, phi, theta, psi_dot), controls=np.array([de, da, dr, dt]),
        residual=res,
    )


def thrust_derivatives(prm: NDArray[np.float64], va: float, delta_t: float,
                       h: float = 1e-5) -> tuple[float, float]:
    """(dT/dVa, dT/ddelta_t) of the propulsion model by central differences."""
    d_va = (sd.thrust_torque(va + h, delta_t, prm)[0] - sd.thrust_torque(va - h, delta_t, prm)[0])
    d_dt = (sd.thrust_torque(va, delta_t + h, prm)[0] - sd.thrust_torque(va, delta_t - h, prm)[0])
    return d_va / (2.0 * h), d_dt / (2.0 * h)


def transfer_functions(af: Airframe, t: Trim) -> PlantModel:
    """The book's transfer-function coefficients of `af` at trim `t`."""
    gammas = sd.inertia_gammas(af)
    g3, g4, g8 = gammas[3], gammas[4], gammas[8]
    va = t.airspeed_mps
    rho = t.rho_kgm3
    s, b, c, m = af.S_wing_m2, af.b_m, af.c_m, af.mass_kg
    qbar_sb = 0.5 * rho * va * va * s * b
    c_p_p = g3 * af.C_ell_p + g4 * af.C_n_p
    c_p_da = g3 * af.C_ell_delta_a + g4 * af.C_n_delta_a
    c_r_r = g4 * af.C_ell_r + g8 * af.C_n_r
    c_r_dr = g4 * af.C_ell_delta_r + g8 * af.C_n_delta_r
    k_theta = rho * va * va * c * s / (2.0 * af.Jy_kgm2)
    prm = sd.pack_params(af, rho)[0]
    dT_dva, dT_ddt = thrust_derivatives(prm, va, t.delta_t)
    return PlantModel(
        va_trim=va,
        alpha_trim=t.alpha_rad,
        theta_trim=t.theta_rad,
        delta_e_trim=t.delta_e_rad,
        delta_t_trim=t.delta_t,
        a_phi1=-qbar_sb * c_p_p * b / (2.0 * va),
        a_phi2=qbar_sb * c_p_da,
        a_beta1=-rho * va * s / (2.0 * m) * af.C_Y_beta,
        a_beta2=rho * va * s / (2.0 * m) * af.C_Y_delta_r,
        a_theta1=-k_theta * af.C_m_q * c / (2.0 * va),
        a_theta2=-k_theta * af.C_m_alpha,
        a_theta3=k_theta * af.C_m_delta_e,
        a_V1=rho * va * s / m
        * (af.C_D_0 + af.C_D_alpha * t.alpha_rad + af.C_D_delta_e * t.delta_e_rad)
        - dT_dva / m,
        a_V2=dT_ddt / m,
        a_V3=sd.GRAVITY * math.cos(t.theta_rad - t.alpha_rad),
        a_r1=-qbar_sb * c_r_r * b / (2.0 * va),
        a_r2=qbar_sb * c_r_dr,
    )
