"""The kinematic airframe: the paper's unicycle, eq. (1), integrated with fixed-step RK4.

    x' = V cos h,   y' = V sin h,   h' = omega

State rows are ``[east_m, north_m, h_rad]`` with h counter-clockwise from east (the paper's
frame); the turn rate is held over each call, as an actuator command is held between frames.
The kernel is compiled by numba and loops over every UAV of the run in one call.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

EAST, NORTH, HEADING = 0, 1, 2


@numba.njit(cache=True)
def advance(state: NDArray[np.float64], speed_mps: NDArray[np.float64],
            omega_radps: NDArray[np.float64], dt_s: float, nsteps: int) -> None:
    """Advance every row of `state` (n, 3) in place by `nsteps` RK4 steps of `dt_s`."""
    two_pi = 2.0 * math.pi
    for i in range(state.shape[0]):
        x = state[i, 0]
        y = state[i, 1]
        h = state[i, 2]
        v = speed_mps[i]
        w = omega_radps[i]
        for _ in range(nsteps):
            # The stages' headings: x and y never feed back into the derivatives.
            h2 = h + 0.5 * dt_s * w
            h4 = h + dt_s * w
            c1, s1 = math.cos(h), math.sin(h)
            c2, s2 = math.cos(h2), math.sin(h2)
            c4, s4 = math.cos(h4), math.sin(h4)
            x += dt_s * v * (c1 + 4.0 * c2 + c4) / 6.0
            y += dt_s * v * (s1 + 4.0 * s2 + s4) / 6.0
            h = h4
        state[i, 0] = x
        state[i, 1] = y
        state[i, 2] = h % two_pi
