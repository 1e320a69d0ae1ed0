"""Rigid-body 6-DOF flight dynamics of fixed-wing MAVs, vectorised over all UAVs of a run.

Beard & McLain, "Small Unmanned Aircraft" (2012 + 2nd-edition supplement), ch. 3-4: flat-earth
NED position, body velocities, unit quaternion, body rates; gravity; lift and drag with the
sigmoid stall blending of the flat-plate model; side force; roll/pitch/yaw moments with
damping and control derivatives; the airframe's propulsion model (see :mod:`sim.airframe`).
Air-relative velocity = body velocity - (steady NED wind rotated to body + body-frame gust).

Arrays (float64, C-contiguous, one row per UAV):

* ``state``    (N, 13): ``pn pe pd  u v w  e0 e1 e2 e3  p q r``  (m, m/s, -, rad/s; NED and
  body axes, ``e0`` the scalar part); see the ``X_*`` indices.
* ``controls`` (N, 4):  ``delta_e delta_a delta_r delta_t`` (rad, rad, rad, 0..1): physical
  deflections with the book's signs; :func:`deflections` maps normalised commands to them.
* ``wind``     (N, 6):  steady wind NED (m/s, the air mass velocity) then gust in body axes.
* ``params``   (N, NPARAM): one packed airframe per row, from :func:`pack_params` (layout:
  ``PARAM_LAYOUT``, indices ``P_*``; this is the one place they are defined).

:func:`step` advances every UAV by ``nsteps`` fixed RK4 steps of ``dt`` with controls and wind
held, in place; forces are re-evaluated at every RK4 stage. The quaternion is renormalised after
each step (RK4 does not preserve its norm exactly; renormalising is the book's practice too).
:func:`observe` gives what the sensor models need from the same force model.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.airframe import Airframe, MotorProp

FloatArray = NDArray[np.float64]  # the arrays above: float64, one row per UAV
# the body-to-NED rotation matrix, row by row: r11 r12 r13 r21 r22 r23 r31 r32 r33
Rotation = tuple[float, float, float, float, float, float, float, float, float]
# body forces fx fy fz (N), moments ell m n (N m), then airspeed va (m/s), alpha, beta (rad)
Loads = tuple[float, float, float, float, float, float, float, float, float]

GRAVITY = 9.81  # m/s^2, the book's value (the reference trim and TF values depend on it)

X_PN, X_PE, X_PD, X_U, X_V, X_W, X_E0, X_E1, X_E2, X_E3, X_P, X_Q, X_R = range(13)
NSTATE = 13
U_DE, U_DA, U_DR, U_DT = range(4)

PARAM_LAYOUT = (
    "mass", "Jy", "gamma1", "gamma2", "gamma3", "gamma4", "gamma5", "gamma6", "gamma7",
    "gamma8", "rho", "S", "b", "c", "pi_e_AR",
    "C_L_0", "C_L_alpha", "C_L_q", "C_L_delta_e", "C_D_p", "C_D_q", "C_D_delta_e",
    "C_m_0", "C_m_alpha", "C_m_q", "C_m_delta_e", "M", "alpha0",
    "C_Y_0", "C_Y_beta", "C_Y_p", "C_Y_r", "C_Y_delta_a", "C_Y_delta_r",
    "C_ell_0", "C_ell_beta", "C_ell_p", "C_ell_r", "C_ell_delta_a", "C_ell_delta_r",
    "C_n_0", "C_n_beta", "C_n_p", "C_n_r", "C_n_delta_a", "C_n_delta_r",
    "prop_motor",  # 1.0: 2nd-edition motor model, 0.0: 1st-edition simple model
    # motor model
    "D_prop", "K_Q", "R_motor", "i0", "V_max", "C_T_0", "C_T_1", "C_T_2", "C_Q_0", "C_Q_1",
    "C_Q_2",
    # simple model
    "S_prop", "C_prop", "k_motor", "k_T_p", "k_Omega",
)
(
    P_MASS, P_JY, P_G1, P_G2, P_G3, P_G4, P_G5, P_G6, P_G7, P_G8, P_RHO, P_S, P_B, P_C,
    P_PIEAR,
    P_CL0, P_CLA, P_CLQ, P_CLDE, P_CDP, P_CDQ, P_CDDE, P_CM0, P_CMA, P_CMQ, P_CMDE, P_M, P_A0,
    P_CY0, P_CYB, P_CYP, P_CYR, P_CYDA, P_CYDR,
    P_CL_0, P_CL_B, P_CL_P, P_CL_R, P_CL_DA, P_CL_DR,
    P_CN0, P_CNB, P_CNP, P_CNR, P_CNDA, P_CNDR,
    P_MOTOR, P_DPROP, P_KQ, P_RMOT, P_I0, P_VMAX, P_CT0, P_CT1, P_CT2, P_CQ0, P_CQ1, P_CQ2,
    P_SPROP, P_CPROP, P_KMOTOR, P_KTP, P_KOMEGA,
) = range(len(PARAM_LAYOUT))
NPARAM = len(PARAM_LAYOUT)

OBS_FX, OBS_FY, OBS_FZ, OBS_VA, OBS_ALPHA, OBS_BETA, OBS_VN, OBS_VE, OBS_VD = range(9)
NOBS = 9


def inertia_gammas(af: Airframe) -> tuple[float, ...]:
    """Beard & McLain eq. 3.13: Gamma, Gamma1..Gamma8 from the inertia tensor.

    Parameters
    ----------
    af
        The airframe (inertias in kg m^2).

    Returns
    -------
    (Gamma, Gamma1..Gamma8): Gamma in kg^2 m^4, Gamma5 and Gamma6 dimensionless, the
    others in 1/(kg m^2).
    """
    jx, jy, jz, jxz = af.Jx_kgm2, af.Jy_kgm2, af.Jz_kgm2, af.Jxz_kgm2
    g = jx * jz - jxz**2
    return (
        g,
        jxz * (jx - jy + jz) / g,
        (jz * (jz - jy) + jxz**2) / g,
        jz / g,
        jxz / g,
        (jz - jx) / jy,
        jxz / jy,
        ((jx - jy) * jx + jxz**2) / g,
        jx / g,
    )


def pack_params(af: Airframe, rho_kgm3: float, n: int = 1) -> FloatArray:
    """The parameter rows of `n` UAVs of one airframe.

    Parameters
    ----------
    af
        The airframe.
    rho_kgm3
        Air density, kg/m^3 (0.1..2).
    n
        Number of UAVs (identical rows).

    Returns
    -------
    (n, NPARAM) array in the ``PARAM_LAYOUT`` order.

    Raises
    ------
    ValueError
        An implausible air density.
    """
    if not (0.1 < rho_kgm3 < 2.0):
        raise ValueError(f"air density {rho_kgm3} kg/m^3 is not plausible")
    g = inertia_gammas(af)
    v = dict.fromkeys(PARAM_LAYOUT, 0.0)
    v.update(
        mass=af.mass_kg, Jy=af.Jy_kgm2, rho=rho_kgm3, S=af.S_wing_m2, b=af.b_m, c=af.c_m,
        pi_e_AR=math.pi * af.e_oswald * af.aspect_ratio, M=af.M_stall, alpha0=af.alpha0_rad,
    )
    for i in range(1, 9):
        v[f"gamma{i}"] = g[i]
    for name in PARAM_LAYOUT:
        if name.startswith(("C_L", "C_D", "C_m", "C_Y", "C_ell", "C_n")) and hasattr(af, name):
            v[name] = getattr(af, name)
    prop = af.propulsion
    if isinstance(prop, MotorProp):
        v.update(
            prop_motor=1.0, D_prop=prop.D_prop_m, K_Q=prop.KV_Vs_per_rad, R_motor=prop.R_motor_ohm,
            i0=prop.i0_A, V_max=prop.V_max_V, C_T_0=prop.C_T_0, C_T_1=prop.C_T_1,
            C_T_2=prop.C_T_2, C_Q_0=prop.C_Q_0, C_Q_1=prop.C_Q_1, C_Q_2=prop.C_Q_2,
        )
    else:
        v.update(
            prop_motor=0.0, S_prop=prop.S_prop_m2, C_prop=prop.C_prop, k_motor=prop.k_motor_mps,
            k_T_p=prop.k_T_p, k_Omega=prop.k_Omega,
        )
    row = np.array([v[name] for name in PARAM_LAYOUT], dtype=np.float64)
    return np.ascontiguousarray(np.tile(row, (n, 1)))


@numba.njit(cache=True)
def _rotation(e0: float, e1: float, e2: float, e3: float) -> Rotation:
    """Body-to-NED rotation matrix elements of a unit quaternion (Beard eq. B.x)."""
    return (
        e1 * e1 + e0 * e0 - e2 * e2 - e3 * e3, 2.0 * (e1 * e2 - e3 * e0), 2.0 * (e1 * e3 + e2 * e0),
        2.0 * (e1 * e2 + e3 * e0), e2 * e2 + e0 * e0 - e1 * e1 - e3 * e3, 2.0 * (e2 * e3 - e1 * e0),
        2.0 * (e1 * e3 - e2 * e0), 2.0 * (e2 * e3 + e1 * e0), e3 * e3 + e0 * e0 - e1 * e1 - e2 * e2,
    )


@numba.njit(cache=True)
def _propulsion(va: float, dt: float, prm: FloatArray) -> tuple[float, float]:
    """Thrust (N, along body x) and propeller torque (N m, positive = prop turning)."""
    rho = prm[P_RHO]
    if prm[P_MOTOR] > 0.5:
        d = prm[P_DPROP]
        kq = prm[P_KQ]
        two_pi = 2.0 * math.pi
        v_in = prm[P_VMAX] * dt
        a = rho * d**5 * prm[P_CQ0] / (two_pi * two_pi)
        b = rho * d**4 * prm[P_CQ1] * va / two_pi + kq * kq / prm[P_RMOT]
        c = rho * d**3 * prm[P_CQ2] * va * va - kq * v_in / prm[P_RMOT] + kq * prm[P_I0]
        disc = b * b - 4.0 * a * c
        omega = (-b + math.sqrt(disc if disc > 0.0 else 0.0)) / (2.0 * a)
        thrust = (
            rho * d**4 * prm[P_CT0] * omega * omega / (two_pi * two_pi)
            + rho * d**3 * prm[P_CT1] * va * omega / two_pi
            + rho * d * d * prm[P_CT2] * va * va
        )
        torque = (
            rho * d**5 * prm[P_CQ0] * omega * omega / (two_pi * two_pi)
            + rho * d**4 * prm[P_CQ1] * va * omega / two_pi
            + rho * d**3 * prm[P_CQ2] * va * va
        )
        return thrust, torque
    km = prm[P_KMOTOR] * dt
    thrust = 0.5 * rho * prm[P_SPROP] * prm[P_CPROP] * (km * km - va * va)
    ko = prm[P_KOMEGA] * dt
    return thrust, prm[P_KTP] * ko * ko


@numba.njit(cache=True)
def _loads(ur: float, vr: float, wr: float, p: float, q: float, r: float, ctl: FloatArray,
           prm: FloatArray) -> Loads:
    """Aerodynamic + propulsive forces and moments (body axes, no gravity) and air data."""
    va = math.sqrt(ur * ur + vr * vr + wr * wr)
    if va > 1e-6:
        alpha = math.atan2(wr, ur)
        beta = math.asin(vr / va)
        inv2va = 0.5 / va
    else:
        alpha = 0.0
        beta = 0.0
        inv2va = 0.0
    de = ctl[U_DE]
    da = ctl[U_DA]
    dr = ctl[U_DR]
    qbar_s = 0.5 * prm[P_RHO] * va * va * prm[P_S]
    b = prm[P_B]
    c = prm[P_C]

    # lift: linear model blended into a flat plate past stall (Beard eq. 4.9-4.10)
    m_st = prm[P_M]
    a0 = prm[P_A0]
    x1 = min(max(m_st * (alpha - a0), -50.0), 50.0)
    x2 = min(max(-m_st * (alpha + a0), -50.0), 50.0)
    sigma = 1.0 - 1.0 / ((1.0 + math.exp(x1)) * (1.0 + math.exp(x2)))
    cl_lin = prm[P_CL0] + prm[P_CLA] * alpha
    sa = math.sin(alpha)
    ca = math.cos(alpha)
    sgn = 1.0 if alpha >= 0.0 else -1.0
    cl = (1.0 - sigma) * cl_lin + sigma * 2.0 * sgn * sa * sa * ca
    # drag: parasitic + induced (Beard eq. 4.11)
    cd = prm[P_CDP] + cl_lin * cl_lin / prm[P_PIEAR]
    qc = c * q * inv2va
    lift = qbar_s * (cl + prm[P_CLQ] * qc + prm[P_CLDE] * de)
    drag = qbar_s * (cd + prm[P_CDQ] * qc + prm[P_CDDE] * de)

    thrust, torque = _propulsion(va, ctl[U_DT], prm)
    fx = -ca * drag + sa * lift + thrust
    fz = -sa * drag - ca * lift
    pb = b * p * inv2va
    rb = b * r * inv2va
    fy = qbar_s * (
        prm[P_CY0] + prm[P_CYB] * beta + prm[P_CYP] * pb + prm[P_CYR] * rb
        + prm[P_CYDA] * da + prm[P_CYDR] * dr
    )
    ell = qbar_s * b * (
        prm[P_CL_0] + prm[P_CL_B] * beta + prm[P_CL_P] * pb + prm[P_CL_R] * rb
        + prm[P_CL_DA] * da + prm[P_CL_DR] * dr
    ) - torque
    m = qbar_s * c * (prm[P_CM0] + prm[P_CMA] * alpha + prm[P_CMQ] * qc + prm[P_CMDE] * de)
    n = qbar_s * b * (
        prm[P_CN0] + prm[P_CNB] * beta + prm[P_CNP] * pb + prm[P_CNR] * rb
        + prm[P_CNDA] * da + prm[P_CNDR] * dr
    )
    return fx, fy, fz, ell, m, n, va, alpha, beta


@numba.njit(cache=True)
def _air_relative(x: FloatArray, wind: FloatArray, rot: Rotation) -> tuple[float, float, float]:
    """Body velocity relative to the air mass."""
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rot
    wn = wind[0]
    we = wind[1]
    wd = wind[2]
    ur = x[X_U] - (r11 * wn + r21 * we + r31 * wd + wind[3])
    vr = x[X_V] - (r12 * wn + r22 * we + r32 * wd + wind[4])
    wr = x[X_W] - (r13 * wn + r23 * we + r33 * wd + wind[5])
    return ur, vr, wr


@numba.njit(cache=True)
def _derivative(x: FloatArray, ctl: FloatArray, wind: FloatArray, prm: FloatArray,
                out: FloatArray) -> None:
    e0 = x[X_E0]
    e1 = x[X_E1]
    e2 = x[X_E2]
    e3 = x[X_E3]
    u = x[X_U]
    v = x[X_V]
    w = x[X_W]
    p = x[X_P]
    q = x[X_Q]
    r = x[X_R]
    rot = _rotation(e0, e1, e2, e3)
    ur, vr, wr = _air_relative(x, wind, rot)
    fx, fy, fz, ell, m, n, _, _, _ = _loads(ur, vr, wr, p, q, r, ctl, prm)
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rot
    inv_m = 1.0 / prm[P_MASS]
    out[X_PN] = r11 * u + r12 * v + r13 * w
    out[X_PE] = r21 * u + r22 * v + r23 * w
    out[X_PD] = r31 * u + r32 * v + r33 * w
    # gravity in body axes is R^T (0, 0, g): the third row of R
    out[X_U] = r * v - q * w + fx * inv_m + GRAVITY * r31
    out[X_V] = p * w - r * u + fy * inv_m + GRAVITY * r32
    out[X_W] = q * u - p * v + fz * inv_m + GRAVITY * r33
    out[X_E0] = 0.5 * (-p * e1 - q * e2 - r * e3)
    out[X_E1] = 0.5 * (p * e0 + r * e2 - q * e3)
    out[X_E2] = 0.5 * (q * e0 - r * e1 + p * e3)
    out[X_E3] = 0.5 * (r * e0 + q * e1 - p * e2)
    out[X_P] = prm[P_G1] * p * q - prm[P_G2] * q * r + prm[P_G3] * ell + prm[P_G4] * n
    out[X_Q] = prm[P_G5] * p * r - prm[P_G6] * (p * p - r * r) + m / prm[P_JY]
    out[X_R] = prm[P_G7] * p * q - prm[P_G1] * q * r + prm[P_G4] * ell + prm[P_G8] * n


@numba.njit(cache=True)
def step(state: FloatArray, controls: FloatArray, wind: FloatArray, params: FloatArray, dt: float,
         nsteps: int) -> None:
    """Advance every UAV by `nsteps` RK4 steps of `dt` seconds, controls and wind held.

    Parameters
    ----------
    state
        (N, 13) states (module docstring), advanced in place.
    controls
        (N, 4) deflections (rad) and throttle (0..1).
    wind
        (N, 6) steady wind NED then body gust, m/s.
    params
        (N, NPARAM) from :func:`pack_params`.
    dt
        RK4 step, s.
    nsteps
        Number of steps.
    """
    k1 = np.empty(NSTATE)
    k2 = np.empty(NSTATE)
    k3 = np.empty(NSTATE)
    k4 = np.empty(NSTATE)
    tmp = np.empty(NSTATE)
    half = 0.5 * dt
    sixth = dt / 6.0
    for i in range(state.shape[0]):
        x = state[i]
        ctl = controls[i]
        wnd = wind[i]
        prm = params[i]
        for _ in range(nsteps):
            _derivative(x, ctl, wnd, prm, k1)
            for j in range(NSTATE):
                tmp[j] = x[j] + half * k1[j]
            _derivative(tmp, ctl, wnd, prm, k2)
            for j in range(NSTATE):
                tmp[j] = x[j] + half * k2[j]
            _derivative(tmp, ctl, wnd, prm, k3)
            for j in range(NSTATE):
                tmp[j] = x[j] + dt * k3[j]
            _derivative(tmp, ctl, wnd, prm, k4)
            for j in range(NSTATE):
                x[j] += sixth * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
            norm = math.sqrt(x[X_E0] ** 2 + x[X_E1] ** 2 + x[X_E2] ** 2 + x[X_E3] ** 2)
            for j in range(X_E0, X_E3 + 1):
                x[j] /= norm


@numba.njit(cache=True)
def _observe(state: FloatArray, controls: FloatArray, wind: FloatArray, params: FloatArray,
             out: FloatArray) -> None:
    for i in range(state.shape[0]):
        x = state[i]
        rot = _rotation(x[X_E0], x[X_E1], x[X_E2], x[X_E3])
        ur, vr, wr = _air_relative(x, wind[i], rot)
        fx, fy, fz, _, _, _, va, alpha, beta = _loads(
            ur, vr, wr, x[X_P], x[X_Q], x[X_R], controls[i], params[i]
        )
        inv_m = 1.0 / params[i][P_MASS]
        r11, r12, r13, r21, r22, r23, r31, r32, r33 = rot
        out[i, OBS_FX] = fx * inv_m
        out[i, OBS_FY] = fy * inv_m
        out[i, OBS_FZ] = fz * inv_m
        out[i, OBS_VA] = va
        out[i, OBS_ALPHA] = alpha
        out[i, OBS_BETA] = beta
        out[i, OBS_VN] = r11 * x[X_U] + r12 * x[X_V] + r13 * x[X_W]
        out[i, OBS_VE] = r21 * x[X_U] + r22 * x[X_V] + r23 * x[X_W]
        out[i, OBS_VD] = r31 * x[X_U] + r32 * x[X_V] + r33 * x[X_W]


def observe(state: FloatArray, controls: FloatArray, wind: FloatArray, params: FloatArray,
            out: FloatArray | None = None) -> FloatArray:
    """(N, NOBS): specific force in body axes (what an accelerometer measures: aerodynamic and
    propulsive force over mass, no gravity; m/s^2), airspeed (m/s), alpha, beta (rad) and the
    NED ground velocity (m/s) of every UAV; columns ``OBS_*``.

    Parameters
    ----------
    state, controls, wind, params
        As for :func:`step`.
    out
        (N, NOBS) array to fill; None: a new one.

    Returns
    -------
    The (N, NOBS) observations.
    """
    if out is None:
        out = np.empty((state.shape[0], NOBS))
    _observe(state, controls, wind, params, out)
    return out


@numba.njit(cache=True)
def _loads_with_gravity(x: FloatArray, ctl: FloatArray, wind: FloatArray, prm: FloatArray,
                        out: FloatArray) -> None:
    rot = _rotation(x[X_E0], x[X_E1], x[X_E2], x[X_E3])
    ur, vr, wr = _air_relative(x, wind, rot)
    fx, fy, fz, ell, m, n, _, _, _ = _loads(ur, vr, wr, x[X_P], x[X_Q], x[X_R], ctl, prm)
    mg = prm[P_MASS] * GRAVITY
    out[0] = fx + mg * rot[6]
    out[1] = fy + mg * rot[7]
    out[2] = fz + mg * rot[8]
    out[3] = ell
    out[4] = m
    out[5] = n


def forces_moments(x: ArrayLike, ctl: ArrayLike, wind: ArrayLike, prm: ArrayLike) -> FloatArray:
    """Total body-axis force and moments of one UAV.

    Parameters
    ----------
    x, ctl, wind, prm
        One row of state (13,), controls (4,), wind (6,) and params (NPARAM,).

    Returns
    -------
    (6,) fx, fy, fz (N, gravity included), ell, m, n (N m).
    """
    out = np.empty(6)
    _loads_with_gravity(np.asarray(x, float), np.asarray(ctl, float), np.asarray(wind, float),
                        np.asarray(prm, float), out)
    return out


def derivative(x: ArrayLike, ctl: ArrayLike, wind: ArrayLike, prm: ArrayLike) -> FloatArray:
    """State derivative of one UAV: the function RK4 integrates.

    Parameters
    ----------
    x, ctl, wind, prm
        One row of state (13,), controls (4,), wind (6,) and params (NPARAM,).

    Returns
    -------
    (13,) d(state)/dt in the state's units per second.
    """
    out = np.empty(NSTATE)
    _derivative(np.asarray(x, float), np.asarray(ctl, float), np.asarray(wind, float),
                np.asarray(prm, float), out)
    return out


def thrust_torque(va: float, delta_t: float, prm: FloatArray) -> tuple[float, float]:
    """Propeller thrust and torque.

    Parameters
    ----------
    va
        Airspeed, m/s.
    delta_t
        Throttle, 0..1.
    prm
        One parameter row (NPARAM,).

    Returns
    -------
    (thrust in N along body x, torque in N m).
    """
    return _propulsion(float(va), float(delta_t), np.asarray(prm, float))


# -- conversions used around the kernel (numpy, per frame, not per step) ---------------------


def quaternion_from_euler(phi: ArrayLike, theta: ArrayLike, psi: ArrayLike) -> FloatArray:
    """Unit quaternions of 3-2-1 Euler angles.

    Parameters
    ----------
    phi, theta, psi
        Roll, pitch, yaw, rad (scalars or arrays of one shape).

    Returns
    -------
    (..., 4) quaternions e0..e3 (e0 the scalar part).
    """
    cp, sp = np.cos(0.5 * np.asarray(phi)), np.sin(0.5 * np.asarray(phi))
    ct, st = np.cos(0.5 * np.asarray(theta)), np.sin(0.5 * np.asarray(theta))
    cs, ss = np.cos(0.5 * np.asarray(psi)), np.sin(0.5 * np.asarray(psi))
    return np.stack(
        [
            cs * ct * cp + ss * st * sp,
            cs * ct * sp - ss * st * cp,
            cs * st * cp + ss * ct * sp,
            ss * ct * cp - cs * st * sp,
        ],
        axis=-1,
    )


def euler_from_quaternion(e: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """3-2-1 Euler angles of unit quaternions.

    Parameters
    ----------
    e
        (..., 4) quaternions e0..e3.

    Returns
    -------
    (phi, theta, psi), rad: roll and yaw in (-pi, pi], pitch in [-pi/2, pi/2].
    """
    e0, e1, e2, e3 = (e[..., k] for k in range(4))
    phi = np.arctan2(2.0 * (e0 * e1 + e2 * e3), e0**2 + e3**2 - e1**2 - e2**2)
    theta = np.arcsin(np.clip(2.0 * (e0 * e2 - e1 * e3), -1.0, 1.0))
    psi = np.arctan2(2.0 * (e0 * e3 + e1 * e2), e0**2 + e1**2 - e2**2 - e3**2)
    return phi, theta, psi


def rotation_matrices(e: FloatArray) -> FloatArray:
    """Body-to-NED rotation matrices.

    Parameters
    ----------
    e
        (N, 4) unit quaternions.

    Returns
    -------
    (N, 3, 3) matrices R with v_ned = R v_body.
    """
    e0, e1, e2, e3 = (e[:, k] for k in range(4))
    r = np.empty((e.shape[0], 3, 3))
    r[:, 0, 0] = e1 * e1 + e0 * e0 - e2 * e2 - e3 * e3
    r[:, 0, 1] = 2.0 * (e1 * e2 - e3 * e0)
    r[:, 0, 2] = 2.0 * (e1 * e3 + e2 * e0)
    r[:, 1, 0] = 2.0 * (e1 * e2 + e3 * e0)
    r[:, 1, 1] = e2 * e2 + e0 * e0 - e1 * e1 - e3 * e3
    r[:, 1, 2] = 2.0 * (e2 * e3 - e1 * e0)
    r[:, 2, 0] = 2.0 * (e1 * e3 - e2 * e0)
    r[:, 2, 1] = 2.0 * (e2 * e3 + e1 * e0)
    r[:, 2, 2] = e3 * e3 + e0 * e0 - e1 * e1 - e2 * e2
    return r


@numba.njit(cache=True)
def _ned_to_body(state: FloatArray, v_ned: FloatArray, out: FloatArray) -> FloatArray:
    for i in range(state.shape[0]):
        r = _rotation(state[i, X_E0], state[i, X_E1], state[i, X_E2], state[i, X_E3])
        out[i, 0] = r[0] * v_ned[0] + r[3] * v_ned[1] + r[6] * v_ned[2]
        out[i, 1] = r[1] * v_ned[0] + r[4] * v_ned[1] + r[7] * v_ned[2]
        out[i, 2] = r[2] * v_ned[0] + r[5] * v_ned[1] + r[8] * v_ned[2]
    return out


def ned_to_body(state: FloatArray, v_ned: FloatArray) -> FloatArray:
    """One NED vector in each UAV's body axes.

    Parameters
    ----------
    state
        (N, 13) states (their attitude is used).
    v_ned
        (3,) vector in NED, any unit.

    Returns
    -------
    (N, 3) body-axes components R^T v, in the vector's unit.
    """
    return _ned_to_body(state, np.asarray(v_ned, dtype=float), np.empty((state.shape[0], 3)))


def deflection_limits(af: Airframe) -> FloatArray:
    """What :func:`deflect_rows` needs of an airframe.

    Parameters
    ----------
    af
        The airframe.

    Returns
    -------
    (4,) elevator, aileron, rudder and elevon throws, rad (elevon 0 when the airframe has
    separate surfaces).
    """
    return np.array([af.elevator_max_rad, af.aileron_max_rad, af.rudder_max_rad,
                     af.elevon_max_rad])


@numba.njit(cache=True)
def deflect_rows(normalised: FloatArray, rows: NDArray[np.bool_], limits: FloatArray,
                 out: FloatArray) -> None:
    """Rows `rows` of `out` from the normalised commands; see :func:`deflections`.

    Parameters
    ----------
    normalised
        (N, 4) commands: surfaces in -1..1, throttle 0..1 (saturated).
    rows
        (N,) bool: which rows to fill.
    limits
        (4,) from :func:`deflection_limits`, rad.
    out
        (N, 4) kernel controls (rad, rad, rad, 0..1), filled in place.
    """
    de_max, da_max, dr_max, elevon = limits[0], limits[1], limits[2], limits[3]
    for i in range(normalised.shape[0]):
        if not rows[i]:
            continue
        de = min(max(normalised[i, 0], -1.0), 1.0) * de_max
        da = min(max(normalised[i, 1], -1.0), 1.0) * da_max
        if elevon > 0.0:
            left = min(max(de + da, -elevon), elevon)
            right = min(max(de - da, -elevon), elevon)
            de = 0.5 * (left + right)
            da = 0.5 * (left - right)
        out[i, U_DE] = de
        out[i, U_DA] = da
        out[i, U_DR] = min(max(normalised[i, 2], -1.0), 1.0) * dr_max
        out[i, U_DT] = min(max(normalised[i, 3], 0.0), 1.0)


def deflections(af: Airframe, normalised: FloatArray) -> FloatArray:
    """(N, 4) kernel controls from normalised commands (N, 4) ``elevator aileron rudder
    throttle``: surfaces in -1..1 (1 = the airframe's maximum deflection, same sign as the
    deflection), throttle 0..1; out-of-range commands saturate. Elevons: each surface
    ``delta_e +- delta_a`` is then limited to the elevon throw.

    Parameters
    ----------
    af
        The airframe (its throws, rad).
    normalised
        (N, 4) normalised commands.

    Returns
    -------
    (N, 4) deflections (rad) and throttle (0..1).
    """
    cmd = np.asarray(normalised, dtype=float)
    out = np.empty_like(cmd)
    deflect_rows(cmd, np.ones(cmd.shape[0], dtype=np.bool_), deflection_limits(af), out)
    return out


def initial_state(
    n: int,
    airspeed_mps: float,
    alpha_rad: float = 0.0,
    north_m: float | FloatArray = 0.0,
    east_m: float | FloatArray = 0.0,
    altitude_m: float | FloatArray = 100.0,
    psi_rad: float | FloatArray = 0.0,
    theta_rad: float | None = None,
) -> FloatArray:
    """Wings-level states flying at `airspeed_mps` (no wind).

    Parameters
    ----------
    n
        Number of UAVs.
    airspeed_mps
        Airspeed, m/s.
    alpha_rad
        Angle of attack, rad.
    north_m, east_m, altitude_m
        Position, m (scalars or (n,) arrays; altitude up).
    psi_rad
        Yaw (compass heading), rad.
    theta_rad
        Pitch, rad; None: alpha (level flight).

    Returns
    -------
    (n, 13) states.
    """
    theta = alpha_rad if theta_rad is None else theta_rad
    x = np.zeros((n, NSTATE))
    x[:, X_PN] = north_m
    x[:, X_PE] = east_m
    x[:, X_PD] = -np.asarray(altitude_m, dtype=float)
    x[:, X_U] = airspeed_mps * math.cos(alpha_rad)
    x[:, X_W] = airspeed_mps * math.sin(alpha_rad)
    x[:, X_E0 : X_E3 + 1] = quaternion_from_euler(
        np.zeros(n), np.full(n, theta), np.broadcast_to(np.asarray(psi_rad, float), (n,))
    )
    return x
