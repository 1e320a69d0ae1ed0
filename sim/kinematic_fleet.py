"""The kinematic airframes of a run: the paper's unicycles, flown by a commanded turn rate.

The unicycle integrates in its own frame (:mod:`sim.unicycle`); for the sensors it presents
the 6-DOF state and observation layout of :mod:`sim.sixdof`: level flight, nose along the
velocity, body yaw rate minus the paper's omega, and the centripetal acceleration of a flat
turn in the accelerometer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sim import sixdof as sd
from sim import unicycle
from wire import hil

GRAVITY_MPS2 = sd.GRAVITY


class KinematicFleet:
    def __init__(self, east_m: NDArray[np.float64], north_m: NDArray[np.float64],
                 heading_compass_rad: NDArray[np.float64], speed_mps: NDArray[np.float64],
                 altitude_m: NDArray[np.float64], air_density_kgm3: NDArray[np.float64]) -> None:
        """`altitude_m` (above home) and `air_density_kgm3`: one per UAV, or one for all."""
        n = len(east_m)
        # The kernel's state is the paper's: heading counter-clockwise from east.
        self.uni = np.column_stack([east_m, north_m,
                                    np.mod(0.5 * np.pi - heading_compass_rad, 2 * np.pi)])
        self.speed_mps = np.asarray(speed_mps, dtype=float).copy()
        self.omega_radps = np.zeros(n)
        self.altitude_m = np.broadcast_to(np.asarray(altitude_m, dtype=float), (n,)).copy()
        self.params = np.zeros((n, sd.NPARAM))
        self.params[:, sd.P_RHO] = air_density_kgm3  # what the pitot model reads
        self.state = np.zeros((n, sd.NSTATE))
        self._obs = np.zeros((n, sd.NOBS))
        self._sync()

    @property
    def n(self) -> int:
        return int(self.uni.shape[0])

    def apply_controls(self, uav: int, controls: Sequence[float]) -> bool:
        """Take `uav`'s turn-rate command; False, and the previous one kept, when it is not a
        finite number."""
        cmd = float(controls[hil.CH_TURN_RATE])
        if not math.isfinite(cmd):
            return False
        self.omega_radps[uav] = max(-1.0, min(1.0, cmd)) * hil.TURN_RATE_FULL_SCALE_RADPS
        return True

    def advance(self, dt_s: float, nsteps: int) -> None:
        unicycle.advance(self.uni, self.speed_mps, self.omega_radps, dt_s, nsteps)
        self._sync()

    def warm_up(self) -> None:
        """Load the compiled kernel now (a few hundred ms), not in the first frame."""
        unicycle.advance(self.uni.copy(), self.speed_mps, self.omega_radps, 0.0, 1)

    def observe(self) -> NDArray[np.float64]:
        o = self._obs
        v, w, h = self.speed_mps, self.omega_radps, self.uni[:, 2]
        o[:, sd.OBS_FX] = 0.0
        o[:, sd.OBS_FY] = -v * w  # the inside of a left (counter-clockwise) turn is -y
        o[:, sd.OBS_FZ] = -GRAVITY_MPS2
        o[:, sd.OBS_VA] = v
        o[:, sd.OBS_VN] = v * np.sin(h)
        o[:, sd.OBS_VE] = v * np.cos(h)
        o[:, sd.OBS_VD] = 0.0
        return o

    def _sync(self) -> None:
        """The 6-DOF view of the unicycles' state."""
        x = self.state
        yaw = np.mod(0.5 * np.pi - self.uni[:, 2], 2 * np.pi)
        x[:, sd.X_PN] = self.uni[:, 1]
        x[:, sd.X_PE] = self.uni[:, 0]
        x[:, sd.X_PD] = -self.altitude_m
        x[:, sd.X_U] = self.speed_mps
        x[:, sd.X_E0] = np.cos(yaw / 2)
        x[:, sd.X_E1] = 0.0
        x[:, sd.X_E2] = 0.0
        x[:, sd.X_E3] = np.sin(yaw / 2)
        x[:, sd.X_R] = -self.omega_radps
