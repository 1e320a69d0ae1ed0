"""The bearing-only pursuit law of Daingade, Sinha, Borkar & Arya (ICC 2015), Sec. II.

Angles follow the paper: a planar frame with X = east and Y = north, headings and
lines of sight measured counter-clockwise from X, and bearings

    phi_it    = (line of sight to the target)   - h_i     wrapped to [0, 2*pi)
    phi_i(i+1) = (line of sight to agent i + 1) - h_i     wrapped to [0, 2*pi)

so a target straight ahead has bearing 0, one on the left pi/2, behind pi, on the right 3*pi/2.
Agent i steers toward a virtual leader on the segment to its neighbour:

    phi_i   = (1 - rho_i) * phi_it + rho_i * phi_i(i+1)                      (eq. 2)
    omega_i = k * phi_i,  k > 0,  bounded by omega_max when one is given      (eq. 3)

Every function accepts Python floats or numpy arrays (one agent or many, element-wise).
MAVLink and scenario files use compass headings (clockwise from north); convert with
:func:`compass_to_paper` / :func:`paper_to_compass` at the boundary.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

TWO_PI = 2.0 * math.pi

A = TypeVar("A", float, NDArray[np.float64])


def wrap_2pi(angle_rad: A) -> A:
    """`angle_rad` mapped to [0, 2*pi) (never 2*pi itself, which float rounding can give).

    Parameters
    ----------
    angle_rad
        Any angle, rad (float or array).

    Returns
    -------
    The same angle in [0, 2*pi) rad, of the argument's type.
    """
    if type(angle_rad) is float:  # the OBC's per-frame case; the same result as np.mod
        w = angle_rad % TWO_PI
        return 0.0 if w >= TWO_PI else w
    wrapped: A = np.mod(angle_rad, TWO_PI)  # np.float64 (a float) of a float
    if isinstance(wrapped, np.ndarray):
        return np.where(wrapped >= TWO_PI, 0.0, wrapped)
    return 0.0 if wrapped >= TWO_PI else float(wrapped)


def wrap_pi(angle_rad: A) -> A:
    """`angle_rad` mapped to [-pi, pi).

    Parameters
    ----------
    angle_rad
        Any angle, rad (float or array).

    Returns
    -------
    The same angle in [-pi, pi) rad.
    """
    return wrap_2pi(angle_rad + math.pi) - math.pi


def compass_to_paper(heading_cw_from_north_rad: A) -> A:
    """Compass heading (clockwise from north) to the paper's heading (CCW from east).

    Parameters
    ----------
    heading_cw_from_north_rad
        Compass heading, rad.

    Returns
    -------
    The paper's heading, rad in [0, 2*pi).
    """
    return wrap_2pi(0.5 * math.pi - heading_cw_from_north_rad)


def paper_to_compass(heading_ccw_from_east_rad: A) -> A:
    """The paper's heading (CCW from east) to a compass heading (clockwise from north).

    Parameters
    ----------
    heading_ccw_from_east_rad
        The paper's heading, rad.

    Returns
    -------
    Compass heading, rad in [0, 2*pi).
    """
    return wrap_2pi(0.5 * math.pi - heading_ccw_from_east_rad)


def line_of_sight(from_e_m: A, from_n_m: A, to_e_m: A, to_n_m: A) -> A:
    """Direction from one point to another, CCW from east.

    Parameters
    ----------
    from_e_m, from_n_m
        East and north of the observer, m.
    to_e_m, to_n_m
        East and north of the object seen, m.

    Returns
    -------
    The line of sight, rad in (-pi, pi].
    """
    los: A = np.arctan2(np.subtract(to_n_m, from_n_m), np.subtract(to_e_m, from_e_m))
    return los


def bearing(line_of_sight_rad: A, heading_rad: A) -> A:
    """The paper's bearing of an object: its line of sight relative to the heading.

    Parameters
    ----------
    line_of_sight_rad
        Direction to the object, CCW from east, rad.
    heading_rad
        The observer's heading (the paper's, CCW from east), rad.

    Returns
    -------
    The bearing, rad in [0, 2*pi): 0 ahead, pi/2 on the left.
    """
    relative: A = np.subtract(line_of_sight_rad, heading_rad)
    return wrap_2pi(relative)


def virtual_leader_bearing(phi_target_rad: A, phi_neighbour_rad: A, rho: A) -> A:
    """Eq. (2): the bearing of the virtual leader between target and neighbour.

    Parameters
    ----------
    phi_target_rad
        Bearing of the target, rad in [0, 2*pi).
    phi_neighbour_rad
        Bearing of the neighbour (agent i + 1), rad in [0, 2*pi).
    rho
        Pursuit gain in [0, 1]: 0 pursues the target alone, 1 the neighbour alone.

    Returns
    -------
    phi_i, rad in [0, 2*pi).
    """
    phi: A = (np.multiply(np.subtract(1.0, rho), phi_target_rad)
              + np.multiply(rho, phi_neighbour_rad))
    return phi


def turn_rate(phi_rad: A, k: A, omega_max_radps: float | None = None) -> A:
    """Eq. (3): omega = k * phi, clipped to omega_max when one is given.

    Parameters
    ----------
    phi_rad
        The virtual leader's bearing, rad in [0, 2*pi).
    k
        Controller gain, 1/s (> 0).
    omega_max_radps
        Largest turn rate, rad/s; None: unbounded.

    Returns
    -------
    Turn rate, rad/s, counter-clockwise positive.
    """
    omega: A = np.multiply(k, phi_rad)
    if omega_max_radps is not None:
        omega = np.minimum(omega, omega_max_radps)
    return omega if isinstance(omega, np.ndarray) else float(omega)


def k_max(omega_max_radps: float) -> float:
    """Largest gain that never asks for more than omega_max (paper, Note 1).

    Parameters
    ----------
    omega_max_radps
        Largest turn rate, rad/s.

    Returns
    -------
    omega_max / (2 pi), 1/s.
    """
    return omega_max_radps / TWO_PI


def effective_rho(
    rho: A,
    sees_target: bool | NDArray[np.bool_],
    range_m: A | None = None,
    near_m: float | NDArray[np.float64] | None = None,
) -> A:
    """The limited-information rules of Sec. III.

    An agent that does not see the target follows its neighbour only (rho = 1). With a range
    measurement and a schedule distance `near_m`, an agent farther than `near_m` from the target
    uses rho * near_m / range (inversely proportional to the distance, so a distant agent
    homes on the target), and the group value rho once within `near_m`.

    Parameters
    ----------
    rho
        The agent's pursuit gain, in (0, 1].
    sees_target
        Whether the agent sees the target (bool or boolean array).
    range_m
        Measured range to the target, m; None: no range measurement.
    near_m
        Schedule distance, m; None: no schedule.

    Returns
    -------
    The gain to use, in (0, 1].
    """
    scheduled: A | NDArray[np.float64] = rho
    if near_m is not None and range_m is not None:
        scheduled = np.multiply(rho, np.minimum(1.0, np.divide(near_m, np.maximum(range_m, 1e-9))))
    result = np.where(sees_target, scheduled, 1.0)
    # floats in give a 0-d result, returned as a float; mypy cannot follow ndim
    out = result if isinstance(result, np.ndarray) and result.ndim else float(result)
    return out  # type: ignore[return-value]  # of A's type: see above


def pursuit_turn_rate(
    phi_target_rad: A,
    phi_neighbour_rad: A,
    rho: A,
    k: A,
    omega_max_radps: float | None = None,
) -> A:
    """The whole law: turn rate from the two bearings (eqs. 2 and 3).

    Parameters
    ----------
    phi_target_rad, phi_neighbour_rad
        Bearings of the target and of the neighbour, rad in [0, 2*pi).
    rho
        Pursuit gain in [0, 1].
    k
        Controller gain, 1/s.
    omega_max_radps
        Largest turn rate, rad/s; None: unbounded.

    Returns
    -------
    Turn rate, rad/s, counter-clockwise positive.
    """
    return turn_rate(virtual_leader_bearing(phi_target_rad, phi_neighbour_rad, rho), k,
                     omega_max_radps)
