"""The true state of every airframe of a run, for the radio feed, the target sensor and logs.

Every airframe model keeps (or can produce) the 6-DOF state layout of :mod:`sim.sixdof`
(``pn pe pd u v w e0 e1 e2 e3 p q r``) and its observation array (specific force, air data,
NED velocity), so the sensor models, the feed and the ground-truth log do not care which model
flies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim import sixdof as sd


@dataclass(frozen=True)
class Truth:
    north_m: NDArray[np.float64]
    east_m: NDArray[np.float64]
    down_m: NDArray[np.float64]
    v_north_mps: NDArray[np.float64]
    v_east_mps: NDArray[np.float64]
    yaw_rad: NDArray[np.float64]  # compass heading of the nose, clockwise from north
    airspeed_mps: NDArray[np.float64]

    @classmethod
    def from_state(cls, state: NDArray[np.float64], obs: NDArray[np.float64]) -> Truth:
        e0, e1, e2, e3 = (state[:, sd.X_E0 + k] for k in range(4))
        yaw = np.mod(np.arctan2(2.0 * (e0 * e3 + e1 * e2), 1.0 - 2.0 * (e2 * e2 + e3 * e3)),
                     2.0 * np.pi)
        return cls(state[:, sd.X_PN].copy(), state[:, sd.X_PE].copy(),
                   state[:, sd.X_PD].copy(), obs[:, sd.OBS_VN].copy(), obs[:, sd.OBS_VE].copy(),
                   yaw, obs[:, sd.OBS_VA].copy())

    @property
    def n(self) -> int:
        return int(self.north_m.shape[0])

    @property
    def ground_speed_mps(self) -> NDArray[np.float64]:
        return np.hypot(self.v_north_mps, self.v_east_mps)

    @property
    def course_rad(self) -> NDArray[np.float64]:
        """Compass course over ground, [0, 2 pi)."""
        return np.mod(np.arctan2(self.v_east_mps, self.v_north_mps), 2.0 * np.pi)
