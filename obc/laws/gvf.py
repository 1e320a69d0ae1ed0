"""The guiding vector field for a circle (Kapitanyuk, Proskurnikov & Cao, IEEE TCST 2018), as
Paparazzi flies it for an ellipse with equal axes (``gvf.c``, ``trajectories/gvf_ellipse.c``).

The circle of radius r about c is the zero level set of the dimensionless

    phi(p) = |p - c|^2 / r^2 - 1,   n = grad phi = 2 (p - c) / r^2,   H = (2 / r^2) I

(Paparazzi's scaling of the ellipse, so k_e multiplies this phi unscaled). The field's velocity
direction is ``v_d = s E n - k_e phi n`` with ``E`` the rotation by -90 deg, so ``s = +1`` travels
the circle clockwise and ``s = -1`` counter-clockwise (Paparazzi's convention). Along the actual
ground velocity v the field turns at ``chi_d_dot = (v_d x v_d_dot) / |v_d|^2`` with ``v_d_dot =
(s E - k_e phi I) H v - k_e (n . v) n``, and the command is the course rate (counter-clockwise
positive, the frame of :mod:`obc.laws.base`)

    omega = chi_d_dot + k_n (m x m_d),   m = unit ground velocity, m_d = v_d / |v_d|.

On the circle ``omega = -s V_g / r`` for the actual ground speed, so steady wind enters through
v and needs no estimate. The centre (n = 0) is the field's singular point: there ``v_d`` vanishes
and the command is 0 (fly straight out of it).

Everything is written over an :class:`~obc.laws.ops.Ops`, for one UAV or arrays of them.
"""

from __future__ import annotations

from typing import Any

from obc.laws.ops import Ops

_NORM2_FLOOR = 1e-300  # |v_d|^2 below this only at the centre itself: avoids 0 / 0


def level_error(dx_m: Any, dy_m: Any, radius_m: Any) -> Any:
    """The level-set error phi = rho^2 / r^2 - 1 (dimensionless; 0 on the circle).

    Parameters
    ----------
    dx_m, dy_m
        Position relative to the centre, east and north, m.
    radius_m
        Radius of the circle, m.

    Returns
    -------
    phi: negative inside the circle, positive outside.
    """
    return (dx_m * dx_m + dy_m * dy_m) / (radius_m * radius_m) - 1.0


def circle_course_rate(ops: Ops, dx_m: Any, dy_m: Any, course_rad: Any, ground_speed_mps: Any,
                       radius_m: Any, s: Any, k_e: Any, k_n: Any) -> Any:
    """The course rate that follows the circle's guiding vector field.

    Parameters
    ----------
    ops
        :data:`~obc.laws.ops.SCALAR` or :func:`~obc.laws.ops.array_ops`.
    dx_m, dy_m
        Position relative to the centre, east and north, m.
    course_rad
        Ground course, CCW from east, rad.
    ground_speed_mps
        Ground speed, m/s.
    radius_m
        Radius of the circle, m.
    s
        Direction of travel: +1 clockwise, -1 counter-clockwise.
    k_e
        Gain of the field's pull toward the circle (dimensionless).
    k_n
        Gain of the course's alignment with the field, 1/s.

    Returns
    -------
    omega, rad/s, counter-clockwise positive.
    """
    cos_c, sin_c = ops.cos(course_rad), ops.sin(course_rad)
    vx, vy = ground_speed_mps * cos_c, ground_speed_mps * sin_c
    hessian = 2.0 / (radius_m * radius_m)  # H = hessian * I
    err = level_error(dx_m, dy_m, radius_m)
    nx, ny = hessian * dx_m, hessian * dy_m
    vdx = s * ny - k_e * err * nx
    vdy = -s * nx - k_e * err * ny
    n_dot_v = nx * vx + ny * vy
    adx = hessian * (s * vy - k_e * err * vx) - k_e * n_dot_v * nx
    ady = hessian * (-s * vx - k_e * err * vy) - k_e * n_dot_v * ny
    norm2 = ops.maximum(vdx * vdx + vdy * vdy, _NORM2_FLOOR)
    chi_d_dot = (vdx * ady - vdy * adx) / norm2
    norm = ops.sqrt(norm2)
    return chi_d_dot + k_n * (cos_c * vdy - sin_c * vdx) / norm
